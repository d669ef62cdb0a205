// Skin thickness by ray casting to the exosurface, and harmonic filling.
#include "headforge/anatomy/skin_thickness.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <vector>

#include "anatomy/fixtures.h"
#include "headforge/core/errors.h"
#include "helpers.h"

namespace headforge::anatomy {
namespace {

/// Icosphere of the given radius (tests/helpers.h).
TriMesh icosphere(double radius, int levels) { return test::geodesic_sphere(radius, levels); }

TEST(SkinThickness, NestedSpheresGiveTheRadiusDifference) {
  const TriMesh skin = icosphere(80.0, 3);   // 642 vertices on the exact sphere
  const TriMesh skull = icosphere(70.0, 4);  // inner sphere, finer
  const SkinThicknessResult r = skin_thickness(skin, skull);
  EXPECT_EQ(r.measured, skin.num_vertices());
  EXPECT_EQ(r.missed + r.back_facing + r.flagged + r.unreached, 0);
  // A ray meets an inner triangle at most 70 (1 − cos α) inside the sphere,
  // α the angular circumradius of a level-4 triangle (≤ edge/√3 ≈ 4.8°/√3):
  // ≤ 0.082 mm. The skin vertices lie on the sphere and their angle-weighted
  // normals are radial to well under 0.1° (tilt error ≪ 0.01 mm). Hence 0.1.
  for (int v = 0; v < skin.num_vertices(); ++v) EXPECT_NEAR(r.thickness[v], 10.0, 0.1) << v;
}

TEST(SkinThickness, FlaggedAndFailedVerticesAreInterpolated) {
  const TriMesh skin = icosphere(80.0, 3);
  TriMesh skull = icosphere(70.0, 4);
  // Remove the inner sphere's cap above z = 60: rays of the skin's top miss.
  std::vector<int> keep;
  for (int f = 0; f < skull.num_faces(); ++f) {
    double z = 0;
    for (int k = 0; k < 3; ++k) z += skull.V(skull.F(f, k), 2) / 3;
    if (z < 60) keep.push_back(f);
  }
  RowMatX3i F(static_cast<Eigen::Index>(keep.size()), 3);
  for (size_t i = 0; i < keep.size(); ++i) F.row(static_cast<Eigen::Index>(i)) = skull.F.row(keep[i]);
  skull.F = F;
  std::vector<std::uint8_t> flags(skin.num_vertices(), 0);
  for (int v = 0; v < skin.num_vertices(); ++v) flags[v] = skin.V(v, 0) > 60 ? 1 : 0;
  const SkinThicknessResult r = skin_thickness(skin, skull, flags);
  EXPECT_GT(r.missed, 0);
  EXPECT_GT(r.flagged, 0);
  EXPECT_EQ(r.unreached, 0);
  EXPECT_EQ(r.measured + r.missed + r.flagged + r.back_facing, skin.num_vertices());
  // Every measured value is 10 (± sagitta, above); the harmonic interpolant of
  // (near-)constant boundary values stays within their range (maximum principle).
  for (int v = 0; v < skin.num_vertices(); ++v) EXPECT_NEAR(r.thickness[v], 10.0, 0.1) << v;
}

TEST(SkinThickness, RaysFromInsideTheSkullAreBackFacing) {
  const TriMesh skin = icosphere(60.0, 2);  // inside the "skull": rays go inwards, away from it
  const TriMesh skull = icosphere(70.0, 3);
  TriMesh flipped = skin;
  flipped.F.col(1).swap(flipped.F.col(2));  // inward normals: rays go outwards and hit the skull's inner side
  const SkinThicknessResult r = skin_thickness(flipped, skull);
  EXPECT_EQ(r.back_facing, flipped.num_vertices()) << "measured " << r.measured << " missed " << r.missed;
  EXPECT_EQ(r.unreached, flipped.num_vertices());  // nothing measured anywhere
  EXPECT_EQ(r.thickness.cwiseAbs().maxCoeff(), 0.0);  // the fallback without any measurement
}

TEST(HarmonicFill, ReproducesALinearFunctionOnAGrid) {
  // Interior vertices of a regular grid: the umbrella operator is exact for
  // linear functions, so the solution equals the function to rounding.
  const TriMesh g = test::grid(12);
  Eigen::VectorXd values(g.num_vertices());
  std::vector<bool> known(g.num_vertices(), false);
  for (int v = 0; v < g.num_vertices(); ++v) {
    const double x = g.V(v, 0), y = g.V(v, 1);
    const bool border = x == 0 || y == 0 || x == 1 || y == 1;
    known[v] = border;
    values[v] = border ? 3 * x - 2 * y + 1 : 0.0;
  }
  const Eigen::VectorXd out = harmonic_fill(g.F, values, known, 0.0);
  for (int v = 0; v < g.num_vertices(); ++v) EXPECT_NEAR(out[v], 3 * g.V(v, 0) - 2 * g.V(v, 1) + 1, 1e-10);
}

// ---------------------------------------------------------------------------
// Soft-tissue depth to the first bone, in a volume.

/// One radial layer: value `value` for radius in [inner, outer).
struct Layer {
  double inner, outer, value;
};

/// A head of concentric layers (air outside the last one) as a CT would see
/// it: the layered radial profile blurred by a Gaussian of width `blur` mm
/// (the scanner's point spread; radial 1-D blur, exact to O(blur²/R) on
/// these 60–80 mm radii) and sampled at voxel centres `h` mm apart.
/// `noise` adds Gaussian noise of that SD everywhere (fixed seed).
Volume layered_head(double h, double blur, const std::vector<Layer>& layers, double noise = 0.0) {
  Volume v = test::centred_cube(172.0, h);
  const int n = v.dims[0];
  std::mt19937 rng(7);
  std::normal_distribution<double> gauss(0.0, noise > 0 ? noise : 1.0);
  // The blurred profile tabulated every 0.005 mm (linear interpolation in
  // it errs by < 10⁻³ of the contrast).
  const double s = blur * std::sqrt(2.0), dr = 0.005;
  const double r_max = 0.5 * std::sqrt(3.0) * h * n + 1.0;
  std::vector<double> table(static_cast<size_t>(r_max / dr) + 2);
  for (size_t q = 0; q < table.size(); ++q) {
    const double r = static_cast<double>(q) * dr;
    double value = 0;
    for (const Layer& l : layers)  // ∫ over [inner, outer) of the Gaussian around r
      value += l.value * 0.5 * (std::erf((l.outer - r) / s) - std::erf((l.inner - r) / s));
    table[q] = value;
  }
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const double r = v.index_to_physical(Eigen::Vector3d(i, j, k)).norm() / dr;
        const size_t q = static_cast<size_t>(r);
        double value = table[q] + (r - static_cast<double>(q)) * (table[q + 1] - table[q]);
        if (noise > 0) value += gauss(rng);
        v.at(i, j, k) = static_cast<float>(value);
      }
  return v;
}

/// Levels of a volume with air 0, soft tissue 1000 and bone 2000: skin at
/// the midpoint, the bone iso-value a third of the way to bone (as
/// iso_values.h chooses), thin bone half-way to it (1,166.7).
TissueLevels synthetic_levels() {
  IsoValues h;
  h.soft_tissue_mode = 1000;
  return tissue_levels(h, 500, 1000 + 1000.0 / 3.0);
}

// Voxel size and blur of the synthetic CT: 1 mm (2 mm under the sanitizers,
// where the volume would be slow to build); the blur is one voxel, as a CT's
// reconstruction kernel spreads about a voxel. The layers' depths scale with
// it (5 and 10 voxels under the skin at 1 mm: 5 and 10 mm), so that blurred
// layers stay as far apart in voxels at either size.
double test_voxel() { return test::sanitized_build() ? 2.0 : 1.0; }

/// Air / skin at r = 80; thick bone from `deep` to deep + 10 voxels under
/// the skin; `middle` layers between: {deep side, shallow side, value} with
/// the sides as depths under the skin in voxels; soft tissue elsewhere.
std::vector<Layer> head_layers(double h, double deep, const std::vector<Layer>& middle) {
  std::vector<Layer> layers = {{0, 80 - (deep + 10) * h, 1000}, {80 - (deep + 10) * h, 80 - deep * h, 2000}};
  double r = 80 - deep * h;  // the top of what is laid so far
  std::vector<Layer> m = middle;
  std::sort(m.begin(), m.end(), [](const Layer& a, const Layer& b) { return a.inner > b.inner; });
  for (const Layer& l : m) {
    layers.push_back({r, 80 - l.inner * h, 1000});
    layers.push_back({80 - l.inner * h, 80 - l.outer * h, l.value});
    r = 80 - l.outer * h;
  }
  layers.push_back({r, 80, 1000});
  return layers;
}

TEST(TissueDepth, LevelsComeFromTheHistogram) {
  const TissueLevels l = synthetic_levels();
  EXPECT_DOUBLE_EQ(l.thin_bone, 1000 + 0.5 * 1000.0 / 3.0);  // no histogram: no noise term
  EXPECT_EQ(l.soft_sigma, 0.0);
  // The soft-tissue spread from a noisy volume's histogram: noise of SD 20
  // seen through iso_values.h's smoothing (0.5% of the ~2,100 robust value
  // range: SD ≈ 10) reads √(20² + 10²) ≈ 22.4; partial-volume voxels of the
  // interfaces widen the upper flank a little more. 20–30 brackets that.
  const double h = test::sanitized_build() ? 3.0 : 2.0;
  const Volume v = layered_head(h, h, head_layers(h, 10, {}), 20.0);
  const IsoValues iso = estimate_iso_values(v);
  const TissueLevels l2 = tissue_levels(iso, iso.skin_iso, iso.bone_iso);
  EXPECT_NEAR(l2.soft_tissue, 1000, 15);
  EXPECT_GT(l2.soft_sigma, 20.0);
  EXPECT_LT(l2.soft_sigma, 30.0);
  EXPECT_GE(l2.thin_bone, l2.soft_tissue + 4 * l2.soft_sigma);
  EXPECT_LT(l2.thin_bone, l2.bone_iso);
  IsoValues bad;
  bad.soft_tissue_mode = 400;  // below the skin iso-value
  EXPECT_THROW(tissue_levels(bad, 500, 1333), InvalidInput);
}

TEST(TissueDepth, ThinPartialVolumePlateAtKnownDepth) {
  // A bone plate 0.6 voxels thick whose outer surface lies 5 voxels under
  // the skin (5 mm at 1 mm voxels), thick bone 10 voxels under the skin.
  const double h = test_voxel();
  const double tau = 0.6 * h;
  const Volume v = layered_head(h, h, head_layers(h, 10, {{5.6, 5.0, 2000}}));
  const TriMesh skin = icosphere(80.0, 3);
  const SkinThicknessResult t = skin_thickness(skin, icosphere(70.0, 4));  // for the normals
  const TissueDepthResult r = tissue_depth(skin, t.normals, v, synthetic_levels());
  // The plate peaks at 1000 + 1000 erf(0.6/(2√2)) ≈ 1,236 (≥ 1,208 sampled
  // between voxel centres): above the thin-bone level (1,167), below the
  // bone iso-value (1,333): the skull isosurface would not see it.
  EXPECT_EQ(r.thin_bone, skin.num_vertices()) << "bone " << r.bone << " air " << r.air_before_bone;
  // The plate's centre lies τ/2 = 0.3 voxels inside its outer surface; the
  // skin (the blurred step's midpoint) is unbiased. The half-level
  // crossings of the trilinear profile move by up to ~0.1 voxel with where
  // the ray meets the voxel planes (their midpoint less). Hence depth
  // 5h + 0.3h within 0.2h.
  for (int i = 0; i < skin.num_vertices(); ++i) {
    EXPECT_NEAR(r.depth[i], 5.0 * h + 0.5 * tau, 0.2 * h) << i;
    EXPECT_NEAR(r.skin_offset[i], 0.0, 0.1 * h) << i;  // the vertices lie on the skin
  }
  // The exosurface thickness would have been 10 mm: the plate is the first bone.
  EXPECT_NEAR(t.median, 10.0, 0.1);
}

TEST(TissueDepth, ThickBoneDeeperAndASubThresholdRidgeIgnored) {
  // No plate; a 2-voxel ridge of denser soft tissue (1,100: cartilage-like,
  // below the thin-bone level) 5 voxels under the skin; thick bone from 10.
  const double h = test_voxel();
  const Volume v = layered_head(h, h, head_layers(h, 10, {{7, 5, 1100}}));
  const TriMesh skin = icosphere(80.0, 3);
  const SkinThicknessResult t = skin_thickness(skin, icosphere(70.0, 4));
  const TissueDepthResult r = tissue_depth(skin, t.normals, v, synthetic_levels());
  EXPECT_EQ(r.bone, skin.num_vertices());
  // A step blurred by σ crosses a third of its rise 0.43σ outside the edge
  // (Φ(−0.43) = 1/3): depth 10h − 0.43h, within 0.1h (trilinear sampling
  // of the curved shell, the 0.2-voxel step's linear interpolation).
  for (int i = 0; i < skin.num_vertices(); ++i) EXPECT_NEAR(r.depth[i], 9.57 * h, 0.1 * h) << i;
  EXPECT_NEAR(r.median, 9.57 * h, 0.1 * h);
}

TEST(TissueDepth, StartsOnTheSkinWhereverThePointLies) {
  // Points 3 mm inside the tissue and 3 mm out in the air find the same skin.
  const double h = test_voxel();
  const Volume v = layered_head(h, h, head_layers(h, 10, {}));
  const TissueLevels l = synthetic_levels();
  const Eigen::Vector3d dir = Eigen::Vector3d(1, 2, 2).normalized();
  for (const double r0 : {77.0, 83.0}) {
    const TissueDepthSample s = tissue_depth_along(v, r0 * dir, -dir, l, {}, 1.0);
    EXPECT_EQ(s.end, TissueDepthEnd::Bone);
    // Skin: the blurred step's midpoint at r = 80, exact up to trilinear
    // sampling (≪ 0.1 voxel); depth as in the test above.
    EXPECT_NEAR(s.skin_offset, r0 - 80.0, 0.1 * h);
    EXPECT_NEAR(s.depth, 9.57 * h, 0.1 * h);
    ASSERT_FALSE(s.profile.empty());
    EXPECT_NEAR(s.profile.front().second, 500.0, 30.0);  // starts on the skin (slope 400 per mm at σ = 1 mm)
  }
  // More than max_skin_offset away from any skin: none found.
  TissueDepthOptions o;
  o.max_skin_offset = 2.0;
  EXPECT_EQ(tissue_depth_along(v, 76.0 * dir, -dir, l, o).end, TissueDepthEnd::NoSkin);
}

TEST(TissueDepth, AirBeforeBoneIsReported) {
  // A cavity (air) from 4 to 8 voxels under the skin, bone beyond it: the ray
  // leaves the tissue before any bone; nothing is measured.
  const double h = test_voxel();
  const Volume v = layered_head(h, h, head_layers(h, 10, {{8, 4, 0}}));
  const Eigen::Vector3d dir = Eigen::Vector3d(0, 0, 1);
  const TissueDepthSample s = tissue_depth_along(v, 80.0 * dir, -dir, synthetic_levels(), {}, 0.5);
  EXPECT_EQ(s.end, TissueDepthEnd::AirBeforeBone);
  EXPECT_TRUE(std::isnan(s.depth));
  EXPECT_LT(s.max_value, 1001.0);
  // The profile runs on across the cavity to the bone behind it.
  ASSERT_FALSE(s.profile.empty());
  double deepest = 0;
  for (const auto& [depth, value] : s.profile) deepest = std::max(deepest, value);
  EXPECT_GT(deepest, 1900.0);
}

TEST(SkinThickness, RejectsBadInput) {
  const TriMesh skin = icosphere(80.0, 1);
  const TriMesh skull = icosphere(70.0, 1);
  EXPECT_THROW(skin_thickness(TriMesh{}, skull), InvalidInput);
  EXPECT_THROW(skin_thickness(skin, TriMesh{}), InvalidInput);
  EXPECT_THROW(skin_thickness(skin, skull, std::vector<std::uint8_t>(3, 0)), InvalidInput);
}

}  // namespace
}  // namespace headforge::anatomy
