// Stage 1 of scan fitting: silhouette rasterisation and the silhouette-based
// affine alignment with automatic orientation.
#include <gtest/gtest.h>

#include <cstdlib>
#include <iostream>

#include "fit_fixtures.h"
#include "headforge/core/errors.h"
#include "headforge/fit/initial_alignment.h"
#include "headforge/io/packaged_data.h"
#include "headforge/viz/image.h"

namespace headforge {
namespace {

using fit::ClipPlane;
using fit::Silhouettes;
using fit::SilhouetteGrid;

// Where tests write their pictures for people to look at: $HEADFORGE_TEST_OUTPUT,
// or nothing.
std::optional<std::filesystem::path> picture_dir() {
  const char* env = std::getenv("HEADFORGE_TEST_OUTPUT");
  if (!env || !*env) return std::nullopt;
  std::filesystem::create_directories(env);
  return std::filesystem::path(env);
}

TriMesh unit_square_xy(double z = 0.0) {
  TriMesh m;
  m.V.resize(4, 3);
  m.V << 0, 0, z, 1, 0, z, 1, 1, z, 0, 1, z;
  m.F.resize(2, 3);
  m.F << 0, 1, 2, 0, 2, 3;
  return m;
}

TEST(Silhouette, SquareCoversExactlyThePixelCentresInside) {
  // Grid: origin 0, 0.1 units per pixel, 20 pixels: the unit square covers
  // the pixel centres 0.05 .. 0.95, i.e. 10 × 10 pixels in the view along z.
  SilhouetteGrid g;
  g.origin = Eigen::Vector3d(0, 0, -1);
  g.pixel_size = 0.1;
  g.resolution = 20;
  const TriMesh sq = unit_square_xy(0.0);
  Silhouettes s;
  fit::rasterize_mesh(sq.V, sq.F, g, {}, s);
  EXPECT_EQ(s.count(2), 100);
  // Edge-on views: the square is a segment of zero area in x-z and y-z.
  EXPECT_EQ(s.count(0), 0);
  EXPECT_EQ(s.count(1), 0);
  // Clipped at x ≥ 0.5: columns with centres 0.55 .. 0.95 remain.
  Silhouettes c;
  fit::rasterize_mesh(sq.V, sq.F, g, {ClipPlane(1, 0, 0, -0.5)}, c);
  EXPECT_EQ(c.count(2), 50);
  // Reversed winding gives the same pixels.
  TriMesh rev = sq;
  rev.F.col(1).swap(rev.F.col(2));
  Silhouettes r;
  fit::rasterize_mesh(rev.V, rev.F, g, {}, r);
  EXPECT_EQ(fit::xor_count(s, r, 2), 0);
}

TEST(Silhouette, SplatsAndHoleFilling) {
  SilhouetteGrid g;
  g.pixel_size = 1.0;
  g.resolution = 32;
  // One point, no radius: exactly the pixel containing it.
  RowMatX3d p(1, 3);
  p << 10.2, 5.7, 3.3;
  Silhouettes s;
  fit::splat_points(p, Eigen::VectorXd(), g, {}, s);
  EXPECT_EQ(s.count(2), 1);
  EXPECT_EQ(s.mask[2][5 * 32 + 10], 1);
  // Radius 3 at a pixel centre: the centres within 3 pixels, 29 of them
  // (the lattice points of a disc of radius 3).
  p << 10.5, 10.5, 10.5;
  Eigen::VectorXd r(1);
  r << 3.0;
  fit::splat_points(p, r, g, {}, s);
  EXPECT_EQ(s.count(2), 29);
  // A ring of points with a hole: filling closes it.
  RowMatX3d ring(400, 3);
  for (int i = 0; i < 400; ++i) {
    const double a = 2 * M_PI * i / 400;
    ring.row(i) << 16 + 8 * std::cos(a), 16 + 8 * std::sin(a), 16;
  }
  fit::splat_points(ring, Eigen::VectorXd::Constant(400, 0.8), g, {}, s);
  const int ring_pixels = s.count(2);
  fit::fill_enclosed_holes(s);
  // The ring of radius 8 drawn with splats of radius 0.8 covers a band of
  // about 2π·8·1.6 ≈ 80 pixels; filled, the disc of radius 8.8 has about
  // π·8.8² ≈ 243 pixels (lattice counts differ by a few per cent).
  EXPECT_LT(ring_pixels, 120);
  EXPECT_GT(s.count(2), 225);
  EXPECT_LT(s.count(2), 260);
}

TEST(Silhouette, TransformedPlaneKeepsTheImagesOfKeptPoints) {
  const ClipPlane p(0.3, -1.0, 0.2, 0.5);
  Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
  M.topLeftCorner<3, 3>() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix() *
                            Eigen::Vector3d(2.0, 0.5, 3.0).asDiagonal();
  M.topRightCorner<3, 1>() << 4, -2, 1;
  const ClipPlane q = fit::transform_plane(p, M);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> U(-5, 5);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d x(U(rng), U(rng), U(rng));
    const Eigen::Vector3d y = M.topLeftCorner<3, 3>() * x + M.topRightCorner<3, 1>();
    EXPECT_EQ(fit::kept_by_planes({p}, x), fit::kept_by_planes({q}, y));
  }
}

TEST(InitialAlignment, TwentyFourDistinctProperRotations) {
  const auto R = fit::axis_aligned_rotations();
  ASSERT_EQ(R.size(), 24u);
  EXPECT_TRUE(R[0].isIdentity());
  for (size_t i = 0; i < R.size(); ++i) {
    EXPECT_NEAR(R[i].determinant(), 1.0, 1e-12);
    for (size_t j = 0; j < i; ++j) EXPECT_GT((R[i] - R[j]).norm(), 1.0);
  }
}

TEST(InitialAlignment, RejectsBadScans) {
  const TriMesh gen = test::icosahedron();
  PointCloud empty;
  EXPECT_THROW(fit::align_silhouettes(gen, empty), InvalidInput);
  PointCloud plane;
  plane.P.resize(500, 3);
  for (int i = 0; i < 500; ++i) plane.P.row(i) << i % 25, i / 25, 0.0;
  EXPECT_THROW(fit::align_silhouettes(gen, plane), InvalidInput);
  PointCloud nan = plane;
  nan.P(7, 2) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(fit::align_silhouettes(gen, nan), InvalidInput);
  fit::SilhouetteAlignOptions o;
  o.up = Eigen::Vector3d::Zero();
  PointCloud cloud;
  cloud.P = RowMatX3d::Random(500, 3);
  EXPECT_THROW(fit::align_silhouettes(gen, cloud, o), InvalidInput);
}

// ---- the ICT heads ----

struct Placement {
  const char* name;
  double scale;       // units: cm → scale × cm
  Eigen::Matrix3d R;  // head rotation in the scan
  Eigen::Vector3d t;
};

Eigen::Matrix3d rot(double deg, const Eigen::Vector3d& axis) {
  return Eigen::AngleAxisd(deg * M_PI / 180.0, axis.normalized()).toRotationMatrix();
}

struct IctCase {
  TriMesh generic;    // neutral skin (cm)
  TriMesh identity;   // another person (cm), same topology
  PointCloud scan0;   // samples of identity in its own frame
  Eigen::Matrix4d A;  // best affine generic → identity (least squares on corresponding vertices)
};

const IctCase& ict_case(const std::filesystem::path& dir) {
  static IctCase c = [&] {
    IctCase k;
    k.generic = generic::read_ict_skin(dir / "generic_neutral_mesh.obj");
    k.identity = generic::read_ict_skin(dir / "identity007.obj");
    test::ScanImitation s;
    s.points = test::sanitized_build() ? 10000 : 60000;
    k.scan0 = test::imitate_scan(k.identity, s);
    k.A = align::register_landmarks(k.generic.V, k.identity.V).transform;
    return k;
  }();
  return c;
}

// The generic head's neck clipping plane as its annotations place it, on
// the ICT skin (cm): 1 cm below the menton (ICT landmark 8, y = −7.57). The
// annotations also have a back-of-head plane; with scanner holes at the
// crown it removes the far side that covers them and makes the match worse
// (see docs/fit.md), so the fit uses the neck plane only by default.
std::vector<ClipPlane> ict_neck_plane() { return {ClipPlane(0, 1, 0, 8.57)}; }

struct AlignmentErrors {
  double corr_mean_pct = 0;  // mean |T(g_v) − truth(v)| over skin vertices, % of scan diagonal
  double rot_deg = 0;        // rotation of T vs rotation of the best affine
  double scale_err = 0;      // relative error of the mean scale cbrt(det)
  double best_corr_pct = 0;  // the same correspondence error for the best affine itself
};

AlignmentErrors measure(const IctCase& c, const Eigen::Matrix4d& M, const Eigen::Matrix4d& T, double diag) {
  AlignmentErrors e;
  const RowMatX3d truth = test::apply(M, c.identity.V);
  const RowMatX3d ours = test::apply(T, c.generic.V);
  const RowMatX3d best = test::apply(M * c.A, c.generic.V);
  e.corr_mean_pct = 100.0 * (ours - truth).rowwise().norm().mean() / diag;
  e.best_corr_pct = 100.0 * (best - truth).rowwise().norm().mean() / diag;
  const Eigen::Matrix3d Lt = (M * c.A).topLeftCorner<3, 3>();
  const Eigen::Matrix3d Lo = T.topLeftCorner<3, 3>();
  e.rot_deg = test::rotation_angle_deg(test::polar_rotation(Lt), test::polar_rotation(Lo));
  e.scale_err = std::cbrt(Lo.determinant()) / std::cbrt(Lt.determinant()) - 1.0;
  return e;
}

class IctPlacement : public ::testing::TestWithParam<int> {};

std::vector<Placement> placements() {
  const Eigen::Vector3d X = Eigen::Vector3d::UnitX(), Y = Eigen::Vector3d::UnitY(), Z = Eigen::Vector3d::UnitZ();
  return {
      {"mm_x90", 10.0, rot(90, X) * rot(6, Z), Eigen::Vector3d(-50, 20, 10)},
      {"mm_y180", 10.0, rot(180, Y) * rot(-8, Y), Eigen::Vector3d(0, 0, -500)},
      {"m_z90_x180", 0.01, rot(90, Z) * rot(180, X) * rot(5, X), Eigen::Vector3d(0.3, 1.2, -0.7)},
  };
}

TEST_P(IctPlacement, RecoversTheKnownPlacement) {
  HEADFORGE_REQUIRE_DATA(dir, "ict/generic_neutral_mesh.obj");
  // Under the sanitizers only one placement runs, on coarser grids.
  if (test::sanitized_build() && GetParam() != 0) GTEST_SKIP() << "shortened under the sanitizers";
  const IctCase& c = ict_case(dir.parent_path());
  const Placement p = placements()[GetParam()];
  const Eigen::Matrix4d M = test::similarity(p.scale, p.R, p.t);
  PointCloud scan;
  scan.P = test::apply(M, c.scan0.P);
  const double diag = bounding_box(scan.P).diagonal();
  fit::SilhouetteAlignOptions o;
  o.clip_planes = ict_neck_plane();
  if (test::sanitized_build()) o.resolutions = {32, 64, 96};
  const fit::SilhouetteAlignResult r = fit::align_silhouettes(c.generic, scan, o);
  const AlignmentErrors e = measure(c, M, r.transform, diag);
  const Eigen::Vector3d cg = c.generic.V.colwise().mean().transpose();
  const Eigen::Matrix4d best = M * c.A;
  const double centroid_pct = 100.0 *
                              ((r.transform.topLeftCorner<3, 3>() * cg + r.transform.topRightCorner<3, 1>()) -
                               (best.topLeftCorner<3, 3>() * cg + best.topRightCorner<3, 1>()))
                                  .norm() /
                              diag;
  std::cout << p.name << ": orientation " << r.orientation_index << ", XOR " << r.initial_xor_score << " -> "
            << r.xor_score << ", " << r.evaluations << " evaluations, " << r.seconds << " s (prepare "
            << r.prepare_seconds << " s, orientations " << r.orientation_seconds
            << " s); vertex correspondence mean " << e.corr_mean_pct << "% of the diagonal (best affine "
            << e.best_corr_pct << "%), centroid " << centroid_pct << "%, rotation error " << e.rot_deg
            << " deg, scale error " << 100 * e.scale_err << "%\n";
  for (const auto& l : r.levels)
    std::cout << "  grid " << l.resolution << ": " << l.score_before << " -> " << l.score_after << " in "
              << l.evaluations << " evaluations, " << l.seconds << " s\n";
  if (auto out = picture_dir())
    viz::write_png(fit::silhouette_overlay(c.generic, scan, r.transform, o, 256, p.name),
                   *out / (std::string("align_") + p.name + ".png"));
  // The right one of the 24 orientations is found: any wrong one is ≥ 90°
  // off. Within it, the rotation error stays below 4°: one pixel of the
  // finest grid (1/192 of 1.4 × the head's extent) at the head's half
  // extent is 0.8°; five placements measured 0.3°–2.4° (docs/fit.md).
  EXPECT_LT(e.rot_deg, 4.0);
  // The mean scale (cube root of the determinant) within 5%: the scan's
  // holes at the crown and under the chin shorten its silhouettes, which
  // the affine map follows (measured −1.6% to −3.6%).
  EXPECT_LT(std::abs(e.scale_err), 0.05);
  // Head centre within 1.5% of the diagonal (measured 0.3%–0.8%).
  EXPECT_LT(centroid_pct, 1.5);
  // Mean vertex correspondence within 2.5% of the diagonal (measured
  // 1.3%–1.9%; the thesis reports 1.1%–1.5% mean point-to-surface distance
  // after this stage, and correspondence errors, which include sliding
  // along the surface, are larger). The best affine map from known
  // correspondences reaches 0.13%: the rest is what the later stages fix.
  EXPECT_LT(e.corr_mean_pct, 2.5);
}

INSTANTIATE_TEST_SUITE_P(Ict, IctPlacement, ::testing::Range(0, 3));

}  // namespace
}  // namespace headforge

namespace headforge {
namespace {

// Real scans: the ICT skin stands in for the generic head. No ground truth;
// the silhouettes must match well and the head must come out upright.
struct RealScan {
  const char* name;
  std::filesystem::path path;
  Eigen::Vector3d up;  // known up direction of the scan
};

void align_real_scan(const RealScan& s, const std::filesystem::path& generic_obj) {
  const TriMesh generic = generic::read_ict_skin(generic_obj);
  const PointCloud scan = io::read_point_cloud(s.path);
  fit::SilhouetteAlignOptions o;
  o.clip_planes = ict_neck_plane();
  const fit::SilhouetteAlignResult r = fit::align_silhouettes(generic, scan, o);
  const Eigen::Vector3d up = r.rotation * Eigen::Vector3d::UnitY();
  const Eigen::Vector3d fwd = r.rotation * Eigen::Vector3d::UnitZ();
  std::cout << s.name << ": " << scan.size() << " points, orientation " << r.orientation_index << ", XOR "
            << r.initial_xor_score << " -> " << r.xor_score << ", " << r.evaluations << " evaluations, " << r.seconds
            << " s; generic up maps to " << up.transpose() << ", forward to " << fwd.transpose() << "\n";
  if (auto out = picture_dir())
    viz::write_png(fit::silhouette_overlay(generic, scan, r.transform, o, 256, s.name),
                   *out / (std::string("align_") + s.name + ".png"));
  // Upright within 25°: the silhouettes fix the up axis well, the exact
  // tilt of a mannequin or a posed scan is not known better than that.
  EXPECT_GT(up.dot(s.up), std::cos(25.0 * M_PI / 180.0));
  // The silhouettes match to within 10% of the scan's silhouette area
  // (measured 4.2% mannequin, 5.1% Lee Perry-Smith; the generic stand-in has
  // no horns, shoulders or hair, and another face).
  EXPECT_LT(r.xor_score, 0.10);
}

TEST(InitialAlignmentRealScans, CgalMannequin) {
  HEADFORGE_REQUIRE_DATA(generic, "ict/generic_neutral_mesh.obj");
  HEADFORGE_REQUIRE_CGAL_DEMO(path, "data/meshes/mannequin-devil.off");
  align_real_scan({"mannequin", path, Eigen::Vector3d::UnitZ()}, generic);
}

TEST(InitialAlignmentRealScans, LeePerrySmith) {
  HEADFORGE_REQUIRE_DATA(generic, "ict/generic_neutral_mesh.obj");
  HEADFORGE_REQUIRE_DATA(scan, "scans/lee_perry_smith/LeePerrySmith.obj");
  align_real_scan({"lee_perry_smith", scan, Eigen::Vector3d::UnitY()}, generic);
}

}  // namespace
}  // namespace headforge
