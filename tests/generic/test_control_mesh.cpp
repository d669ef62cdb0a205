// The committed generic control mesh (assets/generic_head/control_mesh.ply):
// topology, exact symmetry, triangle quality, closure, and fidelity to the
// ICT skin it was made from.
#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <set>

#include "headforge/core/build_paths.h"
#include "headforge/core/topology.h"
#include "headforge/generic/control_mesh.h"
#include "headforge/generic/ict_source.h"
#include "headforge/io/mesh_io.h"
#include "helpers.h"

namespace {

using namespace headforge;
using namespace headforge::generic;

const std::filesystem::path kAsset = headforge::core::source_dir() / "assets" / "generic_head" / "control_mesh.ply";

TriMesh asset() {
  static const TriMesh mesh = io::read_mesh(kAsset);
  return mesh;
}

std::vector<int> stored_mirror(const TriMesh& m) {
  std::vector<int> mirror;
  const Eigen::VectorXd& s = m.vertex_scalars.at("mirror");
  for (Eigen::Index i = 0; i < s.size(); ++i) mirror.push_back(static_cast<int>(s(i)));
  return mirror;
}

double neck_y(const TriMesh& m) {
  const Topology t = build_topology(m);
  return m.V(t.boundary_loops.at(0).at(0), 1);
}

// evaluate_control_mesh on small meshes with known answers: a symmetric
// two-triangle strip, the same with one vertex moved off its mirror place,
// and with a triangle folded over its neighbour.
TEST(ControlMeshEvaluation, KnownAnswers) {
  TriMesh m;
  m.V.resize(4, 3);
  m.V << 0, 0, 0, 0, 1, 0, 1, 0, 0, -1, 0, 0;  // midline edge 0-1, wings 2 (x>0) and 3 (x<0)
  m.F.resize(2, 3);
  m.F << 0, 2, 1, 0, 1, 3;
  const std::vector<int> mirror{0, 1, 3, 2};
  ControlMeshDiagnostics q = evaluate_control_mesh(m, mirror);
  EXPECT_EQ(q.num_vertices, 4);
  EXPECT_EQ(q.num_midline_vertices, 2);
  EXPECT_EQ(q.max_mirror_error, 0.0);
  EXPECT_EQ(q.folded_faces, 0);
  EXPECT_EQ(q.degenerate_faces, 0);
  EXPECT_DOUBLE_EQ(q.fraction_min_angle_ge_15, 1.0);  // right isosceles triangles: 45 degrees
  EXPECT_EQ(mirror_map_from_positions(m, 1e-12), mirror);

  TriMesh moved = m;
  moved.V(2, 1) = 0.1;
  q = evaluate_control_mesh(moved, mirror);
  EXPECT_NEAR(q.max_mirror_error, 0.1 / bounding_box(moved.V).diagonal(), 1e-15);
  EXPECT_EQ(mirror_map_from_positions(moved, 1e-3)[2], -1);

  TriMesh folded = m;
  folded.V(3, 0) = 1.0;  // the second triangle now lies on top of the first, facing away
  folded.V(3, 2) = 1e-3;
  q = evaluate_control_mesh(folded, mirror);
  EXPECT_EQ(q.folded_faces, 2);
}

TEST(ControlMesh, OneManifoldSurfaceWithOneNeckLoop) {
  const TriMesh m = asset();
  // The range, with room for the butterfly levels (see docs/generic.md).
  EXPECT_GE(m.num_vertices(), 1000);
  EXPECT_LE(m.num_vertices(), 3000);
  const Topology t = build_topology(m);
  EXPECT_TRUE(t.nonmanifold_edges.empty());
  EXPECT_TRUE(t.nonmanifold_vertices.empty());
  EXPECT_EQ(t.inconsistently_oriented_edges, 0);
  EXPECT_EQ(t.num_components, 1);
  ASSERT_EQ(t.boundary_loops.size(), 1u);
  // Every neck vertex lies exactly on the cut plane (set, not computed).
  const double y = neck_y(m);
  for (int v : t.boundary_loops[0]) EXPECT_EQ(m.V(v, 1), y);
  // The plane lies below the chin and above the shoulders: ICT's chin is at
  // y = -75.7 mm, its neck ends at -148.8 mm at the back.
  EXPECT_LT(y, -100.0);
  EXPECT_GT(y, -148.0);
  // A disc: V - E + F = 1 for one boundary loop and genus 0.
  EXPECT_EQ(m.num_vertices() - static_cast<int>(t.edges.size()) + m.num_faces(), 1);
  // Outward orientation: the nose tip region faces +Z (positive signed volume
  // of the surface closed by the neck plane is the same statement).
  double volume = 0.0;
  for (int f = 0; f < m.num_faces(); ++f) {
    const Eigen::Vector3d a = m.V.row(m.F(f, 0)), b = m.V.row(m.F(f, 1)), c = m.V.row(m.F(f, 2));
    volume += (a - Eigen::Vector3d(0, y, 0)).dot((b - Eigen::Vector3d(0, y, 0)).cross(c - Eigen::Vector3d(0, y, 0))) / 6.0;
  }
  EXPECT_GT(volume, 0.0);
}

TEST(ControlMesh, ExactlyMirrorSymmetric) {
  const TriMesh m = asset();
  const double diag = bounding_box(m.V).diagonal();
  // The bound: reflected positions agree within 1e-9 of the diagonal.
  const std::vector<int> recomputed = mirror_map_from_positions(m, 1e-9 * diag);
  const std::vector<int> stored = stored_mirror(m);
  ASSERT_EQ(stored.size(), recomputed.size());
  int midline = 0;
  for (int v = 0; v < m.num_vertices(); ++v) {
    ASSERT_GE(recomputed[static_cast<size_t>(v)], 0) << "vertex " << v << " has no mirror partner";
    EXPECT_EQ(recomputed[static_cast<size_t>(v)], stored[static_cast<size_t>(v)]);
    EXPECT_EQ(stored[static_cast<size_t>(stored[static_cast<size_t>(v)])], v);  // an involution
    if (stored[static_cast<size_t>(v)] == v) {
      EXPECT_EQ(m.V(v, 0), 0.0);
      ++midline;
    }
  }
  EXPECT_GT(midline, 20);
  const ControlMeshDiagnostics q = evaluate_control_mesh(m, stored);
  EXPECT_LE(q.max_mirror_error, 1e-9);
  // Faces map to faces: the mirror of every triangle is a triangle (reversed).
  std::set<std::array<int, 3>> faces;
  auto canonical = [](std::array<int, 3> t) {
    std::rotate(t.begin(), std::min_element(t.begin(), t.end()), t.end());
    return t;
  };
  for (int f = 0; f < m.num_faces(); ++f) faces.insert(canonical({m.F(f, 0), m.F(f, 1), m.F(f, 2)}));
  for (int f = 0; f < m.num_faces(); ++f) {
    const std::array<int, 3> r{stored[static_cast<size_t>(m.F(f, 0))], stored[static_cast<size_t>(m.F(f, 2))],
                               stored[static_cast<size_t>(m.F(f, 1))]};
    EXPECT_TRUE(faces.count(canonical(r))) << "face " << f;
  }
}

TEST(ControlMesh, TriangleQuality) {
  const TriMesh m = asset();
  const ControlMeshDiagnostics q = evaluate_control_mesh(m, stored_mirror(m));
  // The bounds.
  EXPECT_GE(q.fraction_min_angle_ge_15, 0.99);
  EXPECT_GE(q.min_valence, 3);
  EXPECT_LE(q.max_valence, 9);
  EXPECT_EQ(q.degenerate_faces, 0);
  EXPECT_EQ(q.folded_faces, 0);
}

TEST(ControlMesh, EyesCappedAndLipsMeeting) {
  const TriMesh m = asset();
  const Eigen::VectorXd& origin = m.vertex_scalars.at("origin");
  const std::vector<int> mirror = stored_mirror(m);
  int left = 0, right = 0;
  std::vector<int> lip;
  for (int v = 0; v < m.num_vertices(); ++v) {
    const auto o = static_cast<VertexOrigin>(static_cast<int>(origin(v)));
    if (o == VertexOrigin::LeftEyeCap) {
      ++left;
      EXPECT_GT(m.V(v, 0), 0.0);
      EXPECT_EQ(static_cast<int>(origin(mirror[static_cast<size_t>(v)])), static_cast<int>(VertexOrigin::RightEyeCap));
    }
    if (o == VertexOrigin::RightEyeCap) ++right;
    if (o == VertexOrigin::MouthClosure) lip.push_back(v);
  }
  EXPECT_GT(left, 0);
  EXPECT_EQ(left, right);
  // The lip line: a path of mesh edges through the midline, symmetric.
  ASSERT_GE(lip.size(), 5u);
  const Topology t = build_topology(m);
  std::map<int, int> degree;
  std::set<int> lip_set(lip.begin(), lip.end());
  for (const auto& e : t.edges)
    if (lip_set.count(e[0]) && lip_set.count(e[1])) ++degree[e[0]], ++degree[e[1]];
  int ends = 0;
  for (int v : lip) {
    EXPECT_GE(degree[v], 1);
    EXPECT_LE(degree[v], 2);
    ends += degree[v] == 1;
    EXPECT_TRUE(lip_set.count(mirror[static_cast<size_t>(v)]));
    EXPECT_FALSE(t.vertex_is_boundary[static_cast<size_t>(v)]);  // the mouth is closed
  }
  EXPECT_EQ(ends, 2);
}

TEST(ControlMesh, FidelityToIctSkin) {
  HEADFORGE_REQUIRE_DATA(obj, "ict/generic_neutral_mesh.obj");
  const IctHead ict = load_ict_head(obj.parent_path());
  const TriMesh m = asset();
  const std::vector<int> inner_lip = ict_inner_lip_vertices(ict);
  const ControlMeshDiagnostics q = evaluate_control_mesh(m, stored_mirror(m), &ict, neck_y(m), inner_lip);
  std::cout << "fidelity over " << q.num_ict_vertices_measured << " ICT skin vertices: mean " << q.fidelity_mean
            << " mm, max " << q.fidelity_max << " mm (ICT vertex " << q.fidelity_max_vertex << "); without the "
            << inner_lip.size() << " inner-lip vertices: mean " << q.visible_fidelity_mean << " mm, max "
            << q.visible_fidelity_max << " mm; ears (" << q.num_ict_ear_vertices << " vertices): mean "
            << q.ear_fidelity_mean << " mm, max " << q.ear_fidelity_max << " mm\n";
  // The bounds: mean <= 1 mm over every ICT skin vertex above the
  // neck cut; max <= 6 mm over the surface the control mesh represents, i.e.
  // without the inner lip surfaces behind the closed lips (ICT's mouth rings
  // inside the zip ring, up to 7.6 mm inside the mouth; docs/generic.md).
  EXPECT_LE(q.fidelity_mean, 1.0);
  EXPECT_LE(q.visible_fidelity_mean, 1.0);
  EXPECT_LE(q.visible_fidelity_max, 6.0);
  // The removed inner lips are a small part: ICT's 6 innermost mouth rings.
  EXPECT_LT(inner_lip.size(), 600u);
  EXPECT_GT(q.num_ict_ear_vertices, 300);
  EXPECT_LE(q.ear_fidelity_mean, 1.0);
  EXPECT_LE(q.ear_fidelity_max, 6.0);
}

TEST(ControlMesh, RegeneratesTheCommittedAsset) {
  HEADFORGE_REQUIRE_DATA(obj, "ict/generic_neutral_mesh.obj");
  if (headforge::test::sanitized_build()) GTEST_SKIP() << "remeshing the full ICT skin is too slow under sanitizers";
  const ControlMesh built = build_control_mesh(load_ict_head(obj.parent_path()));
  const TriMesh m = asset();
  ASSERT_EQ(built.mesh.num_vertices(), m.num_vertices());
  ASSERT_EQ(built.mesh.num_faces(), m.num_faces());
  // Deterministic, and the asset stores doubles; 1e-9 mm leaves room only for
  // floating-point differences between compilers.
  EXPECT_LE((built.mesh.V - m.V).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_EQ((built.mesh.F - m.F).cwiseAbs().maxCoeff(), 0);
}

}  // namespace
