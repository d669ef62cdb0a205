// Skin thickness by ray casting to the exosurface, and harmonic filling.
#include "headforge/anatomy/skin_thickness.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>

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

TEST(SkinThickness, RejectsBadInput) {
  const TriMesh skin = icosphere(80.0, 1);
  const TriMesh skull = icosphere(70.0, 1);
  EXPECT_THROW(skin_thickness(TriMesh{}, skull), InvalidInput);
  EXPECT_THROW(skin_thickness(skin, TriMesh{}), InvalidInput);
  EXPECT_THROW(skin_thickness(skin, skull, std::vector<std::uint8_t>(3, 0)), InvalidInput);
}

}  // namespace
}  // namespace headforge::anatomy
