#pragma once
// Connectivity of a triangle mesh, built once and then read by every stage:
// edges, edge-face incidence, ordered one-rings, boundary loops,
// manifoldness diagnostics and connected components.
#include <array>
#include <vector>

#include "headforge/core/mesh.h"

namespace headforge {

/// Connectivity derived from F (positions are not used).
///
/// Edge e joins edges[e][0] < edges[e][1]. Face f's edge k is the edge from
/// F(f,k) to F(f,(k+1)%3), stored in face_edges(f,k).
struct Topology {
  int num_vertices = 0;
  int num_faces = 0;

  std::vector<std::array<int, 2>> edges;
  /// Faces incident to each edge: {f0, f1}; f1 = -1 on boundary edges. For a
  /// non-manifold edge (3+ faces) the first two are stored and the edge is
  /// listed in nonmanifold_edges.
  std::vector<std::array<int, 2>> edge_faces;
  /// Number of faces incident to each edge (1 boundary, 2 interior, 3+ non-manifold).
  std::vector<int> edge_face_count;
  RowMatX3i face_edges;

  /// Faces around each vertex in CSR form: vertex_faces[vertex_face_offsets[v] ..
  /// vertex_face_offsets[v+1]).
  std::vector<int> vertex_face_offsets;
  std::vector<int> vertex_faces;

  /// One-ring neighbours in CSR form. For manifold vertices they are ordered
  /// counter-clockwise (seen from the side the face normals point to); for a
  /// boundary vertex the ring starts at the boundary neighbour that follows
  /// the vertex along the face orientation and ends at the other boundary
  /// neighbour. For non-manifold vertices the order is unspecified.
  std::vector<int> ring_offsets;
  std::vector<int> ring;

  std::vector<char> vertex_is_boundary;
  /// A vertex is manifold if its faces form a single fan (closed or open).
  std::vector<char> vertex_is_manifold;

  /// Closed loops of boundary vertices, each ordered along the boundary
  /// half-edges' direction, i.e. opposite to the traversal of the faces on
  /// the boundary: around a disc whose faces are counter-clockwise seen from
  /// the front, the outer loop runs clockwise (surface on its right). Loops
  /// through non-manifold vertices are split where ambiguous.
  std::vector<std::vector<int>> boundary_loops;
  std::vector<int> nonmanifold_edges;
  std::vector<int> nonmanifold_vertices;
  /// Edges used twice in the same direction (inconsistent face orientation).
  int inconsistently_oriented_edges = 0;

  /// Connected component of each face (components joined through shared
  /// vertices), and their number. Isolated vertices are not counted.
  std::vector<int> face_component;
  int num_components = 0;

  int valence(int v) const { return ring_offsets[v + 1] - ring_offsets[v]; }
  const int* ring_begin(int v) const { return ring.data() + ring_offsets[v]; }
  const int* ring_end(int v) const { return ring.data() + ring_offsets[v + 1]; }
  bool is_boundary_edge(int e) const { return edge_face_count[e] == 1; }
  bool is_closed_manifold() const {
    return boundary_loops.empty() && nonmanifold_edges.empty() && nonmanifold_vertices.empty();
  }
  /// Index of the edge joining a and b, or -1.
  int find_edge(int a, int b) const;
};

/// Builds the topology of a mesh. Never throws for non-manifold input: such
/// elements are reported in the result. Throws InvalidInput for indices out of
/// range.
Topology build_topology(const RowMatX3i& faces, int num_vertices);
inline Topology build_topology(const TriMesh& mesh) { return build_topology(mesh.F, mesh.num_vertices()); }

/// Grows a vertex mask (one entry per vertex, nonzero = marked) by `rings`
/// one-rings: after the call every vertex within `rings` edges of a vertex
/// marked before is marked.
void grow_by_rings(const Topology& topo, std::vector<char>& mark, int rings);

}  // namespace headforge
