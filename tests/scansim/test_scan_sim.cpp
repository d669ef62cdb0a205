// The virtual range scanner: noise statistics, holes, visibility,
// determinism, truth records, and the peers' "Realistic scan" conditions.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>

#include "headforge/core/errors.h"
#include "headforge/core/geometry.h"
#include "headforge/core/mesh_index.h"
#include "headforge/generic/ict_source.h"
#include "headforge/io/mesh_io.h"
#include "headforge/scansim/scan_sim.h"
#include "helpers.h"

namespace headforge::scansim {
namespace {

/// A geodesic sphere of radius 100 (tests/helpers.h).
TriMesh sphere(int levels) { return test::geodesic_sphere(100.0, levels); }

ScanOptions basic(int points) {
  ScanOptions o;
  o.views = {{0, 0}, {90, 0}, {180, 0}, {-90, 0}, {0, 89}, {0, -89}};
  o.points = points;
  o.resolution = 400;
  return o;
}

Eigen::Vector3d bary_point(const TriMesh& m, int f, const Eigen::Vector3d& b) {
  return b[0] * m.V.row(m.F(f, 0)).transpose() + b[1] * m.V.row(m.F(f, 1)).transpose() +
         b[2] * m.V.row(m.F(f, 2)).transpose();
}

TEST(ScanSim, NoiseIsGaussianWithTheGivenSigma) {
  const TriMesh m = sphere(3);
  ScanOptions o = basic(20000);
  o.noise = 0.001;  // of the diagonal (≈ 346): σ ≈ 0.346
  const ScanResult r = simulate_scan(m, o);
  ASSERT_EQ(r.cloud.size(), 20000);
  EXPECT_NEAR(r.noise_sigma, 0.001 * r.diagonal, 1e-12);
  const RowMatX3d e = r.cloud.P - r.clean;  // no misregistration: pure noise
  const double n = static_cast<double>(e.size());
  const double mean = e.sum() / n;
  const double sd = std::sqrt((e.array() - mean).square().sum() / (n - 1));
  // 60,000 draws: the standard error of the mean is σ/245 and of the
  // standard deviation σ/346; 5σ/245 and 2% (7 standard errors) are loose
  // enough never to fail by chance and tight enough to catch a wrong σ.
  EXPECT_LT(std::abs(mean), 5.0 * r.noise_sigma / std::sqrt(n));
  EXPECT_NEAR(sd, r.noise_sigma, 0.02 * r.noise_sigma);
  // Fourth moment of a Gaussian: 3σ⁴ (kurtosis 3); its estimate from 60,000
  // draws has a standard error of about 0.02, so ±0.15 rejects uniform (1.8)
  // or Laplace (6) noise.
  const double k = (e.array() - mean).pow(4).sum() / n / std::pow(sd, 4);
  EXPECT_NEAR(k, 3.0, 0.15);
}

TEST(ScanSim, TruthRecordsGiveTheSampledSurfacePoint) {
  const TriMesh m = sphere(2);
  ScanOptions o = basic(5000);
  o.noise = 0.0005;
  o.outliers = 0.02;
  o.outlier_margin = 0.1;
  const ScanResult r = simulate_scan(m, o);
  ASSERT_EQ(r.cloud.size(), 5000);
  EXPECT_EQ(r.outlier_points, 100);
  int outliers = 0;
  const Aabb box = bounding_box(m.V);
  for (int i = 0; i < r.cloud.size(); ++i) {
    const int f = r.source_face[i];
    EXPECT_EQ(r.cloud.scalars.at("source_face")[i], f);
    if (f < 0) {
      ++outliers;
      EXPECT_EQ(r.view[i], -1);
      EXPECT_EQ(r.bary(i, 0), -1.0);
      const Eigen::Vector3d p = r.cloud.P.row(i).transpose();
      // Inside the box enlarged by 10% of the diagonal on each side.
      EXPECT_TRUE((p.array() >= box.min.array() - 0.1 * r.diagonal - 1e-9).all());
      EXPECT_TRUE((p.array() <= box.max.array() + 0.1 * r.diagonal + 1e-9).all());
      continue;
    }
    const Eigen::Vector3d b = r.bary.row(i).transpose();
    EXPECT_NEAR(b.sum(), 1.0, 1e-12);
    EXPECT_GE(b.minCoeff(), 0.0);
    // The clean position is exactly the recorded surface point (rounding only).
    EXPECT_LT((bary_point(m, f, b) - r.clean.row(i).transpose()).norm(), 1e-9);
    EXPECT_EQ(r.cloud.scalars.at("bary1")[i], b[1]);
    // Noise 0.0005 × 346 ≈ 0.17 per coordinate: 6σ·√3 ≈ 1.8 bounds it for
    // 5,000 points (P(|N| > 6σ) ≈ 2e-9 per coordinate).
    EXPECT_LT((r.cloud.P.row(i) - r.clean.row(i)).norm(), 6.0 * std::sqrt(3.0) * r.noise_sigma);
  }
  EXPECT_EQ(outliers, 100);
}

TEST(ScanSim, MisregistrationIsOneRigidMotionPerView) {
  const TriMesh m = sphere(2);
  ScanOptions o = basic(3000);
  o.misregistration_deg = 0.5;
  o.misregistration = 0.002;  // of the diagonal (≈ 346): 0.69
  const ScanResult r = simulate_scan(m, o);
  ASSERT_EQ(r.view_motion.size(), o.views.size());
  const Eigen::Vector3d c = bounding_box(m.V).center();
  for (const Eigen::Isometry3d& M : r.view_motion) {
    // Rotation of 0.5° and a shift of 0.69 at the box centre.
    EXPECT_NEAR(Eigen::AngleAxisd(M.linear()).angle() * 180.0 / M_PI, 0.5, 1e-9);
    EXPECT_NEAR((M * c - c).norm(), 0.002 * r.diagonal, 1e-9);
  }
  // Without noise every point is its view's motion applied to the clean sample.
  for (int i = 0; i < r.cloud.size(); ++i) {
    ASSERT_GE(r.view[i], 0);
    const Eigen::Vector3d expect = r.view_motion[static_cast<size_t>(r.view[i])] * Eigen::Vector3d(r.clean.row(i));
    EXPECT_LT((expect - r.cloud.P.row(i).transpose()).norm(), 1e-9);
  }
}

TEST(ScanSim, SameSeedSameScanOtherSeedOtherScan) {
  const TriMesh m = sphere(2);
  ScanOptions o = basic(3000);
  o.noise = 0.001;
  o.outliers = 0.01;
  o.misregistration_deg = 0.2;
  o.misregistration = 0.001;
  o.hair_removal = 0.5;
  const ScanResult a = simulate_scan(m, o), b = simulate_scan(m, o);
  EXPECT_TRUE(a.cloud.P == b.cloud.P);
  EXPECT_TRUE(a.source_face == b.source_face);
  o.seed = 2;
  const ScanResult c = simulate_scan(m, o);
  EXPECT_FALSE(a.cloud.P == c.cloud.P);
}

TEST(ScanSim, HoleRegionsAreEmpty) {
  const TriMesh m = sphere(3);
  ScanOptions o = basic(20000);
  o.hair_removal = 1.0;
  o.hair_top = 0.35;
  o.hair_back_above = 0.2;
  o.neck_cut = 0.1;
  o.chin_removal = 1.0;
  o.ear_removal = 1.0;
  const ScanResult r = simulate_scan(m, o);
  // Box of the sphere: c = 0, half-extent 100 (head frame = mesh frame).
  int top = 0, back = 0, neck = 0, kept = 0;
  for (int i = 0; i < r.cloud.size(); ++i) {
    if (r.source_face[i] < 0) continue;
    const Eigen::Vector3d q = r.clean.row(i).transpose();
    ++kept;
    // The hole tests use the clean sample, so the regions are exact.
    if (q.y() > 35.0) ++top;
    if (q.y() > 20.0 && q.z() < 0.0) ++back;
    if (q.y() < -100.0 + 0.1 * 200.0) ++neck;
  }
  EXPECT_EQ(kept, 20000);
  EXPECT_EQ(top, 0);
  EXPECT_EQ(back, 0);
  EXPECT_EQ(neck, 0);
  // Under the chin: the face normal points down (n_y < −0.5; on the sphere
  // y < −50 up to the facet's tilt) in front (z > 0); behind the ears: normal
  // backward (n_z < −0.3), |x| > 55, |y| < 30. Faceting tilts a facet's
  // normal from the sphere's by up to ≈ 4.6° at this level (sin ≈ 0.08):
  // margins of 0.12 on the normal components.
  int chin = 0, ears = 0;
  for (int i = 0; i < r.cloud.size(); ++i) {
    if (r.source_face[i] < 0) continue;
    const Eigen::Vector3d q = r.clean.row(i).transpose();
    if (q.y() < -62.0 && q.z() > 5.0) ++chin;
    if (q.z() < -42.0 && std::abs(q.x()) > 60.0 && std::abs(q.y()) < 25.0) ++ears;
  }
  EXPECT_EQ(chin, 0);
  EXPECT_EQ(ears, 0);
  // Removal fractions are probabilities: with 0.5 about half remain.
  ScanOptions half = basic(20000);
  half.hair_removal = 0.5;
  half.hair_top = 0.0;  // the whole upper half is "hair"
  const ScanResult h = simulate_scan(m, half);
  int upper = 0;
  for (int i = 0; i < h.cloud.size(); ++i) upper += h.clean(i, 1) > 0.0;
  // Without holes half the samples are in y > 0; keeping half of those gives
  // 1/3 of the kept points there (binomial, standard deviation 0.0033; the
  // ±0.02 band is six of them).
  EXPECT_NEAR(upper / 20000.0, 1.0 / 3.0, 0.02);
}

TEST(ScanSim, NoPointOnASurfaceNoViewSees) {
  // A front square at z = 10 hides a smaller square at z = 0 from a single
  // view along +Z: no sample of the back square may be kept.
  TriMesh m;
  m.V.resize(8, 3);
  m.V << -50, -50, 10, 50, -50, 10, 50, 50, 10, -50, 50, 10,  // front 100×100
      -30, -30, 0, 30, -30, 0, 30, 30, 0, -30, 30, 0;         // back 60×60
  m.F.resize(4, 3);
  m.F << 0, 1, 2, 0, 2, 3, 4, 5, 6, 4, 6, 7;
  ScanOptions o;
  o.views = {{0, 0}};
  o.points = 5000;
  o.resolution = 200;
  const ScanResult r = simulate_scan(m, o);
  for (int i = 0; i < r.cloud.size(); ++i) EXPECT_LT(r.source_face[i], 2) << "point " << i << " on the hidden square";
  // Seen from the side as well, the back square appears: both views see the
  // front square edge-on or face-on, the 45° view sees the back square's
  // uncovered strip only if it sticks out — it does not (it is inside the
  // front square's shadow for azimuths up to atan(20/10) ≈ 63°).
  o.views = {{45, 0}};
  o.max_incidence_deg = 89.0;
  const ScanResult s = simulate_scan(m, o);
  for (int i = 0; i < s.cloud.size(); ++i) EXPECT_LT(s.source_face[i], 2);
  // From behind (azimuth 180°) only the back square and the rim of the front one are seen.
  o.views = {{180, 0}};
  const ScanResult t = simulate_scan(m, o);
  int back = 0;
  for (int i = 0; i < t.cloud.size(); ++i) back += t.source_face[i] >= 2;
  EXPECT_GT(back, 0);
  for (int i = 0; i < t.cloud.size(); ++i)
    if (t.source_face[i] < 2) {
      // Front-square points seen from behind lie outside the back square's shadow.
      const Eigen::Vector3d q = t.clean.row(i).transpose();
      EXPECT_TRUE(std::abs(q.x()) > 30.0 - 1.0 || std::abs(q.y()) > 30.0 - 1.0) << q.transpose();
    }
}

TEST(ScanSim, SphereBackIsUnseenFromTheFront) {
  const TriMesh m = sphere(3);
  ScanOptions o;
  o.views = {{0, 0}};
  o.points = 10000;
  o.resolution = 500;
  o.max_incidence_deg = 180.0;  // depth buffer alone
  const ScanResult r = simulate_scan(m, o);
  const double tol = o.depth_tolerance * r.diagonal;  // ≈ 1.4
  // Pixel size: the box (200 wide) over 96% of 500 pixels, ≈ 0.42; diagonal 0.6.
  const double pixel = 200.0 / (0.96 * 500.0) * std::sqrt(2.0);
  int rim = 0;
  for (int i = 0; i < r.cloud.size(); ++i) {
    // A point more than `tol` behind the front is seen only through a pixel
    // whose centre misses the sphere, i.e. within a pixel of the silhouette.
    const Eigen::Vector3d q = r.clean.row(i).transpose();
    if (q.z() > -tol) continue;
    ++rim;
    // Facets lie up to their sagitta (edge ≈ 16 at this level: 16²/800 ≈
    // 0.3) inside the sphere and tilt toward the view near the rim: 1.0 more.
    EXPECT_GT(std::hypot(q.x(), q.y()), 100.0 - pixel - 1.0) << q.transpose();
  }
  // The rim ring holds a small share of the samples.
  EXPECT_LT(rim, r.cloud.size() / 50);
}

TEST(ScanSim, TriangulationPairMissesCavities) {
  // A box-shaped cavity (a square hole 20 wide and 40 deep, seen from the
  // front): with a 30° baseline the bottom is shadowed for one sensor unless
  // near its centre line, so fewer bottom points than with a single sensor.
  TriMesh m;
  m.V.resize(8, 3);
  m.V << -10, -10, 0, 10, -10, 0, 10, 10, 0, -10, 10, 0,   // bottom of the pit at z = 0
      -10, -10, 40, -10, 10, 40, -10, 10, 0, -10, -10, 0;  // left wall x = −10
  m.F.resize(4, 3);
  m.F << 0, 1, 2, 0, 2, 3, 4, 7, 6, 4, 6, 5;
  ScanOptions one;
  one.views = {{-25, 0}};  // from the left-front: the wall shadows part of the bottom for the sensor at −40°
  one.points = 4000;
  one.resolution = 300;
  ScanOptions pair = one;
  pair.baseline_deg = 30.0;
  const ScanResult a = simulate_scan(m, one), b = simulate_scan(m, pair);
  // Single sensor at −25° (from −x): the wall at x = −10, 40 high, hides the
  // bottom up to x = −10 + 40 tan 25° ≈ 8.65; the pair's −40° sensor hides it
  // up to x = −10 + 40 tan 40° > 10: nothing of the bottom remains. Points
  // within a pixel (≈ 0.15) of the wall's foot share its pixels and are
  // seen by the depth test, so x < −9.5 is not counted, and neither are the
  // pit's open ends |y| > 9.5 (the wall ends there: its border pixels).
  auto bottom = [](const ScanResult& r, double x0, double x1) {
    int n = 0;
    for (int i = 0; i < r.cloud.size(); ++i)
      n += r.source_face[i] < 2 && r.clean(i, 0) > x0 && r.clean(i, 0) < x1 && std::abs(r.clean(i, 1)) < 9.5;
    return n;
  };
  EXPECT_EQ(bottom(a, -9.5, 8.65 - 0.3), 0);  // 0.3: two pixels of the shadow edge
  EXPECT_GT(bottom(a, 8.65 + 0.3, 10.0), 0);
  EXPECT_EQ(bottom(b, -9.5, 10.0), 0);
}

TEST(ScanSim, RejectsBadOptions) {
  const TriMesh m = sphere(1);
  ScanOptions o = basic(100);
  o.views.clear();
  EXPECT_THROW(simulate_scan(m, o), InvalidInput);
  o = basic(0);
  EXPECT_THROW(simulate_scan(m, o), InvalidInput);
  o = basic(100);
  o.outliers = 1.5;
  EXPECT_THROW(simulate_scan(m, o), InvalidInput);
  EXPECT_THROW(simulate_scan(TriMesh{}, basic(100)), InvalidInput);
  EXPECT_THROW(parse_preset("noisy"), InvalidInput);
  EXPECT_EQ(parse_preset("typical"), Preset::Typical);
}

TEST(ScanSim, PresetsOnASphere) {
  const TriMesh m = sphere(3);
  for (Preset p : {Preset::Clean, Preset::Typical, Preset::Hard}) {
    const ScanResult r = simulate_scan(m, preset_options(p, 4000, 3));
    EXPECT_EQ(r.cloud.size(), 4000) << preset_name(p);
    EXPECT_GT(r.surface_points, 3000) << preset_name(p);
  }
}

TEST(ScanSimCli, WritesTheTruthAsPlyProperties) {
  test::TempDir dir;
  const TriMesh m = sphere(2);
  io::write_mesh(m, dir / "sphere.ply");
  const auto run = test::run_cli("scan-sim " + (dir / "sphere.ply").string() + " -o " + (dir / "scan.ply").string() +
                                 " --preset hard --points 2000 --seed 4 --json " + (dir / "scan.json").string());
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const PointCloud c = io::read_point_cloud(dir / "scan.ply");
  ASSERT_EQ(c.size(), 2000);
  for (const char* key : {"source_face", "bary0", "bary1", "bary2", "view"}) ASSERT_TRUE(c.scalars.count(key)) << key;
  // The file holds what the library makes for the same options.
  const ScanResult r = simulate_scan(m, preset_options(Preset::Hard, 2000, 4));
  EXPECT_EQ(c.scalars.at("source_face"), r.source_face.cast<double>());
  // PLY stores doubles exactly: the points are the library's.
  EXPECT_EQ(c.P, r.cloud.P);
  EXPECT_TRUE(std::filesystem::exists(dir / "scan.json"));
  // Missing mesh: bad input (exit 2), nothing written.
  const auto bad = test::run_cli("scan-sim " + (dir / "none.ply").string() + " -o " + (dir / "x.ply").string());
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_FALSE(std::filesystem::exists(dir / "x.ply"));
  EXPECT_EQ(test::run_cli("scan-sim " + (dir / "sphere.ply").string() + " -o " + (dir / "x.ply").string() +
                          " --preset noisy")
                .exit_code,
            1);
}

TEST(ScanSimIct, RandomHeadIsDeterministicAndPlaced) {
  HEADFORGE_REQUIRE_DATA(ict, "ict/identity001.obj");
  generic::RandomIctHeadOptions o;
  o.identities = 3;  // fewer files to read; the mixing is the same
  o.seed = 5;
  const generic::RandomIctHead a = generic::random_ict_head(ict.parent_path(), o);
  const generic::RandomIctHead b = generic::random_ict_head(ict.parent_path(), o);
  EXPECT_TRUE(a.head.skin.V == b.head.skin.V);
  ASSERT_EQ(a.weights.size(), 3u);
  for (double w : a.weights) EXPECT_LE(std::abs(w), o.weight_clip);
  EXPECT_LE(std::abs(a.yaw_deg), 180.0);
  generic::IctHead mix = generic::ict_identity_mix(ict.parent_path(), a.weights);
  generic::place_ict_head(mix, a.placement);
  // Same arithmetic, same result.
  EXPECT_LT((mix.skin.V - a.head.skin.V).cwiseAbs().maxCoeff(), 1e-9);
  // The placement is rigid: edge lengths of the unplaced mix are kept.
  const generic::IctHead raw = generic::ict_identity_mix(ict.parent_path(), a.weights);
  for (int f = 0; f < 50; ++f) {
    const int i = raw.skin.F(f, 0), j = raw.skin.F(f, 1);
    EXPECT_NEAR((raw.skin.V.row(i) - raw.skin.V.row(j)).norm(), (a.head.skin.V.row(i) - a.head.skin.V.row(j)).norm(),
                1e-9);
  }
  const TriMesh s = generic::ict_scan_surface(a.head);
  EXPECT_EQ(s.num_vertices(), a.head.skin.num_vertices() + a.head.eyeballs.num_vertices());
  EXPECT_EQ(s.num_faces(), a.head.skin.num_faces() + a.head.eyeballs.num_faces());
}

TEST(ScanSimIct, RealisticPresetReproducesThePeersScan) {
  HEADFORGE_REQUIRE_DATA(ict, "ict/identity005.obj");
  std::vector<double> w(6, 0.0);
  w[5] = 1.0;
  generic::IctHead head = generic::ict_identity_mix(ict.parent_path(), w);
  generic::place_ict_head(head, Eigen::Translation3d(12, -30, 250) *
                                    Eigen::AngleAxisd(8.0 * M_PI / 180.0, Eigen::Vector3d::UnitY()));
  const int n = test::sanitized_build() ? 30000 : 300000;
  const TriMesh surf = generic::ict_scan_surface(head);
  ScanOptions so = preset_options(Preset::Realistic, n, 2);
  // Only the skin hides what lies behind it (the eyeballs are sampled, not
  // drawn into the depth buffers): this is what gives the peers' share of
  // eyeball points; with occluding eyeballs 99.3% would lie on the skin.
  for (int f = 0; f < head.skin.num_faces(); ++f) so.occluder_faces.push_back(f);
  const ScanResult r = simulate_scan(surf, so);
  const MeshIndex skin(head.skin);
  const ClosestPoints d = skin.closest_points(r.cloud.P, 2.0);
  double sum = 0.0;
  for (int i = 0; i < d.distance.size(); ++i)
    if (d.face(i) >= 0) sum += d.distance(i);
  const double fraction = double(d.num_found) / n, mean = sum / d.num_found;
  // The peers' table: 286,314 of 300,000 (95.4%) within 2 mm, mean 0.246 mm.
  // The share depends on how much eyeball the depth buffers see, which
  // depends on the buffer's framing (not given): ±1.5 points of percentage.
  // The mean is set by σ = 0.3 mm (0.239 mm for a flat surface) plus
  // curvature: ±0.015 mm.
  std::printf("within 2 mm of the true skin: %d of %d (%.2f%%), mean %.4f mm\n", d.num_found, n, 100.0 * fraction, mean);
  EXPECT_NEAR(fraction, 0.954, 0.015);
  EXPECT_NEAR(mean, 0.246, 0.015);
  EXPECT_EQ(r.outlier_points, static_cast<int>(std::lround(0.003 * n)));
}

}  // namespace
}  // namespace headforge::scansim
