// Displaced hierarchy: detail targets (implicit function, point cloud),
// building against a known surface, "no data" behaviour, reconstruction on a
// new control mesh.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "headforge/core/errors.h"
#include "headforge/subdiv/hierarchy.h"
#include "subdiv/fixtures.h"

namespace headforge::subdiv {
namespace {

ImplicitTarget sphere_target(double radius, double max_distance = 0.5) {
  ImplicitTarget::Options o;
  o.max_distance = max_distance;
  return ImplicitTarget([radius](const Eigen::Vector3d& p) { return p.norm() - radius; }, o);
}

TEST(ImplicitTarget, FindsTheNearestRootAlongTheLine) {
  ImplicitTarget::Options o;
  o.max_distance = 2.0;
  o.samples = 8;
  // Planes z = 0.3 and z = -0.7: from the origin along +z the nearer is +0.3.
  ImplicitTarget two([](const Eigen::Vector3d& p) { return (p.z() - 0.3) * (p.z() + 0.7); }, o);
  auto t = two.offset(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ());
  ASSERT_TRUE(t.has_value());
  EXPECT_NEAR(*t, 0.3, 1e-12);
  t = two.offset(Eigen::Vector3d(0, 0, -0.5), Eigen::Vector3d::UnitZ());
  ASSERT_TRUE(t.has_value());
  EXPECT_NEAR(*t, -0.2, 1e-12);
  // Sphere: exact root along an oblique line.
  const ImplicitTarget s = sphere_target(1.0, 1.0);
  const Eigen::Vector3d p(0.2, 0.1, 0.3), n = Eigen::Vector3d(1, 2, 2).normalized();
  t = s.offset(p, n);
  ASSERT_TRUE(t.has_value());
  EXPECT_NEAR((p + *t * n).norm(), 1.0, 1e-12);
  // Nothing within reach.
  EXPECT_FALSE(sphere_target(1.0, 0.1).offset(Eigen::Vector3d::Zero(), n).has_value());
  // NaN means no data.
  ImplicitTarget nan([](const Eigen::Vector3d&) { return std::nan(""); }, o);
  EXPECT_FALSE(nan.offset(p, n).has_value());
  o.max_distance = 0.0;
  EXPECT_THROW(ImplicitTarget([](const Eigen::Vector3d&) { return 0.0; }, o), InvalidInput);
}

TEST(PointCloudTarget, RobustSignedDistanceOfTheNearestLayer) {
  // Two concentric spheres (radius 1 and 1.3), noisy, with outliers.
  std::mt19937 rng(3);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> uni(-1.5, 1.5);
  const int n = 40000;
  PointCloud cloud;
  cloud.P.resize(n + 400, 3);
  for (int i = 0; i < n; ++i) {
    Eigen::Vector3d d(gauss(rng), gauss(rng), gauss(rng));
    d.normalize();
    const double r = (i % 2 ? 1.0 : 1.3) + 0.002 * gauss(rng);
    cloud.P.row(i) = (r * d).transpose();
  }
  for (int i = n; i < n + 400; ++i) cloud.P.row(i) << uni(rng), uni(rng), uni(rng);
  PointCloudTarget::Options o;
  o.max_distance = 0.5;
  o.radius = 0.05;
  PointCloudTarget target(cloud, o);
  double worst = 0.0;
  for (int k = 0; k < 50; ++k) {
    Eigen::Vector3d d(gauss(rng), gauss(rng), gauss(rng));
    d.normalize();
    // From inside the inner sphere and between the two, along ±d.
    auto t = target.offset(0.9 * d, d);
    ASSERT_TRUE(t.has_value());
    worst = std::max(worst, std::abs(*t - 0.1));
    t = target.offset(1.1 * d, -d);  // nearer layer is the inner sphere at distance 0.1
    ASSERT_TRUE(t.has_value());
    worst = std::max(worst, std::abs(*t - 0.1));
  }
  EXPECT_LT(worst, 0.01);
  // Far from any surface: no data.
  EXPECT_FALSE(target.offset(Eigen::Vector3d(3, 3, 3), Eigen::Vector3d::UnitX()).has_value());
  EXPECT_THROW(PointCloudTarget(PointCloud{}, o), InvalidInput);
}

TEST(PointCloudTarget, CylinderHoldsExactlyThePointsNearTheLine) {
  // The hierarchy walk against a brute-force scan of every point: clustered
  // points (a noisy sphere) and uniform ones, lines in random directions.
  std::mt19937 rng(21);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> uni(-1.2, 1.2);
  PointCloud cloud;
  cloud.P.resize(20000, 3);
  for (int i = 0; i < cloud.size(); ++i) {
    if (i % 4 == 0) {
      cloud.P.row(i) << uni(rng), uni(rng), uni(rng);
    } else {
      Eigen::Vector3d d(gauss(rng), gauss(rng), gauss(rng));
      cloud.P.row(i) = (d.normalized() * (1.0 + 0.01 * gauss(rng))).transpose();
    }
  }
  PointCloudTarget::Options o;
  o.max_distance = 0.3;
  o.radius = 0.05;
  const PointCloudTarget target(cloud, o);
  std::vector<double> t;
  for (int q = 0; q < 200; ++q) {
    const Eigen::Vector3d p(uni(rng), uni(rng), uni(rng));
    Eigen::Vector3d n(gauss(rng), gauss(rng), gauss(rng));
    n.normalize();
    if (q % 10 == 0) n = Eigen::Vector3d::Unit(q % 3);  // axis-parallel lines (flat slabs)
    target.line_points(p, n, t);
    std::vector<double> expected;
    for (int i = 0; i < cloud.size(); ++i) {
      const Eigen::Vector3d d = cloud.P.row(i).transpose() - p;
      const double s = d.dot(n);
      if (std::abs(s) <= o.max_distance && d.squaredNorm() - s * s <= o.radius * o.radius) expected.push_back(s);
    }
    std::sort(expected.begin(), expected.end());
    ASSERT_EQ(t, expected) << "line " << q;  // the same predicate on the same doubles: exact
  }
}

TEST(PointCloudTarget, PlaneEstimateScattersLessThanTheMedian) {
  // A unit sphere sampled with 200,000 points (density ρ = 200000 / 4π ≈
  // 15,900 per unit²), Gaussian noise σ = 0.003 along the radius, 0.5%
  // uniform outliers; lines start 0.05 inside the sphere, tilted 0–30° from
  // the radial direction; the truth is the line's exact crossing with the
  // sphere.
  std::mt19937 rng(5);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> uni(-1.3, 1.3), unit(0.0, 1.0);
  const int n = 200000, outliers = 1000;
  const double sigma = 0.003;
  PointCloud cloud;
  cloud.P.resize(n + outliers, 3);
  for (int i = 0; i < n; ++i) {
    Eigen::Vector3d d(gauss(rng), gauss(rng), gauss(rng));
    cloud.P.row(i) = (d.normalized() * (1.0 + sigma * gauss(rng))).transpose();
  }
  for (int i = n; i < n + outliers; ++i) cloud.P.row(i) << uni(rng), uni(rng), uni(rng);
  PointCloudTarget::Options o;
  o.max_distance = 0.2;
  o.radius = 0.015;  // ρπr² ≈ 11 points in the cylinder
  const PointCloudTarget median(cloud, o);
  o.estimate = PointCloudTarget::Estimate::Plane;  // plane_radius 3r = 0.045
  const PointCloudTarget plane(cloud, o);
  double se_median = 0.0, se_plane = 0.0;
  const int queries = 500;
  int unanswered = 0;
  for (int q = 0; q < queries; ++q) {
    Eigen::Vector3d u(gauss(rng), gauss(rng), gauss(rng));
    u.normalize();
    Eigen::Vector3d a = u.cross(Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng))).normalized();
    const double tilt = 30.0 * M_PI / 180.0 * unit(rng);
    const Eigen::Vector3d dir = std::cos(tilt) * u + std::sin(tilt) * a;
    const Eigen::Vector3d p = 0.95 * u;
    // |p + t dir| = 1, the positive root.
    const double b = p.dot(dir), c = p.squaredNorm() - 1.0;
    const double truth = -b + std::sqrt(b * b - c);
    const auto tm = median.offset(p, dir), tp = plane.offset(p, dir);
    ASSERT_EQ(tm.has_value(), tp.has_value());  // the same layer decides whether there is data
    // An outlier nearer to p than the surface is a layer of its own with too
    // few points: no data (expected in ~8 of the 500 cylinders: outlier
    // density 1000 / 2.6³ per unit³ × cylinder volume 0.4·π·0.015²).
    if (!tm) {
      ++unanswered;
      continue;
    }
    se_median += (*tm - truth) * (*tm - truth);
    se_plane += (*tp - truth) * (*tp - truth);
  }
  EXPECT_LE(unanswered, 25);  // 3× the expected count
  const double answered = queries - unanswered;
  const double rms_median = std::sqrt(se_median / answered), rms_plane = std::sqrt(se_plane / answered);
  // Expected plane error: the Gaussian weights (width h = 0.0225, half the
  // neighbourhood radius) average k_eff = 2ρπh² ≈ 50 points, noise σ/√50 ≈
  // 0.00042, plus the curvature bias of a plane through a cap of the unit
  // sphere, E[ρ²]/2 = h²/2 ≈ 0.00025: about 0.0005 RMS. 0.0008 leaves 1.6×
  // for the sampling's clumping and the RMS of 500 draws (±3%).
  EXPECT_LT(rms_plane, 0.0008) << "median " << rms_median;
  // The median of ~11 points scatters by about 1.25σ/√11 ≈ 0.0011 before the
  // tilt's spread (up to ±r tan 30° ≈ ±0.009) is added: the plane must beat
  // it clearly.
  EXPECT_LT(rms_plane, 0.7 * rms_median) << "plane " << rms_plane << ", median " << rms_median;
}

TEST(Hierarchy, EveryNewVertexLandsOnTheImplicitSurface) {
  // Irregular closed control mesh, target a sphere of radius 1.1: after the
  // build every vertex introduced at levels 1..3 (and with level-0 details,
  // every control vertex) lies on the sphere.
  const TriMesh egg = test::irregular_closed_mesh();
  TriMesh on_sphere = egg;  // control vertices already on the target
  on_sphere.V = 1.1 * egg.V.rowwise().normalized();
  const ImplicitTarget target = sphere_target(1.1, 0.6);
  for (bool level0 : {false, true}) {
    const TriMesh& control = level0 ? egg : on_sphere;
    HierarchyOptions o;
    o.levels = 3;
    o.level0_details = level0;
    const HierarchyBuildResult r = build_hierarchy(control, target, o);
    ASSERT_EQ(r.levels.size(), 4u);
    ASSERT_EQ(r.hierarchy.levels(), 3);
    HierarchyEvaluator ev(control.F, control.num_vertices(), 3);
    for (int i = 1; i <= 3; ++i) {
      const int first = ev.subdivider().num_vertices(i - 1);
      const Eigen::VectorXd rad = r.levels[i].bottomRows(r.levels[i].rows() - first).rowwise().norm();
      EXPECT_LT((rad.array() - 1.1).abs().maxCoeff(), 1e-10) << "level " << i;
      EXPECT_EQ(r.stats[i].measured, r.stats[i].vertices);
      EXPECT_EQ(r.stats[i].vertices, ev.subdivider().topology(i - 1).num_edges());
    }
    if (level0) {
      EXPECT_LT((r.levels[0].rowwise().norm().array() - 1.1).abs().maxCoeff(), 1e-10);
      EXPECT_EQ(r.hierarchy.d0.size(), control.num_vertices());
    } else {
      EXPECT_EQ(r.hierarchy.d0.size(), 0);
      EXPECT_EQ((r.levels[0] - control.V).cwiseAbs().maxCoeff(), 0.0);
    }
    // The details shrink with the level as the subdivision approaches the
    // surface.
    EXPECT_LT(r.stats[3].max_abs, 0.5 * r.stats[1].max_abs);
    // evaluate() reproduces the build.
    const auto again = ev.evaluate(control.V, r.hierarchy.d0, r.hierarchy.details);
    for (int i = 0; i <= 3; ++i) EXPECT_EQ((again[i] - r.levels[i]).cwiseAbs().maxCoeff(), 0.0);
  }
}

TEST(Hierarchy, PointCloudWithHolesGivesZeroDetailsWhereThereIsNoData) {
  // A noisy sphere scan missing the cap z > 0.6: details there are 0, so the
  // surface is the plain subdivision; elsewhere it follows the data.
  std::mt19937 rng(11);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::vector<Eigen::Vector3d> pts;
  while (pts.size() < 60000) {
    Eigen::Vector3d d(gauss(rng), gauss(rng), gauss(rng));
    d.normalize();
    if (d.z() > 0.6) continue;
    pts.push_back(d * (1.0 + 0.001 * gauss(rng)));
  }
  PointCloud cloud;
  cloud.P.resize(static_cast<int>(pts.size()), 3);
  for (size_t i = 0; i < pts.size(); ++i) cloud.P.row(static_cast<int>(i)) = pts[i].transpose();
  PointCloudTarget::Options po;
  po.max_distance = 0.2;
  po.radius = 0.03;
  PointCloudTarget target(cloud, po);
  TriMesh control = test::icosphere(1);
  control.V *= 0.93;
  HierarchyOptions o;
  o.levels = 3;
  o.level0_details = true;
  const HierarchyBuildResult r = build_hierarchy(control, target, o);
  const RowMatX3d& V3 = r.levels[3];
  const RowMatX3d plain = ButterflySubdivider(control.F, control.num_vertices(), 3).subdivide(control.V);
  double worst_data = 0.0;
  for (int v = 0; v < V3.rows(); ++v) {
    const double z = V3(v, 2) / V3.row(v).norm();
    if (z < 0.45) worst_data = std::max(worst_data, std::abs(V3.row(v).norm() - 1.0));
  }
  EXPECT_LT(worst_data, 0.005);  // on the scanned part: within noise + sampling
  EXPECT_LT(r.stats[3].measured, r.stats[3].vertices);
  // Near the pole no detail was measured at any level: zero details.
  const HierarchyEvaluator ev(control.F, control.num_vertices(), 3);
  int pole_new = 0;
  for (int i = 0; i < 3; ++i) {
    const int nv = ev.subdivider().num_vertices(i);
    for (int e = 0; e < r.hierarchy.details[i].size(); ++e) {
      const Eigen::RowVector3d p = r.levels[i + 1].row(nv + e);
      if (p.z() / p.norm() > 0.9) {
        EXPECT_EQ(r.hierarchy.details[i](e), 0.0);
        ++pole_new;
      }
    }
  }
  EXPECT_GT(pole_new, 10);
  (void)plain;
}

TEST(Hierarchy, ReconstructionOnANewControlMesh) {
  const TriMesh control = test::irregular_closed_mesh();
  ImplicitTarget::Options io;
  io.max_distance = 0.5;
  const ImplicitTarget bumpy(
      [](const Eigen::Vector3d& p) {
        return p.norm() - (1.05 + 0.04 * std::sin(5 * p.x()) * std::sin(4 * p.y()) * std::sin(3 * p.z()));
      },
      io);
  HierarchyOptions o;
  o.levels = 3;
  o.level0_details = true;
  const HierarchyBuildResult r = build_hierarchy(control, bumpy, o);
  const Hierarchy& h = r.hierarchy;
  const double diag = bounding_box(r.levels[3]).diagonal();

  // Same control mesh: the same model.
  auto same = reconstruct(h, control.V);
  for (int i = 0; i <= 3; ++i) EXPECT_LT((same[i] - r.levels[i]).cwiseAbs().maxCoeff(), 1e-15 * diag);

  // A rigid motion of the control mesh moves the whole model rigidly: the
  // frames are intrinsic (seed 001 eq. 3).
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Eigen::RowVector3d T(0.3, -2.0, 5.0);
  const RowMatX3d moved = (control.V * R.transpose()).rowwise() + T;
  const auto rigid = reconstruct(h, moved);
  const RowMatX3d expect = (r.levels[3] * R.transpose()).rowwise() + T;
  EXPECT_LT((rigid[3] - expect).rowwise().norm().maxCoeff(), 1e-12 * diag);

  // An individualised control mesh (stretched, as a wider head): the details
  // ride on the new frames, so the result keeps the bumps (it differs from
  // the plain subdivision of the new control mesh by about the detail size)
  // and is close to the stretched original.
  RowMatX3d wide = control.V;
  wide.col(0) *= 1.15;
  const auto indiv = reconstruct(h, wide);
  RowMatX3d stretched = r.levels[3];
  stretched.col(0) *= 1.15;
  const RowMatX3d plain = ButterflySubdivider(control.F, control.num_vertices(), 3).subdivide(wide);
  const double to_stretched = (indiv[3] - stretched).rowwise().norm().maxCoeff();
  const double to_plain = (indiv[3] - plain).rowwise().norm().maxCoeff();
  EXPECT_LT(to_stretched, 0.05 * diag);
  EXPECT_GT(to_plain, 2.0 * to_stretched);
  EXPECT_THROW(reconstruct(h, RowMatX3d::Zero(3, 3)), InvalidInput);
}

TEST(Hierarchy, LevelMeshesAndValidation) {
  const TriMesh control = test::icosahedron();
  const HierarchyBuildResult r = build_hierarchy(control, sphere_target(1.0), {});
  const TriMesh l2 = hierarchy_level_mesh(r.hierarchy, 2);
  EXPECT_EQ(l2.num_vertices(), r.levels[2].rows());
  EXPECT_EQ((l2.V - r.levels[2]).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(l2.num_faces(), 20 * 16);
  EXPECT_THROW(hierarchy_level_mesh(r.hierarchy, 4), InvalidInput);
  HierarchyEvaluator ev(control.F, 12, 2);
  HierarchyOptions o;
  o.levels = 3;
  EXPECT_THROW(build_hierarchy(ev, control, sphere_target(1.0), o), InvalidInput);
  TriMesh other = test::octahedron();
  o.levels = 1;
  EXPECT_THROW(build_hierarchy(ev, other, sphere_target(1.0), o), InvalidInput);
}

}  // namespace
}  // namespace headforge::subdiv
