// Stage 2 of scan fitting: local affine alignment of feature boxes and the
// exponential fall-off blend.
#include <gtest/gtest.h>

#include <iostream>

#include "fit/fit_fixtures.h"
#include "headforge/core/errors.h"
#include "headforge/core/mesh_index.h"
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
  // The blend itself, with the thesis's fall-off (the search would drop the
  // blend here: the scan moved only the cap; see the next test).
  o.search_blend = false;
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

// Mean distance of the scan's points to the mesh with positions V: the
// measure of fit_scan's stage table.
double mean_distance(const TriMesh& mesh, const RowMatX3d& V, const PointCloud& scan) {
  TriMesh m = mesh;
  m.V = V;
  m.N.resize(0, 3);
  return MeshIndex(m).closest_points(scan.P).distance.mean();
}

// A blend that hurts: the scan moves only the cap, but a fall-off as long
// as the sphere's bounding-box diagonal (c = 1 × diagonal ≈ 3.6, thirty
// times the default) carries the cap's upward motion over the whole
// sphere, where the scan did not move: the lower half is pushed into
// itself. With every box's full motion and fall-off the stage ends above
// stage 1 (the mannequin's nose box, exaggerated); the blend search must
// keep it at or below.
TEST(LocalAlignment, TheStageIsNeverAboveStageOne) {
  const CapCase c = cap_case(Eigen::Vector3d(0.0, 0.0, 0.08));
  fit::LocalAlignOptions o;
  o.boxes = {c.box};
  o.falloff = 1.0;
  const double before = mean_distance(c.generic, c.generic.V, c.scan);
  fit::LocalAlignOptions full = o;
  full.search_blend = false;
  const fit::LocalAlignResult rf = fit::align_features(c.generic.V, c.generic, c.scan, full);
  const double worse = mean_distance(c.generic, rf.V, c.scan);
  const fit::LocalAlignResult r = fit::align_features(c.generic.V, c.generic, c.scan, o);
  const double after = mean_distance(c.generic, r.V, c.scan);
  std::cout << "mean distance: stage 1 " << before << ", full blend " << worse << ", searched " << after
            << " (fall-off factor " << r.boxes[0].falloff_factor << ", motion factor " << r.boxes[0].motion_factor
            << ", " << r.search_evaluations << " blends measured)\n";
  // The case is one where the full blend hurts: by more than 5% (it
  // measured +88% when written, 0.0225 against 0.0120).
  ASSERT_GT(worse, 1.05 * before);
  // The search measures the same points by the same closest-point query, and
  // motion factor 0 reproduces stage 1 exactly: only rounding separates
  // them (relative 1e-12, far below any change of a vertex).
  EXPECT_LE(after, before * (1.0 + 1e-12));
  EXPECT_NEAR(r.distance_before, before, 1e-12 * before);
  EXPECT_NEAR(r.distance_after, after, 1e-12 * before);
  EXPECT_NEAR(r.distance_full, worse, 1e-12 * before);
  // Only the blend's reach is cut: the cap keeps its own fit (motion
  // factor 1), its fall-off is shortened, and the stage still gains on
  // stage 1 (strictly below it).
  EXPECT_DOUBLE_EQ(r.boxes[0].motion_factor, 1.0);
  EXPECT_LT(r.boxes[0].falloff_factor, 1.0);
  EXPECT_LT(after, before);
  // With the default fall-off the thesis's blend already gains on stage 1
  // and is kept exactly: same positions as without the search.
  o.falloff = full.falloff = 1.0 / 30.0;
  const fit::LocalAlignResult kept = fit::align_features(c.generic.V, c.generic, c.scan, o);
  const fit::LocalAlignResult thesis = fit::align_features(c.generic.V, c.generic, c.scan, full);
  ASSERT_LT(kept.distance_full, kept.distance_before);
  EXPECT_DOUBLE_EQ(kept.boxes[0].falloff_factor, 1.0);
  EXPECT_EQ((kept.V - thesis.V).cwiseAbs().maxCoeff(), 0.0);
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
