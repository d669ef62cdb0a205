// Stage 2 of scan fitting: local affine alignment of feature boxes and the
// exponential fall-off blend.
#include <gtest/gtest.h>

#include <iostream>

#include "fit/fit_fixtures.h"
#include "headforge/core/errors.h"
#include "headforge/fit/global_fit.h"
#include "headforge/fit/local_alignment.h"
#include "subdiv/fixtures.h"

namespace headforge {
namespace {

// A unit sphere whose cap z > 0.7 (the "feature") is moved by `shift` in the
// scan; the box encloses the cap.
struct CapCase {
  TriMesh generic;
  PointCloud scan;
  fit::FeatureBox box;
};

CapCase cap_case(const Eigen::Vector3d& shift) {
  CapCase c;
  c.generic = test::icosphere(4);  // 2562 vertices
  c.box.name = "cap";
  c.box.center = Eigen::Vector3d(0, 0, 0.9);
  c.box.half_extent = Eigen::Vector3d(0.75, 0.75, 0.2);  // z in [0.7, 1.1]
  TriMesh target = c.generic;
  for (int v = 0; v < target.num_vertices(); ++v)
    if (c.box.contains(target.V.row(v).transpose())) target.V.row(v) += shift.transpose();
  test::ScanImitation s;
  s.points = 40000;
  s.noise = 0.0005;
  s.outliers = 0.0;
  s.hole_crown = s.hole_chin = s.hole_behind_ears = false;
  c.scan = test::imitate_scan(target, s);
  // Landmarks of the box: cap vertices (for the thesis's blend).
  for (int v = 0; v < c.generic.num_vertices(); ++v)
    if (c.box.contains(c.generic.V.row(v).transpose()) && c.generic.V(v, 2) < 0.75 && c.box.landmarks.size() < 4 &&
        (c.box.landmarks.empty() ||
         (c.generic.V.row(v) - c.generic.V.row(c.box.landmarks.back())).norm() > 0.3))
      c.box.landmarks.push_back(v);
  return c;
}

TEST(LocalAlignment, RecoversTheMotionOfAMovedFeature) {
  const Eigen::Vector3d shift(0.0, 0.0, 0.08);
  const CapCase c = cap_case(shift);
  fit::LocalAlignOptions o;
  o.boxes = {c.box};
  const fit::LocalAlignResult r = fit::align_features(c.generic.V, c.generic, c.scan, o);
  ASSERT_EQ(r.boxes.size(), 1u);
  const auto& b = r.boxes[0];
  ASSERT_FALSE(b.skipped);
  // The cap's centre moves with the box map; its normal offset is the shift
  // along z (0.08). Tangential shifts of a sphere cap are undetermined, so
  // only z is checked: within 0.01 (an eighth of the shift; the noise is
  // 0.0005 × the diagonal and the cap border band is stretched in the scan).
  const Eigen::Vector3d top = b.transform.topLeftCorner<3, 3>() * Eigen::Vector3d(0, 0, 1) + b.transform.topRightCorner<3, 1>();
  EXPECT_NEAR(top.z(), 1.08, 0.01);
  EXPECT_LT(b.rms_after, 0.5 * b.rms_before);
  std::cout << "rms " << b.rms_before << " -> " << b.rms_after << " in " << b.iterations << " iterations, seam "
            << r.seam << "\n";
  // The seamless blend: the displacement jump across the border stays at a
  // small fraction of the 0.08 motion (one edge ≈ 0.08 long times the
  // fall-off gradient 1/c, c = diagonal/30 ≈ 0.11: below 0.08 · 0.08/0.11).
  EXPECT_LT(r.seam, 0.06);
  // The thesis's landmark blend has a larger jump at the border.
  fit::LocalAlignOptions t = o;
  t.blend = fit::BlendMode::Landmarks;
  const fit::LocalAlignResult rl = fit::align_features(c.generic.V, c.generic, c.scan, t);
  std::cout << "landmark blend seam " << rl.seam << "\n";
  EXPECT_GT(rl.seam, r.seam);
}

TEST(LocalAlignment, TooFewPointsKeepsTheIdentity) {
  const CapCase c = cap_case(Eigen::Vector3d::Zero());
  fit::LocalAlignOptions o;
  fit::FeatureBox empty_box = c.box;
  empty_box.center = Eigen::Vector3d(5, 5, 5);  // no points there
  o.boxes = {empty_box};
  const fit::LocalAlignResult r = fit::align_features(c.generic.V, c.generic, c.scan, o);
  EXPECT_TRUE(r.boxes[0].skipped);
  EXPECT_LT((r.V - c.generic.V).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(LocalAlignment, RejectsBadBoxes) {
  const CapCase c = cap_case(Eigen::Vector3d::Zero());
  fit::LocalAlignOptions o;
  fit::FeatureBox b = c.box;
  b.half_extent.x() = 0.0;
  o.boxes = {b};
  EXPECT_THROW(fit::align_features(c.generic.V, c.generic, c.scan, o), InvalidInput);
  b = c.box;
  b.axes(0, 1) = 0.5;
  o.boxes = {b};
  EXPECT_THROW(fit::align_features(c.generic.V, c.generic, c.scan, o), InvalidInput);
}

}  // namespace
}  // namespace headforge
