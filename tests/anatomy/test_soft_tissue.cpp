// Prismatic soft-tissue elements: inversion test, automatic repair, VTU output
// read back by VTK.
#include "headforge/anatomy/soft_tissue.h"

#include <gtest/gtest.h>

#include "headforge/core/errors.h"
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
