// Prismatic soft-tissue elements: inversion test, automatic repair, VTU output
// read back by VTK.
#include "headforge/anatomy/soft_tissue.h"

#include <gtest/gtest.h>

#include "headforge/core/errors.h"
#include "headforge/core/geometry.h"
#include "headforge/core/topology.h"
#include "headforge/io/vtu.h"
#include "helpers.h"

#ifdef HEADFORGE_HAVE_VTK
#include <vtkCellData.h>
#include <vtkDoubleArray.h>
#include <vtkCellValidator.h>
#include <vtkGenericCell.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkUnstructuredGrid.h>
#include <vtkXMLUnstructuredGridReader.h>
#endif

namespace headforge::anatomy {
namespace {

/// A gently curved sheet z = 0.05 (x² + y²) over [0, 10]², normals up.
TriMesh sheet(int n) {
  TriMesh m = test::grid(n);
  m.V *= 10.0;
  for (int v = 0; v < m.num_vertices(); ++v) m.V(v, 2) = 0.05 * (m.V(v, 0) * m.V(v, 0) + m.V(v, 1) * m.V(v, 1)) / 10;
  return m;
}

TEST(Prisms, ConstantThicknessOnASmoothSheetIsValid) {
  const TriMesh m = sheet(11);
  const RowMatX3d n = vertex_normals(m);
  const PrismMesh p = make_prisms(m, Eigen::VectorXd::Constant(m.num_vertices(), 2.0), n);
  EXPECT_TRUE(inverted_prisms(p).empty());
  for (int w = 0; w < p.num_prisms(); ++w) EXPECT_GT(prism_min_jacobian(p, w), 0);
}

TEST(Prisms, DetectsAndRepairsAConstructedInversion) {
  const TriMesh m = sheet(11);
  const RowMatX3d n = vertex_normals(m);
  RowMatX3d d = n;
  // Tilt one interior vertex's offset direction far sideways (as a bad normal
  // at a lip corner would): the inner corner crosses its neighbours' and the
  // wedges around it fold.
  const int v = 5 * 11 + 5;
  d.row(v) = (Eigen::Vector3d(1.0, 0.0, 0.12)).normalized().transpose();
  const Eigen::VectorXd t = Eigen::VectorXd::Constant(m.num_vertices(), 3.0);
  const PrismMesh bad = make_prisms(m, t, d);
  const auto inverted = inverted_prisms(bad);
  ASSERT_FALSE(inverted.empty());
  for (int w : inverted) {
    bool touches = false;
    for (int k = 0; k < 3; ++k) touches |= m.F(w, k) == v;
    EXPECT_TRUE(touches) << "wedge " << w << " does not touch the tilted vertex";
  }
  const PrismRepairResult r = build_prisms(m, t, d);
  EXPECT_EQ(r.inverted_before, static_cast<int>(inverted.size()));
  EXPECT_EQ(r.inverted_after, 0);
  EXPECT_GT(r.iterations, 0);
  EXPECT_TRUE(inverted_prisms(r.prisms).empty());
  // The repair is local: vertices two or more rings away keep their frame.
  EXPECT_LE(r.vertices_changed, 19);  // the tilted vertex, its ring, and the ring around the inverted wedges
}

TEST(Prisms, DirectionBehindItsTrianglesIsTurnedFirst) {
  // A vertex whose offset direction points back through its own triangles
  // (below the sheet): every wedge around it has negative outer Jacobians
  // whatever the thickness or the inner corners. The first step turns it to
  // the outer side of its fan; no thickness changes.
  const TriMesh m = sheet(11);
  RowMatX3d d = vertex_normals(m);
  const int v = 5 * 11 + 5;
  d.row(v) = -d.row(v);
  const Eigen::VectorXd t = Eigen::VectorXd::Constant(m.num_vertices(), 3.0);
  const PrismRepairResult r = build_prisms(m, t, d);
  EXPECT_GT(r.inverted_before, 0);
  EXPECT_EQ(r.directions_turned, 1);
  EXPECT_EQ(r.inverted_after_turning, 0);
  EXPECT_EQ(r.inverted_after, 0);
  EXPECT_EQ(r.vertices_changed, 1);
  EXPECT_EQ(r.max_thickness_change, 0.0);
}

TEST(Prisms, LastResortFixesWhatSmoothingIsNotAllowedTo) {
  // The tilted direction of the constructed inversion above, with no
  // smoothing rounds: only the last resort (a direction on the outer side
  // of the fan, shrinking thickness) runs, and only at the corners of the
  // inverted wedges (the vertex and its one-ring).
  const TriMesh m = sheet(11);
  RowMatX3d d = vertex_normals(m);
  const int v = 5 * 11 + 5;
  d.row(v) = (Eigen::Vector3d(1.0, 0.0, 0.12)).normalized().transpose();
  const Eigen::VectorXd t = Eigen::VectorXd::Constant(m.num_vertices(), 3.0);
  PrismRepairOptions o;
  o.max_iterations = 0;
  const PrismRepairResult r = build_prisms(m, t, d, o);
  EXPECT_GT(r.inverted_before, 0);
  EXPECT_EQ(r.inverted_after_smoothing, r.inverted_before);
  EXPECT_GT(r.shrink_rounds, 0);
  EXPECT_EQ(r.inverted_after, 0);
  EXPECT_TRUE(inverted_prisms(r.prisms).empty());
  EXPECT_LE(r.vertices_changed, 7);
  EXPECT_GT(r.max_thickness_change, 0.0);
}

TEST(Unfold, SmoothsAFoldedFanFlat) {
  // Push an interior vertex of a planar grid past its right neighbour: the
  // triangles on that side flip, and no direction lies on the outer side of
  // its whole fan.
  TriMesh m = test::grid(9);
  const int v = 4 * 9 + 4;
  m.V(v, 0) += 1.6 / 8.0;
  Eigen::Vector3d d;
  const Topology topo = build_topology(m);
  EXPECT_FALSE(fan_direction(face_normals(m), topo.vertex_face_offsets, topo.vertex_faces, v, d));
  const UnfoldResult r = unfold_surface(m);
  EXPECT_GT(r.folded_before, 0);
  EXPECT_EQ(r.folded_after, 0);
  EXPECT_GT(r.vertices_moved, 0);
  EXPECT_TRUE(fan_direction(face_normals(m), topo.vertex_face_offsets, topo.vertex_faces, v, d));
  // A flat grid unfolds in its plane: d is its normal.
  EXPECT_NEAR(std::abs(d.z()), 1.0, 1e-9);
}

TEST(Unfold, KernelCentreOfASquareAndOfAnArrowhead) {
  Eigen::Matrix<double, Eigen::Dynamic, 2> square(4, 2);
  square << 0, 0, 2, 0, 2, 2, 0, 2;
  Eigen::Vector2d c;
  EXPECT_NEAR(kernel_centre(square, c), 1.0, 1e-12);  // the inscribed circle's radius
  EXPECT_NEAR((c - Eigen::Vector2d(1, 1)).norm(), 0.0, 1e-12);
  // Clockwise: no kernel on the inner side.
  EXPECT_LE(kernel_centre(square.colwise().reverse().eval(), c), 0.0);
  // An arrowhead with its reflex corner at (0, -0.5): the kernel lies above
  // the two lines through that corner, so its centre is above the corner.
  Eigen::Matrix<double, Eigen::Dynamic, 2> arrow(4, 2);
  arrow << 0, 2, -2, -2, 0, -0.5, 2, -2;
  const double clearance = kernel_centre(arrow, c);
  EXPECT_GT(clearance, 0.0);
  EXPECT_NEAR(c.x(), 0.0, 1e-9);  // symmetric
  EXPECT_GT(c.y(), -0.5);
  for (int i = 0; i < 4; ++i) {  // c is at least `clearance` inside every edge line
    const Eigen::Vector2d a = arrow.row(i).transpose(), b = arrow.row((i + 1) % 4).transpose();
    const Eigen::Vector2d e = (b - a).normalized();
    EXPECT_GE(Eigen::Vector2d(-e.y(), e.x()).dot(c - a), clearance - 1e-9);
  }
}

/// A flat fan around vertex 0 whose ring is the arrowhead above (z = 0) and
/// whose centre sits at the mean of the ring's vertices, (0, −0.625), below
/// the reflex corner: the two triangles at that corner are flipped, and the
/// ring mean the smoothing moves towards is outside the kernel.
TriMesh arrowhead_fan(double centre_height) {
  TriMesh m;
  m.V.resize(5, 3);
  m.V << 0, -0.625, centre_height, 0, 2, 0, -2, -2, 0, 0, -0.5, 0, 2, -2, 0;
  m.F.resize(4, 3);
  m.F << 0, 1, 2, 0, 2, 3, 0, 3, 4, 0, 4, 1;
  return m;
}

TEST(Unfold, KernelPlacementUnfoldsWhatTheRingMeanCannot) {
  TriMesh m = arrowhead_fan(0.0);
  const Topology topo = build_topology(m);
  Eigen::Vector3d d;
  ASSERT_FALSE(fan_direction(face_normals(m), topo.vertex_face_offsets, topo.vertex_faces, 0, d));
  UnfoldOptions placement_only;
  placement_only.smoothing_rounds = 0;
  const TriMesh before = m;
  const UnfoldResult r = unfold_surface(m, placement_only);
  // The centre and the two ring corners with one flipped and one upright
  // triangle (the reflex corner's two triangles are both flipped: a fan
  // facing down is not folded).
  EXPECT_EQ(r.folded_before, 3);
  EXPECT_EQ(r.folded_after, 0);
  EXPECT_EQ(r.vertices_placed, 1);
  EXPECT_EQ(r.vertices_moved, 1);
  EXPECT_TRUE(fan_direction(face_normals(m), topo.vertex_face_offsets, topo.vertex_faces, 0, d));
  // Only the centre moved, across the ring's axis (z): the ring and the
  // centre's height stay.
  EXPECT_TRUE(m.V.bottomRows(4).isApprox(before.V.bottomRows(4)));
  EXPECT_NEAR(m.V(0, 2), 0.0, 1e-12);
  EXPECT_GT(m.V(0, 1), -0.5);
  EXPECT_NEAR(m.V(0, 0), 0.0, 1e-9);
  // The default (smoothing first, placement after) unfolds it too.
  TriMesh m2 = arrowhead_fan(0.0);
  EXPECT_EQ(unfold_surface(m2).folded_after, 0);
}

TEST(Prisms, ZeroThicknessIsFlat) {
  const TriMesh m = sheet(4);
  const PrismMesh p = make_prisms(m, Eigen::VectorXd::Zero(m.num_vertices()), vertex_normals(m));
  EXPECT_EQ(static_cast<int>(inverted_prisms(p).size()), p.num_prisms());
}

TEST(Prisms, VtuIsReadByVtkAndEveryWedgeIsValid) {
#ifndef HEADFORGE_HAVE_VTK
  GTEST_SKIP() << "VTK not found at configure time";
#else
  TriMesh m = sheet(6);
  m.V.col(2).setZero();  // planar: VTK's convexity test wants planar side faces
  const Eigen::VectorXd t = Eigen::VectorXd::Constant(m.num_vertices(), 1.5);
  const PrismMesh p = make_prisms(m, t, vertex_normals(m));
  test::TempDir dir;
  const auto path = dir.path() / "prisms.vtu";
  io::write_vtu(path, prism_grid(p, t));
  vtkNew<vtkXMLUnstructuredGridReader> reader;
  reader->SetFileName(path.string().c_str());
  reader->Update();
  vtkUnstructuredGrid* grid = reader->GetOutput();
  ASSERT_EQ(grid->GetNumberOfCells(), p.num_prisms());
  ASSERT_EQ(grid->GetNumberOfPoints(), 2 * m.num_vertices());
  EXPECT_EQ(grid->GetCellType(0), 13);  // VTK_WEDGE
  auto* thickness = vtkDoubleArray::SafeDownCast(grid->GetPointData()->GetArray("thickness"));
  ASSERT_NE(thickness, nullptr);
  EXPECT_DOUBLE_EQ(thickness->GetValue(0), 1.5);
  // VTK's own validity test (face orientation, convexity, intersections):
  // every wedge is valid in VTK's point order.
  vtkNew<vtkGenericCell> cell;
  for (vtkIdType c = 0; c < grid->GetNumberOfCells(); ++c) {
    grid->GetCell(c, cell);
    EXPECT_EQ(vtkCellValidator::Check(cell, 1e-9), vtkCellValidator::Valid) << "VTK rejects wedge " << c;
  }
#endif
}

TEST(Vtu, RejectsInconsistentGrids) {
  io::VtuGrid g;
  g.points = RowMatX3d::Zero(3, 3);
  g.cells.resize(1, 6);
  g.cells << 0, 1, 2, 3, 4, 5;
  test::TempDir dir;
  EXPECT_THROW(io::write_vtu(dir.path() / "x.vtu", g), InvalidInput);
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "x.vtu"));
}

}  // namespace
}  // namespace headforge::anatomy
