#include "headforge/core/geometry.h"

#include <gtest/gtest.h>

#include <cmath>

#include "headforge/core/errors.h"

#include "helpers.h"

namespace headforge {
namespace {

TEST(Geometry, FaceNormalsAndAreasOfTetrahedron) {
  const TriMesh m = test::tetrahedron();
  const RowMatX3d n = face_normals(m);
  const Eigen::VectorXd a = face_areas(m);
  // Three axis-aligned right triangles of area 1/2 and the slanted face of area sqrt(3)/2.
  EXPECT_NEAR(a[0], 0.5, 1e-15);
  EXPECT_NEAR(a[3], std::sqrt(3.0) / 2.0, 1e-15);
  EXPECT_NEAR(surface_area(m), 1.5 + std::sqrt(3.0) / 2.0, 1e-14);
  EXPECT_NEAR(n(0, 2), -1.0, 1e-15);  // face in z = 0 points down (outward)
  const Eigen::RowVector3d slanted = Eigen::RowVector3d::Constant(1.0 / std::sqrt(3.0));
  EXPECT_NEAR((n.row(3) - slanted).norm(), 0.0, 1e-15);
}

TEST(Geometry, VertexNormalsOfIcosahedronPointRadially) {
  const TriMesh m = test::icosahedron();
  for (auto w : {NormalWeighting::Angle, NormalWeighting::Area, NormalWeighting::Uniform}) {
    const RowMatX3d n = vertex_normals(m, w);
    // By symmetry every vertex normal of the regular icosahedron is the radial direction.
    for (int i = 0; i < m.num_vertices(); ++i) EXPECT_NEAR((n.row(i) - m.V.row(i)).norm(), 0.0, 1e-12);
  }
}

TEST(Geometry, AngleWeightingIsIndependentOfTriangulation) {
  // A vertex at the corner of a cube-like fan: one face split into two must not tilt the
  // angle-weighted normal, while the uniform weighting does tilt.
  TriMesh m;
  m.V.resize(5, 3);
  m.V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 1, 1, 0;
  m.F.resize(4, 3);
  m.F << 0, 1, 3,  // xz-plane face
      0, 3, 2,     // yz-plane face
      0, 4, 1,     // xy-plane face split in two
      0, 2, 4;
  // Orient so that all normals point away from the octant's interior (-x, -y, -z).
  const RowMatX3d angle = vertex_normals(m, NormalWeighting::Angle);
  const Eigen::RowVector3d expected = Eigen::RowVector3d::Constant(-1.0 / std::sqrt(3.0));
  EXPECT_NEAR((angle.row(0) - expected).norm(), 0.0, 1e-12);
  const RowMatX3d uniform = vertex_normals(m, NormalWeighting::Uniform);
  EXPECT_GT((uniform.row(0) - expected).norm(), 0.1);
}

TEST(Geometry, DegenerateFacesAreIgnored) {
  TriMesh m = test::tetrahedron();
  m.F.conservativeResize(5, 3);
  m.F.row(4) << 0, 1, 1;
  const RowMatX3d n = face_normals(m);
  EXPECT_EQ(n.row(4).norm(), 0.0);
  const RowMatX3d vn = vertex_normals(m);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(vn.row(i).norm(), 1.0, 1e-12);
}

TEST(Geometry, NormalTurningOfTetrahedronAndSpheres) {
  // The corner tetrahedron: its three axis faces meet at 90° (normals −x,
  // −y, −z), each meets the slanted face (normal (1,1,1)/√3) at
  // acos(−1/√3) = 125.26°, a fold.
  const TriMesh t = test::tetrahedron();
  const NormalTurning nt = normal_turning(t);
  const double slanted = std::acos(-1.0 / std::sqrt(3.0)) * 180.0 / M_PI;
  EXPECT_EQ(nt.edges, 6);
  EXPECT_EQ(nt.folded, 3);
  EXPECT_NEAR(nt.mean_degrees, 0.5 * (90.0 + slanted), 1e-9);
  EXPECT_NEAR(nt.p95_degrees, slanted, 1e-9);
  // Only the edges between two masked faces: the three axis faces.
  const NormalTurning axes = normal_turning(t, {1, 1, 1, 0});
  EXPECT_EQ(axes.edges, 3);
  EXPECT_EQ(axes.folded, 0);
  EXPECT_NEAR(axes.mean_degrees, 90.0, 1e-9);
  EXPECT_THROW(normal_turning(t, {1, 1}), InvalidInput);
  // A smooth surface sampled twice as finely turns half as much from face
  // to face (geodesic spheres: edge angles ∝ edge length, to within the
  // spread of the geodesic edge lengths, a few per cent).
  const NormalTurning s3 = normal_turning(test::geodesic_sphere(1.0, 3));
  const NormalTurning s4 = normal_turning(test::geodesic_sphere(1.0, 4));
  EXPECT_EQ(s3.folded, 0);
  EXPECT_NEAR(s4.mean_degrees / s3.mean_degrees, 0.5, 0.03);
}

TEST(Geometry, BoundingBox) {
  const TriMesh m = test::tetrahedron();
  const Aabb box = bounding_box(m.V);
  EXPECT_NEAR(box.diagonal(), std::sqrt(3.0), 1e-15);
  EXPECT_TRUE(bounding_box(RowMatX3d()).empty());
  EXPECT_EQ(bounding_box(RowMatX3d()).diagonal(), 0.0);
}

}  // namespace
}  // namespace headforge
