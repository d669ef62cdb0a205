// Inter-surface distance (seed 002 §4.5) and closest-point deformation
// (seed 002 §4.4, seed 003 §4.2).
#include <gtest/gtest.h>

#include "headforge/align/closest_point_deform.h"
#include "headforge/align/registration.h"
#include "headforge/align/surface_distance.h"
#include "helpers.h"

using namespace headforge;
using namespace headforge::align;
using headforge::test::grid;

namespace {

/// UV sphere of radius r, closed, outward faces.
TriMesh uv_sphere(int stacks, int slices, double r = 1.0) {
  return test::bumped_ellipsoid(stacks, slices, r, r, r, 0.0);
}

TriMesh translated(TriMesh m, const Eigen::RowVector3d& t) {
  m.V.rowwise() += t;
  return m;
}

}  // namespace

TEST(SurfaceDistance, ZeroForIdenticalSurfaces) {
  const TriMesh s = uv_sphere(20, 40);
  const auto r = surface_distance(s, s);
  EXPECT_EQ(r.isd, 0.0);
  EXPECT_EQ(r.hausdorff, 0.0);
  EXPECT_EQ(r.a_to_b.count, s.num_vertices());
  EXPECT_NEAR(r.diagonal, 2 * std::sqrt(3.0), 1e-9);
}

TEST(SurfaceDistance, ParallelPlanesAreTheirOffsetApart) {
  TriMesh a = grid(11), b = grid(21);  // different tessellations of the same square
  b.V.col(2).setConstant(0.25);
  const auto r = surface_distance(a, b);
  EXPECT_NEAR(r.a_to_b.mean, 0.25, 1e-12);
  EXPECT_NEAR(r.b_to_a.mean, 0.25, 1e-12);
  EXPECT_NEAR(r.isd, 0.25, 1e-12);
  EXPECT_NEAR(r.rms, 0.25, 1e-12);
  EXPECT_NEAR(r.hausdorff, 0.25, 1e-12);
  EXPECT_NEAR(r.isd_percent, 100 * 0.25 / std::sqrt(2 + 0.0625), 1e-9);
}

TEST(SurfaceDistance, IsSymmetricInItsDefinition) {
  const TriMesh a = uv_sphere(12, 24);
  TriMesh b = uv_sphere(31, 17, 1.2);
  transform_mesh(b, compose_transform({10, 20, 30}, {0.3, -0.1, 0.2}, {1, 1.3, 0.8}));
  const auto ab = surface_distance(a, b);
  const auto ba = surface_distance(b, a);
  EXPECT_DOUBLE_EQ(ab.isd, ba.isd);
  EXPECT_DOUBLE_EQ(ab.rms, ba.rms);
  EXPECT_DOUBLE_EQ(ab.hausdorff, ba.hausdorff);
  EXPECT_DOUBLE_EQ(ab.a_to_b.mean, ba.b_to_a.mean);
  EXPECT_EQ(ab.a_to_b.count, a.num_vertices());
  EXPECT_EQ(ab.b_to_a.count, b.num_vertices());
  // ISD pools both directions: (d1 + d2) / (n1 + n2).
  EXPECT_NEAR(ab.isd, (ab.a_to_b.sum + ab.b_to_a.sum) / (a.num_vertices() + b.num_vertices()), 1e-15);
  EXPECT_NE(ab.a_to_b.mean, ab.b_to_a.mean);  // the directions differ, the pooled value does not
}

TEST(SurfaceDistance, GrowsWithMisalignment) {
  const TriMesh a = uv_sphere(24, 48);
  double last = 0.0;
  for (double shift : {0.01, 0.05, 0.1, 0.3, 0.6, 1.0, 2.0}) {
    const auto r = surface_distance(a, translated(a, {shift, 0.3 * shift, 0}));
    EXPECT_GT(r.isd, last) << "shift " << shift;
    last = r.isd;
  }
  double last_rot = 0.0;
  TriMesh face = grid(30);
  face.V.col(2) = (face.V.col(0).array() * 3.0).sin() * 0.2;  // not rotation invariant
  for (double deg : {1.0, 5.0, 10.0, 20.0, 40.0}) {
    TriMesh b = face;
    transform_mesh(b, compose_transform({0, deg, 0}, {0, 0, 0}, {1, 1, 1}));
    const auto r = surface_distance(face, b);
    EXPECT_GT(r.isd, last_rot) << "rotation " << deg;
    last_rot = r.isd;
  }
}

TEST(SurfaceDistance, SkipsVerticesNoFaceUses) {
  TriMesh a = grid(5);
  a.V.conservativeResize(a.num_vertices() + 1, 3);
  a.V.row(a.num_vertices() - 1) << 100, 100, 100;  // stray vertex
  const auto r = surface_distance(a, grid(5));
  EXPECT_EQ(r.a_to_b.count, 25);
  EXPECT_EQ(r.isd, 0.0);
  EXPECT_THROW(surface_distance(TriMesh{}, grid(3)), InvalidInput);
}

TEST(ClosestPointDeform, SnapsOntoTheTarget) {
  TriMesh src = grid(9);
  src.V.col(2).setConstant(0.3);
  TriMesh tgt = grid(17);
  tgt.V.col(0) = tgt.V.col(0) * 2.0 - Eigen::VectorXd::Constant(tgt.num_vertices(), 0.5);
  tgt.V.col(1) = tgt.V.col(1) * 2.0 - Eigen::VectorXd::Constant(tgt.num_vertices(), 0.5);
  const auto r = closest_point_deform(src, tgt);
  EXPECT_EQ(r.num_moved, src.num_vertices());
  EXPECT_LT(r.V.col(2).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_LT((r.V.leftCols(2) - src.V.leftCols(2)).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_NEAR(r.mean_displacement, 0.3, 1e-12);
  EXPECT_NEAR(r.max_displacement, 0.3, 1e-12);
  for (int i = 0; i < src.num_vertices(); ++i) EXPECT_GE(r.target_face[i], 0);
  // After the deformation the source lies in the target: A->B distance is zero.
  TriMesh out = src;
  out.V = r.V;
  EXPECT_LT(surface_distance(out, tgt).a_to_b.max, 1e-12);
}

TEST(ClosestPointDeform, GuardsAgainstFarAndBackFacingSurfaces) {
  TriMesh src = grid(9);
  src.V.col(2).setConstant(0.3);
  TriMesh tgt = grid(9);
  {
    ClosestPointDeformOptions o;
    o.max_distance = 0.2;
    const auto r = closest_point_deform(src, tgt, o);
    EXPECT_EQ(r.num_moved, 0);
    EXPECT_EQ(r.num_rejected_distance, src.num_vertices());
    EXPECT_EQ(r.V, src.V);
  }
  TriMesh flipped = tgt;
  flipped.F.col(1).swap(flipped.F.col(2));  // faces point to -z, the source's normals to +z
  {
    const auto r = closest_point_deform(src, flipped);
    EXPECT_EQ(r.num_moved, 0);
    EXPECT_EQ(r.num_rejected_normal, src.num_vertices());
  }
  {
    ClosestPointDeformOptions o;
    o.two_sided = true;
    EXPECT_EQ(closest_point_deform(src, flipped, o).num_moved, src.num_vertices());
    o.two_sided = false;
    o.min_normal_cosine = -1.0;  // test off
    EXPECT_EQ(closest_point_deform(src, flipped, o).num_moved, src.num_vertices());
  }
}

TEST(ClosestPointDeform, SmoothingFillsRejectedVerticesFromTheirRing) {
  TriMesh src = grid(9);
  src.V.col(2).setConstant(0.3);
  const int centre = 4 * 9 + 4;
  src.V(centre, 2) = 1.0;  // a spike that must not snap
  const TriMesh tgt = grid(9);
  ClosestPointDeformOptions o;
  o.max_distance = 0.5;
  o.min_normal_cosine = -1.0;
  const auto plain = closest_point_deform(src, tgt, o);
  EXPECT_EQ(plain.num_rejected_distance, 1);
  EXPECT_FALSE(plain.moved[centre]);
  EXPECT_DOUBLE_EQ(plain.V(centre, 2), 1.0);
  o.smoothing_iterations = 1;
  o.smoothing_lambda = 0.0;  // moved vertices keep their displacement exactly
  const auto smooth = closest_point_deform(src, tgt, o);
  EXPECT_NEAR(smooth.V(centre, 2), 1.0 - 0.3, 1e-12);  // the ring's mean displacement is −0.3 in z
  EXPECT_NEAR(smooth.V(0, 2), 0.0, 1e-12);
  EXPECT_THROW(closest_point_deform(TriMesh{}, tgt), InvalidInput);
}
