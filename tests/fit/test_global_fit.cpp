// Stage 3 of scan fitting: global energy minimisation of the control vertices.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "fit/fit_fixtures.h"
#include "headforge/core/errors.h"
#include "headforge/fit/global_fit.h"
#include "subdiv/fixtures.h"

namespace headforge {
namespace {

// Points on a sphere of radius `r` (deterministic, evenly spread).
RowMatX3d sphere_points(int n, double r, unsigned seed = 5) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> N(0.0, 1.0);
  RowMatX3d P(n, 3);
  for (int i = 0; i < n; ++i) P.row(i) = r * Eigen::RowVector3d(N(rng), N(rng), N(rng)).normalized();
  return P;
}

TEST(GlobalFit, SphereGrowsOntoLargerSphere) {
  const TriMesh m = test::icosphere(3);  // radius 1, 642 vertices
  PointCloud scan;
  scan.P = sphere_points(20000, 1.2);
  fit::GlobalFitOptions o;
  const fit::GlobalFitResult r = fit::fit_global(m, scan, o);
  // Start: every point 0.2 from the unit sphere. The fitted sphere is a
  // polyhedron inscribed near radius 1.2: with 642 vertices its flat faces
  // lie up to ~0.3% of the radius inside the sphere, so a mean distance
  // below 0.5% of the radius (0.006) shows the fit reached the points.
  EXPECT_NEAR(r.initial.mean, 0.2, 0.01);
  EXPECT_LT(r.final.mean, 0.006);
  const Eigen::VectorXd radii = r.V.rowwise().norm();
  EXPECT_NEAR(radii.mean(), 1.2, 0.01);
  EXPECT_LE(r.iterations.size(), static_cast<size_t>(o.max_iterations));
  for (const auto& it : r.iterations)
    std::cout << "  mean " << it.before.mean << " max " << it.before.max << " lambda " << it.smoothness << " E "
              << it.energy << " (" << it.seconds << " s)\n";
}

TEST(GlobalFit, PointToPlaneAndMeshToScanReachTheLargerSphere) {
  const TriMesh m = test::icosphere(3);
  PointCloud scan;
  scan.P = sphere_points(20000, 1.2);
  fit::GlobalFitOptions o;
  o.point_to_plane = 1.0;  // pull along the normals only
  o.mesh_to_scan = 0.5;
  const fit::GlobalFitResult r = fit::fit_global(m, scan, o);
  // Same bound as the point-to-point fit above (the inscribed polyhedron
  // lies up to ~0.3% of the radius inside the sphere): the normal-only
  // pull and the vertex-to-points term reach the same surface.
  EXPECT_LT(r.final.mean, 0.006);
  EXPECT_NEAR(r.V.rowwise().norm().mean(), 1.2, 0.01);
  EXPECT_GT(r.iterations.back().matched_vertices, m.num_vertices() / 2);
}

TEST(GlobalFit, LandmarkPullsItsPointToTheTarget) {
  const TriMesh m = test::icosphere(3);
  PointCloud scan;
  scan.P = sphere_points(20000, 1.0);
  // A landmark at vertex 0 (a corner of one of its faces), target: the same
  // point turned by 6° about z, on the sphere — a tangential pull that
  // the data term does not resist.
  int face = -1, corner = 0;
  for (int f = 0; f < m.num_faces() && face < 0; ++f)
    for (int k = 0; k < 3; ++k)
      if (m.F(f, k) == 0) face = f, corner = k;
  ASSERT_GE(face, 0);
  fit::SurfaceTarget l;
  l.face = face;
  l.bary = Eigen::Vector3d::Unit(corner);
  l.target = Eigen::AngleAxisd(6.0 * M_PI / 180.0, Eigen::Vector3d::UnitZ()) * m.V.row(0).transpose();
  const double start = (l.target - m.V.row(0).transpose()).norm();
  fit::GlobalFitOptions o;
  o.landmarks = {l};
  const fit::GlobalFitResult r = fit::fit_global(m, scan, o);
  const double end = (l.target - r.V.row(0).transpose()).norm();
  std::cout << "landmark: " << start << " -> " << end << "\n";
  // ω = 10 against the smoothness of the neighbourhood and the data: the
  // landmark closes at least 80% of the gap, and the surface stays on the
  // sphere (the mean distance bound of the fits above).
  EXPECT_LT(end, 0.2 * start);
  EXPECT_LT(r.final.mean, 0.006);
  // Without the constraint the vertex stays where it was.
  const fit::GlobalFitResult r0 = fit::fit_global(m, scan, fit::GlobalFitOptions{});
  EXPECT_GT((l.target - r0.V.row(0).transpose()).norm(), 0.9 * start);
}

// The membrane term charges every edge's change, so a stiff membrane moves
// the mesh as a whole: fitted to a translated copy of its sphere, each
// vertex moves by the translation instead of onto its nearest point (which
// the shape-preserving umbrella alone, blind to smooth sliding, allows).
TEST(GlobalFit, StiffMembraneMovesTheMeshAsAWhole) {
  const TriMesh m = test::icosphere(3);
  const Eigen::RowVector3d t(0.06, -0.03, 0.02);
  PointCloud scan;
  scan.P = sphere_points(10000, 1.0).rowwise() + t;
  auto spread = [&](const RowMatX3d& V) {
    const RowMatX3d d = V - m.V;
    return std::sqrt((d.rowwise() - t).rowwise().squaredNorm().mean());
  };
  fit::GlobalFitOptions soft;
  soft.membrane = soft.membrane_initial = 0.0;
  const fit::GlobalFitResult r0 = fit::fit_global(m, scan, soft);
  fit::GlobalFitOptions stiff;
  stiff.membrane = stiff.membrane_initial = 100.0;
  const fit::GlobalFitResult r1 = fit::fit_global(m, scan, stiff);
  std::cout << "displacement RMS off the translation: umbrella only " << spread(r0.V) << ", membrane " << spread(r1.V)
            << "\n";
  // Both reach the points (the fits' mean-distance bound above).
  EXPECT_LT(r0.final.mean, 0.006);
  EXPECT_LT(r1.final.mean, 0.006);
  // The translation is 0.07 long; with the membrane every vertex moves by it
  // to within 3% of that (κ = 100 leaves the data a little room: measured
  // 0.0004), and at least three times closer than without (measured 0.057).
  EXPECT_LT(spread(r1.V), 0.0021);
  EXPECT_LT(3.0 * spread(r1.V), spread(r0.V));
  fit::GlobalFitOptions bad;
  bad.membrane = -1.0;
  EXPECT_THROW(fit::fit_global(m, scan, bad), InvalidInput);
}

// A unit-radius open tube along z over [-1, 1] and points on a tube twice as
// long: the slide along the axis is invisible to the data. Eight weak
// landmarks (ω 0.2, the detector's 10 × 0.02) ask for a slide of 0.1 along
// it; the points hold their feet (no tangential release).
struct TubeCase {
  TriMesh m;
  PointCloud scan;
  Eigen::Vector3d slide = Eigen::Vector3d(0.0, 0.0, 0.1);
  fit::GlobalFitOptions weak;
  /// How far the tube moved along its axis (mean over the vertices).
  double moved(const RowMatX3d& V) const { return (V.col(2) - m.V.col(2)).mean(); }
};
TubeCase tube_on_longer_tube() {
  TubeCase c;
  TriMesh& m = c.m;
  PointCloud& scan = c.scan;
  constexpr int kSegments = 24, kRings = 21;
  m.V.resize(kSegments * kRings, 3);
  for (int r = 0; r < kRings; ++r)
    for (int k = 0; k < kSegments; ++k) {
      const double a = 2.0 * M_PI * k / kSegments;
      m.V.row(r * kSegments + k) << std::cos(a), std::sin(a), -1.0 + 2.0 * r / (kRings - 1);
    }
  m.F.resize(2 * kSegments * (kRings - 1), 3);
  for (int r = 0; r + 1 < kRings; ++r)
    for (int k = 0; k < kSegments; ++k) {
      const int a = r * kSegments + k, b = r * kSegments + (k + 1) % kSegments;
      const int f = 2 * (r * kSegments + k);
      m.F.row(f) << a, b, b + kSegments;
      m.F.row(f + 1) << a, b + kSegments, a + kSegments;
    }
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  scan.P.resize(20000, 3);
  for (int i = 0; i < scan.P.rows(); ++i) {
    const double a = 2.0 * M_PI * U(rng);
    scan.P.row(i) << std::cos(a), std::sin(a), -2.0 + 4.0 * U(rng);
  }
  c.weak.landmark_weight = 0.2;
  c.weak.tangential_release_steps = 0;
  for (int f = 0; f < m.num_faces(); f += m.num_faces() / 8) {
    fit::SurfaceTarget l;
    l.face = f;
    l.bary = Eigen::Vector3d::UnitX();
    l.target = m.V.row(m.F(f, 0)).transpose() + c.slide;
    c.weak.landmarks.push_back(l);
  }
  return c;
}

// The stiff start's landmark factor. An open tube (radius 1, length 2)
// fitted to points on a longer tube of the same radius: a slide along the
// axis is invisible to the data, as the neck's vertical is on a head.
// Landmarks on it ask for a slide of 0.1. Weak landmarks (ω 0.2, the
// detector's 10 × 0.02) move the tube only a little; weighted 100 × more
// during the stiff start they move it as a whole (the membrane keeps its
// shape), and the soft phase keeps the slide.
TEST(GlobalFit, StiffLandmarkFactorSlidesTheMeshWithItsLandmarks) {
  const TubeCase tube = tube_on_longer_tube();
  const TriMesh& m = tube.m;
  const PointCloud& scan = tube.scan;
  const Eigen::Vector3d& slide = tube.slide;
  const fit::GlobalFitOptions& o = tube.weak;
  auto moved = [&](const RowMatX3d& V) { return tube.moved(V); };
  const fit::GlobalFitResult weak = fit::fit_global(m, scan, o);
  fit::GlobalFitOptions anchored = o;
  anchored.stiff_landmark_factor = 100.0;
  const fit::GlobalFitResult r = fit::fit_global(m, scan, anchored);
  std::cout << "slide of the tube (of 0.1): weak landmarks " << moved(weak.V) << ", anchored " << moved(r.V) << "\n";
  // The tube stays on the points (radius within 1% of 1; the scan's points
  // beyond its ends are not fitted), and slides: measured 0.041 anchored
  // against 0.0067 with the weak landmarks alone (the data's closest points,
  // fixed during each solve, hold every step back).
  const Eigen::VectorXd radius = r.V.leftCols(2).rowwise().norm();
  EXPECT_LT((radius.array() - 1.0).abs().maxCoeff(), 0.01);
  EXPECT_GT(moved(r.V), 0.3 * slide.z());
  EXPECT_GT(moved(r.V), 4.0 * moved(weak.V));
  // Landmarks with no share of the factor (SurfaceTarget::anchor 0) pull as
  // the weak ones do.
  fit::GlobalFitOptions unanchored = anchored;
  for (fit::SurfaceTarget& l : unanchored.landmarks) l.anchor = 0.0;
  EXPECT_NEAR(moved(fit::fit_global(m, scan, unanchored).V), moved(weak.V), 1e-9);
  fit::GlobalFitOptions bad = o;
  bad.stiff_landmark_factor = -1.0;
  EXPECT_THROW(fit::fit_global(m, scan, bad), InvalidInput);
}

// Tangential release: the points hold the surface along their normals only,
// so the weak landmarks alone (no stiff-start factor) slide the tube along
// its axis, which the data cannot see.
TEST(GlobalFit, TangentialReleaseLetsTheLandmarksSlideTheMesh) {
  const TubeCase tube = tube_on_longer_tube();
  const Eigen::Vector3d& slide = tube.slide;
  const fit::GlobalFitOptions& o = tube.weak;
  auto moved = [&](const RowMatX3d& V) { return tube.moved(V); };
  const fit::GlobalFitResult held = fit::fit_global(tube.m, tube.scan, o);
  fit::GlobalFitOptions released = o;
  released.tangential_release_steps = fit::GlobalFitOptions{}.tangential_release_steps;
  const fit::GlobalFitResult r = fit::fit_global(tube.m, tube.scan, released);
  std::cout << "slide of the tube (of 0.1): held " << moved(held.V) << ", released " << moved(r.V) << "\n";
  const Eigen::VectorXd radius = r.V.leftCols(2).rowwise().norm();
  EXPECT_LT((radius.array() - 1.0).abs().maxCoeff(), 0.01);
  // Measured 0.070 released against 0.0067 held (20 steps per iteration;
  // the rest of the 0.1 is the soft membrane between the landmarks and the
  // tube's ends). Half the slide and five times the held one leave room for
  // the sampling while failing if the release does nothing.
  EXPECT_GT(moved(r.V), 0.5 * slide.z());
  EXPECT_GT(moved(r.V), 5.0 * moved(held.V));
  fit::GlobalFitOptions bad = released;
  bad.tangential_release_steps = -1;
  EXPECT_THROW(fit::fit_global(tube.m, tube.scan, bad), InvalidInput);
  bad = released;
  bad.tangential_hold = 1.5;
  EXPECT_THROW(fit::fit_global(tube.m, tube.scan, bad), InvalidInput);
  bad = released;
  bad.reference_shape = RowMatX3d::Zero(3, 3);
  EXPECT_THROW(fit::fit_global(tube.m, tube.scan, bad), InvalidInput);
}

// A landmark held along one direction (SurfaceTarget::along) is free across
// it: the tube's landmarks ask for the slide along the axis and, in the
// same targets, for a junk offset across it (0.3 outward and 0.3 around, as
// a frontal picture's outline point is off in depth). Held along the axis
// only, they slide the tube as the clean 3-D targets do and ignore the junk;
// as 3-D targets the junk pulls the landmarks off the tube and twists it.
TEST(GlobalFit, LandmarkHeldAlongADirectionIsFreeAcrossIt) {
  const TubeCase tube = tube_on_longer_tube();
  fit::GlobalFitOptions clean = tube.weak;
  clean.tangential_release_steps = fit::GlobalFitOptions{}.tangential_release_steps;
  fit::GlobalFitOptions junk = clean, along = clean;
  for (size_t k = 0; k < clean.landmarks.size(); ++k) {
    const Eigen::Vector3d p = clean.landmarks[k].target;
    const Eigen::Vector3d out(p.x(), p.y(), 0.0), around(-p.y(), p.x(), 0.0);
    junk.landmarks[k].target = along.landmarks[k].target = p + 0.3 * out + 0.3 * around;
    along.landmarks[k].along = Eigen::Vector3d(0.0, 0.0, 2.0);  // any length
  }
  const fit::GlobalFitResult rc = fit::fit_global(tube.m, tube.scan, clean);
  const fit::GlobalFitResult rj = fit::fit_global(tube.m, tube.scan, junk);
  const fit::GlobalFitResult ra = fit::fit_global(tube.m, tube.scan, along);
  // Twist: the mean turn about the axis (radians); radius: the largest
  // departure from 1 over the vertices.
  auto twist = [&](const RowMatX3d& V) {
    double t = 0.0;
    for (int v = 0; v < V.rows(); ++v)
      t += std::remainder(std::atan2(V(v, 1), V(v, 0)) - std::atan2(tube.m.V(v, 1), tube.m.V(v, 0)), 2.0 * M_PI);
    return t / V.rows();
  };
  auto radius_off = [](const RowMatX3d& V) { return (V.leftCols(2).rowwise().norm().array() - 1.0).abs().maxCoeff(); };
  std::cout << "slide (of 0.1) / twist (rad) / radius off: clean " << tube.moved(rc.V) << " / " << twist(rc.V) << " / "
            << radius_off(rc.V) << "; junk in 3-D " << tube.moved(rj.V) << " / " << twist(rj.V) << " / "
            << radius_off(rj.V) << "; junk held along the axis " << tube.moved(ra.V) << " / " << twist(ra.V) << " / "
            << radius_off(ra.V) << "\n";
  // Measured: slide 0.0737 clean and held along the axis, 0.058 with the
  // junk in 3-D; twist 0.0003 against the junk's 0.062 rad; radius off
  // 0.007 (as clean) against 0.096. The bounds leave the sampling room and
  // fail if the direction is ignored.
  EXPECT_NEAR(tube.moved(ra.V), tube.moved(rc.V), 0.1 * tube.moved(rc.V));
  EXPECT_LT(std::abs(twist(ra.V)), 0.1 * std::abs(twist(rj.V)));
  EXPECT_LT(radius_off(ra.V), 0.01);
  fit::GlobalFitOptions bad = along;
  bad.landmarks[0].along = Eigen::Vector3d(0.0, std::nan(""), 1.0);
  EXPECT_THROW(fit::fit_global(tube.m, tube.scan, bad), InvalidInput);
}

TEST(GlobalFit, ConstrainedVerticesStayAndHolesKeepTheirShape) {
  const TriMesh m = test::icosphere(3);
  PointCloud scan;
  // Points only on the lower half (z < 0) of a sphere of radius 1.1: the
  // upper half is a hole in the data.
  RowMatX3d all = sphere_points(30000, 1.1);
  std::vector<int> keep;
  for (int i = 0; i < all.rows(); ++i)
    if (all(i, 2) < 0.0) keep.push_back(i);
  scan.P.resize(static_cast<int>(keep.size()), 3);
  for (size_t i = 0; i < keep.size(); ++i) scan.P.row(static_cast<int>(i)) = all.row(keep[i]);
  fit::GlobalFitOptions o;
  // Constrain the north pole region.
  for (int v = 0; v < m.num_vertices(); ++v)
    if (m.V(v, 2) > 0.95) o.constrained_vertices.push_back(v);
  ASSERT_FALSE(o.constrained_vertices.empty());
  const fit::GlobalFitResult r = fit::fit_global(m, scan, o);
  // Constrained vertices: ν = 10 against smoothness 0.5 — they move by a
  // small fraction of the 0.1 the data pulls the surface outward.
  for (int v : o.constrained_vertices) EXPECT_LT((r.V.row(v) - m.V.row(v)).norm(), 0.03);
  // The hole keeps a round shape: upper-half vertices do not collapse
  // toward the centre (all radii within [0.95, 1.15]).
  for (int v = 0; v < m.num_vertices(); ++v)
    if (m.V(v, 2) > 0.2) {
      const double rad = r.V.row(v).norm();
      EXPECT_GT(rad, 0.95);
      EXPECT_LT(rad, 1.15);
    }
  // The data half is fitted.
  EXPECT_LT(r.final.mean, 0.01);
}

// A plane with an opening, scanned with the data behind the opening (an
// eyeball seen through an open eye) reaching under the opening's rim: those
// points pull the rim back unless they are left out as seen through it.
TEST(GlobalFit, PointsFarBehindAnOpeningAreLeftOut) {
  // 21 × 21 grid over [0, 1]², spacing 0.05, without the 4 × 4 cells at
  // (8..11, 8..11): the opening spans [0.4, 0.6]².
  const TriMesh full = test::grid(21);
  TriMesh m = full;
  m.F.resize(0, 3);
  for (int f = 0; f < full.num_faces(); ++f) {
    const Eigen::RowVector3d c = (full.V.row(full.F(f, 0)) + full.V.row(full.F(f, 1)) + full.V.row(full.F(f, 2))) / 3.0;
    if (c.x() > 0.4 && c.x() < 0.6 && c.y() > 0.4 && c.y() < 0.6) continue;
    m.F.conservativeResize(m.F.rows() + 1, 3);
    m.F.row(m.F.rows() - 1) = full.F.row(f);
  }
  // The skin: points on the plane z = 0 (every 0.01) but in the opening;
  // behind it, 0.01 back (3.5 τ: τ = 0.002 × the diagonal 1.41), a disc of
  // points of radius 0.2 around the opening's centre, 4 times as dense,
  // reaching 0.1 under the rim.
  std::vector<Eigen::RowVector3d> pts;
  for (int j = 0; j <= 100; ++j)
    for (int i = 0; i <= 100; ++i) {
      const double x = i / 100.0, y = j / 100.0;
      if (!(x > 0.4 && x < 0.6 && y > 0.4 && y < 0.6)) pts.emplace_back(x, y, 0.0);
    }
  for (int j = 0; j <= 200; ++j)
    for (int i = 0; i <= 200; ++i) {
      const double x = 0.3 + 0.4 * i / 200.0, y = 0.3 + 0.4 * j / 200.0;
      if (std::hypot(x - 0.5, y - 0.5) <= 0.2) pts.emplace_back(x, y, -0.01);
    }
  PointCloud scan;
  scan.P.resize(static_cast<int>(pts.size()), 3);
  for (size_t i = 0; i < pts.size(); ++i) scan.P.row(static_cast<int>(i)) = pts[i];
  fit::GlobalFitOptions o;
  o.max_iterations = 15;
  // The vertices within 0.1 of the opening (its rim and 2 rings).
  std::vector<int> near;
  for (int v = 0; v < m.num_vertices(); ++v) {
    const double dx = std::max({0.4 - m.V(v, 0), m.V(v, 0) - 0.6, 0.0}), dy = std::max({0.4 - m.V(v, 1), m.V(v, 1) - 0.6, 0.0});
    if (std::hypot(dx, dy) <= 0.1 + 1e-9) near.push_back(v);
  }
  auto mean_depth = [&](const fit::GlobalFitResult& r) {
    double sum = 0.0;
    for (int v : near) sum += -r.V(v, 2);
    return sum / static_cast<double>(near.size());
  };
  const fit::GlobalFitResult pulled = fit::fit_global(m, scan, o);
  o.opening_vertices = near;
  const fit::GlobalFitResult kept = fit::fit_global(m, scan, o);
  std::cout << "rim depth: " << mean_depth(pulled) << " with the points behind, " << mean_depth(kept)
            << " without (" << kept.iterations.back().behind_openings << " left out)\n";
  // Used, the points behind pull the rim back by a good part of their 0.01
  // (they outnumber the skin points under the rim's faces); left out, the
  // rim stays on the plane: only exact plane points remain, so it moves by
  // far less than the 0.3 τ ≈ 0.001 the noise-free fit could be off.
  EXPECT_GT(mean_depth(pulled), 0.003);
  EXPECT_LT(std::abs(mean_depth(kept)), 0.001);
  EXPECT_GT(kept.iterations.back().behind_openings, 1000);
  EXPECT_EQ(pulled.iterations.back().behind_openings, 0);
  // With a limit of 4 τ (0.011) the points 0.01 behind are kept.
  o.behind_opening = 4.0;
  EXPECT_EQ(fit::fit_global(m, scan, o).iterations.front().behind_openings, 0);
}

TEST(GlobalFit, RejectsBadInput) {
  const TriMesh m = test::icosphere(1);
  PointCloud empty;
  EXPECT_THROW(fit::fit_global(m, empty), InvalidInput);
  PointCloud scan;
  scan.P = sphere_points(100, 1.0);
  fit::GlobalFitOptions o;
  o.binding_edges.push_back({0, 10000});
  EXPECT_THROW(fit::fit_global(m, scan, o), InvalidInput);
  o.binding_edges.clear();
  o.smoothness = -1;
  EXPECT_THROW(fit::fit_global(m, scan, o), InvalidInput);
  o.smoothness = 0.5;
  o.opening_vertices = {m.num_vertices()};
  EXPECT_THROW(fit::fit_global(m, scan, o), InvalidInput);
  o.opening_vertices.clear();
  o.behind_opening = -1.0;
  EXPECT_THROW(fit::fit_global(m, scan, o), InvalidInput);
}

// The ICT generic skin placed by its best affine map onto another identity
// (what a good initial alignment gives), then fitted to a simulated scan of
// that identity with noise, outliers and holes.
TEST(GlobalFit, IctSkinReachesAnotherIdentity) {
  HEADFORGE_REQUIRE_DATA(dir, "ict/generic_neutral_mesh.obj");
  const TriMesh generic = generic::read_ict_skin(dir);
  const TriMesh identity = generic::read_ict_skin(dir.parent_path() / "identity007.obj");
  test::ScanImitation s;
  s.points = test::sanitized_build() ? 10000 : 100000;  // the noise is 0.1% of the diagonal
  const PointCloud scan = test::imitate_scan(identity, s);
  TriMesh start = generic;
  start.V = test::apply(align::register_landmarks(generic.V, identity.V).transform, generic.V);
  const double diag = bounding_box(scan.P).diagonal();
  double corr_ours = 0.0, corr_thesis = 0.0;
  for (const fit::SmoothnessTerm term : {fit::SmoothnessTerm::UmbrellaOfDisplacement, fit::SmoothnessTerm::Umbrella}) {
    fit::GlobalFitOptions o;
    o.smoothness_term = term;
    // The sanitizer run's 10,000 points are fewer than the 11,248 vertices:
    // released (the points holding the surface along the normals only) and
    // without landmarks nothing places the vertices along the surface, and
    // they drift (measured 0.063 → 0.065 cm); held, they keep the start's
    // placement.
    if (test::sanitized_build()) o.tangential_release_steps = 0;
    // The thesis's term keeps creeping (it shrinks the mesh where data is
    // thin); six iterations show the trend and keep the test short.
    if (term == fit::SmoothnessTerm::Umbrella) {
      if (test::sanitized_build()) continue;  // the comparison is too slow under the sanitizers
      o.max_iterations = 6;
    }
    const fit::GlobalFitResult r = fit::fit_global(start, scan, o);
    const double corr0 = (start.V - identity.V).rowwise().norm().mean();
    const double corr = (r.V - identity.V).rowwise().norm().mean();
    std::cout << (term == fit::SmoothnessTerm::Umbrella ? "umbrella" : "umbrella of displacement") << ": "
              << r.iterations.size() << " iterations, " << r.seconds << " s; distance mean "
              << 100 * r.initial.mean / diag << "% -> " << 100 * r.final.mean / diag << "%, max "
              << 100 * r.initial.max / diag << "% -> " << 100 * r.final.max / diag << "%; vertex error mean "
              << corr0 << " -> " << corr << " cm\n";
    for (const auto& it : r.iterations)
      std::cout << "  mean " << 100 * it.before.mean / diag << "% max " << 100 * it.before.max / diag << "% lambda "
                << it.smoothness << " weighted " << it.weighted_points << " (" << it.seconds << " s)\n";
    if (term == fit::SmoothnessTerm::UmbrellaOfDisplacement) {
      corr_ours = corr;
      // The noise is σ = 0.1% of the diagonal per axis, so points lie on
      // average σ·√(2/π) ≈ 0.08% from the true surface: a mean below 0.13%
      // is close to that floor (start 0.18%; measured 0.11%).
      EXPECT_LT(r.final.mean / diag, 0.0013);
      // The vertices come closer to the true identity's (measured 0.063 →
      // 0.040 cm with the tangential release, 0.034 cm held, 0.046 cm held
      // without the stiff start and the membrane: the bound of 0.7 × the
      // start fails without them): the fit follows the person, not only the
      // points. The start is the best affine map through all vertices and
      // there are no landmarks, so the release has nothing to give here and
      // costs 0.006 cm. The sanitizer run has 10,000 points for 11,248
      // vertices, too few to follow as closely (measured 0.063 → 0.054 cm
      // held, before the membrane).
      EXPECT_LT(corr, (test::sanitized_build() ? 0.95 : 0.70) * corr0);
    } else {
      corr_thesis = corr;
    }
  }
  // The thesis's umbrella term flattens the head where the data has holes:
  // its vertex error stays higher (measured 0.063 → 0.127 cm in 6 iterations
  // without the membrane, 0.049 cm with it).
  if (!test::sanitized_build()) {
    EXPECT_LT(corr_ours, corr_thesis);
  }
}

}  // namespace
}  // namespace headforge
