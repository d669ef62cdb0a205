// Neck detection on bust scans, and the initial alignment of the generic head
// asset onto a real bust (head, neck and shoulders).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "headforge/fit/generic_model.h"
#include "headforge/fit/initial_alignment.h"
#include "headforge/fit/neck_detection.h"
#include "headforge/generic/generic_head.h"
#include "headforge/io/mesh_io.h"
#include "helpers.h"

namespace headforge::fit {
namespace {

// Points on a sphere head (radius 1, centre y = 0), a neck cylinder
// (radius 0.6, y ∈ [−1.6, −0.8]) and, optionally, a shoulder box
// (x ∈ [−2.5, 2.5], z ∈ [−0.8, 0.8], y ∈ [−2.6, −1.6]), all as surface samples.
RowMatX3d bust(bool shoulders, int n = 20000) {
  std::mt19937 rng(3);
  std::normal_distribution<double> N(0.0, 1.0);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::vector<Eigen::Vector3d> p;
  for (int i = 0; i < n; ++i) {
    Eigen::Vector3d d(N(rng), N(rng), N(rng));
    d.normalize();
    if (d.y() < -0.8) continue;  // the neck joins here
    p.push_back(d);
  }
  for (int i = 0; i < n / 2; ++i) {
    const double a = 2.0 * M_PI * U(rng);
    p.emplace_back(0.6 * std::cos(a), -1.6 + 0.8 * U(rng), 0.6 * std::sin(a));
  }
  if (shoulders)
    for (int i = 0; i < n; ++i) {
      const double x = -2.5 + 5.0 * U(rng), y = -2.6 + U(rng);
      p.emplace_back(x, y, U(rng) < 0.5 ? -0.8 : 0.8);
    }
  RowMatX3d P(static_cast<int>(p.size()), 3);
  for (size_t i = 0; i < p.size(); ++i) P.row(static_cast<int>(i)) = p[i].transpose();
  return P;
}

TEST(NeckDetection, FindsTheNeckOfABust) {
  const auto neck = find_neck_level(bust(true), Eigen::Vector3d::UnitY());
  ASSERT_TRUE(neck.has_value());
  // The cut lies on the neck cylinder (y ∈ [−1.6, −0.8]); a slice is
  // 4.6 / 40 = 0.115 high, so the cut is within one slice of that range.
  EXPECT_GT(neck->height, -1.6 - 0.12);
  EXPECT_LT(neck->height, -0.8 + 0.12);
  // Widths: head 2 (sphere), neck 1.2 (cylinder), shoulders 5; percentile
  // extents of sampled slices are within 10% of them.
  EXPECT_NEAR(neck->head_width, 2.0, 0.2);
  EXPECT_NEAR(neck->neck_width, 1.2, 0.12);
  EXPECT_NEAR(neck->below_width, 5.0, 0.5);
}

TEST(NeckDetection, NoNeckWithoutShouldersOrAlongTheWrongAxis) {
  EXPECT_FALSE(find_neck_level(bust(false), Eigen::Vector3d::UnitY()).has_value());
  // Upside down, the shoulders are on top: nothing below the head widens.
  EXPECT_FALSE(find_neck_level(bust(true), -Eigen::Vector3d::UnitY()).has_value());
  EXPECT_FALSE(find_neck_level(RowMatX3d(0, 3), Eigen::Vector3d::UnitY()).has_value());
}

// The Lee Perry-Smith scan carries the shoulders: without the neck, the box
// initialisation stretches the generic head (cut below the chin) over the
// whole bust and the silhouettes still differ by 32% after the optimisation.
TEST(NeckDetection, GenericHeadAlignsOntoTheLeePerrySmithBust) {
  HEADFORGE_REQUIRE_DATA(path, "scans/lee_perry_smith/LeePerrySmith.obj");
  const PointCloud scan = io::read_point_cloud(path);
  const FitModel model = fit_model_from(generic::load_generic_head());
  SilhouetteAlignOptions o;
  o.clip_planes = model.clip_planes;
  const SilhouetteAlignResult r = align_silhouettes(model.control, scan, o);
  // Measured 5.5% (the generic head has another face and no hair); the heads
  // we fit score 4–9%, the CGAL bunny 24%.
  EXPECT_LT(r.xor_score, 0.10);
  // The scan is upright along +Y and faces +Z.
  EXPECT_GT((r.rotation * Eigen::Vector3d::UnitY()).dot(Eigen::Vector3d::UnitY()), std::cos(15.0 * M_PI / 180.0));
  EXPECT_GT((r.rotation * Eigen::Vector3d::UnitZ()).dot(Eigen::Vector3d::UnitZ()), std::cos(15.0 * M_PI / 180.0));
}

}  // namespace
}  // namespace headforge::fit
