// The whole scan fit on an ICT head: stage table, landmarks, correspondence.
#include <gtest/gtest.h>

#include <iostream>

#include "fit/fit_fixtures.h"
#include "headforge/core/errors.h"
#include "headforge/fit/fit_scan.h"

namespace headforge {
namespace {

// The ICT skin as a fit model: neck plane, nose and mouth boxes around
// their landmarks (68-point order: nose 27–35, mouth 48–67), the 68
// landmarks as surface points at their vertices.
fit::FitModel ict_model(const TriMesh& skin, const std::vector<int>& lm) {
  fit::FitModel m;
  m.control = skin;
  m.clip_planes = {fit::ClipPlane(0, 1, 0, 8.57)};
  auto box_around = [&](const std::string& name, int first, int last, double pad) {
    Aabb b;
    for (int i = first; i <= last; ++i) b.extend(skin.V.row(lm[i]).transpose());
    fit::FeatureBox fb;
    fb.name = name;
    fb.center = b.center();
    fb.half_extent = 0.5 * b.extent() + Eigen::Vector3d::Constant(pad);
    fb.landmarks = {lm[first], lm[last], lm[(first + last) / 2]};
    return fb;
  };
  m.boxes = {box_around("nose", 27, 35, 1.0), box_around("mouth", 48, 67, 0.8)};
  // A face that uses each landmark vertex, with the barycentric 1 there.
  for (size_t i = 0; i < lm.size(); ++i) {
    for (int f = 0; f < skin.num_faces(); ++f)
      for (int k = 0; k < 3; ++k)
        if (skin.F(f, k) == lm[i]) {
          fit::ModelLandmark l;
          l.name = "lm" + std::to_string(i);
          l.face = f;
          l.bary = Eigen::Vector3d::Unit(k);
          m.landmarks.push_back(l);
          f = skin.num_faces();
          break;
        }
  }
  return m;
}

// The stage table's isolated points on a plane sampled on a unit grid
// (spacing: mean distance to the 8 nearest points = (4 + 4√2) / 8 ≈ 1.21,
// also the median), with a patch sampled twice as sparsely and stray points
// above it.
TEST(FitScan, IsolatedPointsAreStrayByTheGlobalOrTheLocalTest) {
  std::vector<Eigen::Vector3d> p;
  for (int i = 0; i < 60; ++i)
    for (int j = 0; j < 60; ++j)
      if (i < 40 || (i % 2 == 0 && j % 2 == 0)) p.emplace_back(i, j, 0.0);  // rows 40..59: spacing 2.4
  const int surface = static_cast<int>(p.size());
  p.emplace_back(20.3, 20.6, 8.0);   // 8 above dense data: spacing ≈ 8.1 = 6.7 × 1.21 (< 12 ×)
  p.emplace_back(30.3, 10.6, 40.0);  // far above: spacing ≈ 40 > 12 × 1.21
  p.emplace_back(50.3, 30.6, 5.0);   // 5 above the sparse patch: ≈ 5.6, its neighbours' 2.4
  p.emplace_back(10.3, 30.6, 5.0);   // 5 above dense data: ≈ 5.2 = 4.3 × 1.21
  RowMatX3d P(static_cast<Eigen::Index>(p.size()), 3);
  for (size_t i = 0; i < p.size(); ++i) P.row(static_cast<Eigen::Index>(i)) = p[i].transpose();
  const PointIndex index(P);
  std::vector<int> all(p.size());
  for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
  auto flagged = [&](double local_factor, double local_floor) {
    const std::vector<char> iso = fit::isolated_points(P, index, all, 8, 12.0, local_factor, local_floor);
    std::vector<int> out;
    for (size_t i = 0; i < iso.size(); ++i)
      if (iso[i]) out.push_back(static_cast<int>(i));
    return out;
  };
  // Global test alone: only the far stray point (the near ones have
  // neighbours on the surface under 12 × the median away).
  EXPECT_EQ(flagged(0.0, 5.0), std::vector<int>({surface + 1}));
  // With the local test (3 ×, above 5 × the median): the point 8 above the
  // dense data (6.7 × its neighbours' spacing); not the one 5 above the
  // sparse patch (2.3 ×), nor the one 5 above dense data (4.3 ×, under the
  // floor); the sparse patch itself (2 × sparser than the rest, 1 × its
  // neighbours) and the plane's edges and corners (at most 1.5 × their
  // neighbours) stay.
  EXPECT_EQ(flagged(3.0, 5.0), std::vector<int>({surface, surface + 1}));
  // Without the floor the point 5 above dense data goes too.
  EXPECT_EQ(flagged(3.0, 0.0), std::vector<int>({surface, surface + 1, surface + 3}));
  // A subset of rows (every third surface point and the stray ones) is
  // measured against the spacing of all the points.
  std::vector<int> some;
  for (int i = 0; i < surface; i += 3) some.push_back(i);
  for (int i = surface; i < surface + 4; ++i) some.push_back(i);
  const std::vector<char> sub = fit::isolated_points(P, index, some, 8, 12.0, 3.0, 5.0);
  std::vector<int> sub_flagged;
  for (size_t i = 0; i < sub.size(); ++i)
    if (sub[i]) sub_flagged.push_back(some[i]);
  EXPECT_EQ(sub_flagged, std::vector<int>({surface, surface + 1}));
}

TEST(FitScan, IctIdentityInMillimetresAndRotated) {
  HEADFORGE_REQUIRE_DATA(obj, "ict/generic_neutral_mesh.obj");
  const std::filesystem::path dir = obj.parent_path();
  const TriMesh generic = generic::read_ict_skin(obj);
  const TriMesh identity = generic::read_ict_skin(dir / "identity007.obj");
  const std::vector<int> lm = generic::read_ict_landmarks68(dir / "vertex_indices.json");
  ASSERT_EQ(lm.size(), 68u);
  const fit::FitModel model = ict_model(generic, lm);
  ASSERT_EQ(model.landmarks.size(), 68u);
  test::ScanImitation s;
  s.points = test::sanitized_build() ? 10000 : 60000;
  std::vector<int> source_face;
  const PointCloud scan0 = test::imitate_scan(identity, s, &source_face);
  // Millimetres, turned 90° about x and a little about y, shifted.
  const Eigen::Matrix4d M = test::similarity(
      10.0,
      Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()).toRotationMatrix() *
          Eigen::AngleAxisd(0.15, Eigen::Vector3d::UnitY()).toRotationMatrix(),
      Eigen::Vector3d(40, -25, 600));
  PointCloud scan;
  scan.P = test::apply(M, scan0.P);
  fit::FitOptions o;
  // One hierarchy level keeps the test short (the 11,248-vertex ICT skin
  // has 700k vertices at level 3); the benchmark runs all three.
  o.levels = 1;
  if (test::sanitized_build()) o.initial.resolutions = {32, 64, 96};
  const fit::FitResult r = fit::fit_scan(model, scan, o);
  std::cout << fit::format_stage_table(r) << "total " << r.seconds << " s, " << r.metric_points << " of "
            << r.points << " points measured\n";
  for (const auto& w : r.warnings) std::cout << "warning: " << w << "\n";
  for (const auto& it : r.global.iterations)
    std::cout << "  global: mean " << it.before.mean << " lambda " << it.smoothness << " E " << it.energy << " (" << it.seconds << " s)\n";
  ASSERT_EQ(r.stages.size(), 4u);
  // Each stage no worse than the one before (5% slack for the noise of a
  // distance that is already at the noise floor).
  for (size_t i = 1; i < r.stages.size(); ++i) EXPECT_LE(r.stages[i].mean, 1.05 * r.stages[i - 1].mean) << i;
  // The isolated points are the uniform outliers (source face −1), by the
  // data alone: none of the surface samples, most outliers (those left lie
  // within a few spacings of the surface). Measured with 60,000 points: 173
  // of the 218 measured outliers (79%), 125 (57%) with the global test
  // alone; the bound leaves room for other seeds (the sanitizer run's
  // 10,000 points are not checked: 50 outliers make a coarse fraction).
  int outliers = 0, outliers_isolated = 0, surface_isolated = 0;
  for (size_t i = 0; i < r.metric_indices.size(); ++i) {
    const bool outlier = source_face[static_cast<size_t>(r.metric_indices[i])] < 0;
    outliers += outlier;
    (outlier ? outliers_isolated : surface_isolated) += r.metric_isolated[i];
  }
  std::cout << "isolated: " << outliers_isolated << " of " << outliers << " outliers, " << surface_isolated
            << " surface samples\n";
  EXPECT_EQ(surface_isolated, 0);
  if (!test::sanitized_build()) {
    EXPECT_GE(outliers_isolated, 0.7 * outliers);
  }
  // Global fitting reaches near the noise floor: σ = 0.1% of the diagonal
  // per axis puts points σ·√(2/π) ≈ 0.08% from the true surface on average.
  EXPECT_LT(r.stages[2].mean_percent, 0.15);
  // Landmarks (no landmarks given to the fit): the truth is the identity's
  // landmark vertex, placed by M.
  const RowMatX3d truth = test::apply(M, identity.V);
  double sum = 0.0;
  for (size_t i = 0; i < lm.size(); ++i) sum += (r.landmarks[i].second - truth.row(lm[i]).transpose()).norm();
  const double landmark_mm = sum / lm.size();
  // Vertex correspondence over the skin (mm).
  const double corr_mm = (r.control.V - truth).rowwise().norm().mean();
  std::cout << "landmark error mean " << landmark_mm << " mm, vertex correspondence mean " << corr_mm << " mm\n";
  // Measured 0.48 mm (landmarks) and 0.77 mm (all skin vertices, the neck
  // below the clipping plane included) with 60,000 points (0.55 / 0.89 mm
  // before global fitting's stiff start and membrane), 0.66 / 0.91 mm
  // with the sanitizer run's 10,000 points and coarse grids; the bounds
  // leave about 50% above the worse of the two. (A person picking
  // landmarks is off by about 2 mm.)
  EXPECT_LT(landmark_mm, 1.0);
  EXPECT_LT(corr_mm, 1.4);
}

}  // namespace
}  // namespace headforge
