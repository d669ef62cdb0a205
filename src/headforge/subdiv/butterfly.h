#pragma once
// Modified Butterfly subdivision (Zorin, Schröder and Sweldens, "Interpolating
// subdivision for meshes with arbitrary topology", SIGGRAPH 1996) as a linear
// operator over a fixed topology, with explicit level maps.
//
// One step splits every triangle into four. Level i+1 keeps the vertices of
// level i with the same indices and positions (the scheme interpolates) and
// appends one vertex per edge of level i: vertex #V_i + e lies on edge e. The
// position of every new vertex is a fixed weighted sum of level-i positions
// (its stencil), so a level is a sparse matrix–vector product; the stencils
// and the refined connectivity are computed once per topology
// (ButterflySubdivider) and reused for any number of position sets
// (animation, individualised heads, texture coordinates, scalars).
//
// Rules for the new vertex on edge (a0, a1) — "cut" edges are boundary edges
// and user-marked crease edges, a "cut vertex" has at least one cut edge:
//   * cut edge: the four-point rule along the cut curve,
//       9/16 (a0 + a1) − 1/16 (y0 + y1),
//     where y0, y1 are the next vertices along the curve beyond a0 and a1.
//     Where the curve does not continue uniquely (the vertex has one or more
//     than two cut edges: a crease end or corner) the missing point is the
//     linear extrapolation y1 = 2 a1 − a0.
//   * interior edge whose endpoints are both either valence 6 or cut vertices:
//     the 10-point butterfly with tension w (ZSS 1996, Fig. 2):
//       a: 1/2 − w,  b: 1/8 + 2w,  c: −1/16 − w,  d: w
//     (w = 0 gives the classic 8-point butterfly 1/2, 1/8, −1/16). a are the
//     edge ends, b the two opposite vertices, c the four vertices across the
//     edges (a_i, b_j), d the two vertices continuing the edge's line beyond
//     a0 and a1 in a regular one-ring.
//   * interior edge with an interior endpoint of valence K ≠ 6 (extraordinary):
//     that endpoint's K-stencil, 3/4 on the vertex and s_j on its one-ring
//     neighbours p_j (p_0 the other endpoint):
//       K = 3: s = 5/12, −1/12, −1/12;  K = 4: s = 3/8, 0, −1/8, 0;
//       K ≥ 5: s_j = (1/4 + cos(2πj/K) + 1/2 cos(4πj/K)) / K;
//     the average of both K-stencils when both endpoints are extraordinary.
//   * the chosen rule for interior edges touching the boundary or a crease:
//     an interior extraordinary endpoint is handled by its K-stencil as
//     above (its whole one-ring exists); otherwise the 10-point butterfly is
//     used and every stencil point that would lie across a cut edge is
//     replaced by its parallelogram completion (c across (a1, b0) becomes
//     a1 + b0 − a0; d beyond a cut endpoint a1 becomes 2 a1 − a0), i.e. the
//     mesh is continued across the cut as the regular lattice it locally is.
//     The rule is affine invariant (weights sum to 1), keeps planar regions
//     planar, equals the interior rule on a regular grid with a straight
//     border, and makes the boundary and crease curves depend on curve
//     vertices only (two surfaces sharing a border subdivide to the same
//     curve). For w = 0 these are exactly the rules of OpenMesh 9's
//     ModifiedButterflyT, including its boundary handling; unlike it, creases
//     and the tension w are supported.
//
// Input requirements: an edge-manifold, vertex-manifold, consistently
// oriented triangle mesh (open or closed). Isolated vertices are allowed and
// carried through unchanged.
#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <array>
#include <utility>
#include <vector>

#include "headforge/core/mesh.h"

namespace headforge::subdiv {

/// Connectivity of one subdivision level in half-edge form.
///
/// Half-edge h = 3f + k runs from F(f,k) to F(f,(k+1)%3) with face f on its
/// left. twin[h] is the opposite half-edge or -1 on the boundary. Every level
/// is derived from the previous one in O(#F) without searching.
struct LevelTopology {
  int num_vertices = 0;
  RowMatX3i F;
  std::vector<int> twin;           ///< 3#F, -1 on boundary half-edges
  std::vector<int> halfedge_edge;  ///< 3#F, edge index of each half-edge
  /// Edge endpoints. The new vertex of edge e at the next level is #V + e.
  std::vector<std::array<int, 2>> edges;
  std::vector<int> edge_halfedge;  ///< one half-edge of each edge
  std::vector<char> edge_crease;   ///< 1 for user-marked crease edges (inherited by child edges)
  std::vector<int> valence;        ///< number of neighbours of each vertex
  std::vector<int> cut_count;      ///< number of boundary or crease edges at each vertex
  /// One outgoing half-edge per vertex (-1 for isolated vertices); for
  /// boundary vertices the outgoing boundary half-edge.
  std::vector<int> vertex_halfedge;

  int num_faces() const { return static_cast<int>(F.rows()); }
  int num_edges() const { return static_cast<int>(edges.size()); }
  static int next(int h) { return h - h % 3 + (h % 3 + 1) % 3; }
  static int prev(int h) { return h - h % 3 + (h % 3 + 2) % 3; }
  int from(int h) const { return F(h / 3, h % 3); }
  int to(int h) const { return F(h / 3, (h % 3 + 1) % 3); }
  bool is_cut_edge(int e) const { return edge_crease[e] || twin[edge_halfedge[e]] < 0; }
  /// Twin across non-cut edges only (creases separate the two sheets).
  int sheet_twin(int h) const { return edge_crease[halfedge_edge[h]] ? -1 : twin[h]; }
  bool is_boundary_vertex(int v) const {
    const int h = vertex_halfedge[v];
    return h >= 0 && twin[h] < 0;
  }
};

/// For a cut half-edge h (a0 -> a1, boundary or crease): the next vertex of
/// the cut curve beyond a1, or -1 where the curve does not continue uniquely
/// (a1 has one or more than two cut edges).
int curve_vertex_after(const LevelTopology& t, int h);
/// The same beyond a0.
int curve_vertex_before(const LevelTopology& t, int h);

/// Builds the level-0 topology. `creases` lists vertex pairs that must be
/// edges of the mesh. Throws InvalidInput for non-manifold or inconsistently
/// oriented meshes, indices out of range, and crease pairs that are not edges.
LevelTopology build_level_topology(const RowMatX3i& F, int num_vertices,
                                   const std::vector<std::array<int, 2>>& creases = {});

/// The connectivity of the next level (1-to-4 split; see the file comment
/// for the numbering). Faces: 4f + k (k < 3) is the corner triangle at
/// F(f,k), 4f + 3 the middle one.
/// With faces_only, only num_vertices and F are filled (enough to output a
/// mesh, not to subdivide further).
LevelTopology refine_topology(const LevelTopology& t, bool faces_only = false);

/// Sparse rows in compressed form: row r holds entries offsets[r] ..
/// offsets[r+1]-1 of cols / weights (no repeated column within a row).
struct SparseRows {
  std::vector<int> offsets{0};
  std::vector<int> cols;
  std::vector<double> weights;

  int rows() const { return static_cast<int>(offsets.size()) - 1; }
  int nnz() const { return offsets.back(); }
};

/// The stencil of the new vertex on edge e of topology t, as (vertex,
/// weight) pairs without repeated vertices.
std::vector<std::pair<int, double>> edge_stencil(const LevelTopology& t, int e, double tension);

/// Stencils of the new vertices of one step: row e gives vertex #V + e of
/// the next level as a combination of this level's vertices.
SparseRows butterfly_stencils(const LevelTopology& t, double tension);

/// One level of a precomputed subdivision.
struct SubdivisionLevel {
  LevelTopology topology;  ///< connectivity of this level
  SparseRows stencils;     ///< rows for the new vertices of the next level (empty on the finest level)
};

struct ButterflyOptions {
  /// Tension w of the 10-point stencil; 0 (the default) is the classic
  /// 8-point butterfly, which reproduces cubic polynomials on regular grids.
  /// Useful values are small (|w| of a few hundredths).
  double tension = 0.0;
  /// Level-0 edges (vertex pairs) treated as creases: subdivided by the
  /// four-point rule and acting as a border for neighbouring stencils.
  std::vector<std::array<int, 2>> creases;
  /// Keep only the faces of the finest level (not its half-edge
  /// connectivity): less memory and time when the result is only written
  /// out. topology(levels()) then has num_vertices and F only.
  bool finest_faces_only = false;
};

/// Precomputed multi-level Modified Butterfly subdivision of one topology.
///
///   ButterflySubdivider s(mesh.F, mesh.num_vertices(), 3);
///   RowMatX3d V3 = s.subdivide(mesh.V);        // level 3 positions
///   const RowMatX3i& F3 = s.faces(3);
///
/// Thread safety: const members may be called concurrently. Stencil
/// application is OpenMP-parallel over rows.
class ButterflySubdivider {
 public:
  /// Throws InvalidInput (see build_level_topology) and for levels < 0.
  ButterflySubdivider(const RowMatX3i& F, int num_vertices, int levels, const ButterflyOptions& options = {});

  int levels() const { return static_cast<int>(levels_.size()) - 1; }
  double tension() const { return tension_; }
  const SubdivisionLevel& level(int i) const { return levels_.at(i); }
  const LevelTopology& topology(int i) const { return levels_.at(i).topology; }
  int num_vertices(int i) const { return levels_.at(i).topology.num_vertices; }
  const RowMatX3i& faces(int i) const { return levels_.at(i).topology.F; }
  /// The level-(i-1) edge whose new vertex is vertex v of level i (v must be
  /// ≥ num_vertices(i-1)); vertices below that are level-(i-1) vertices.
  std::array<int, 2> parent_edge(int i, int v) const;

  /// One step: values at level i+1 from values at level i (#V_i × c, any
  /// number of columns: positions, texture coordinates, scalars).
  Eigen::MatrixXd step(int i, const Eigen::MatrixXd& values) const;
  /// Positions (row-major #V_i×3) at level i+1 into `out` (resized).
  void step(int i, const RowMatX3d& V, RowMatX3d& out) const;
  /// Positions at level `to` (default: the finest) from level-0 positions.
  RowMatX3d subdivide(const RowMatX3d& V0, int to = -1) const;
  /// The mesh at level `to` from level-0 positions.
  TriMesh subdivide_mesh(const RowMatX3d& V0, int to = -1) const;

  /// The step operator of level i as a sparse #V_{i+1}×#V_i matrix S with
  /// V_{i+1} = S V_i (identity rows for the kept vertices).
  Eigen::SparseMatrix<double, Eigen::RowMajor> step_operator(int i) const;

 private:
  std::vector<SubdivisionLevel> levels_;
  double tension_ = 0.0;
};

/// One-off: the mesh after `levels` steps (positions only; other attributes
/// are not carried). The vertex and face numbering is ButterflySubdivider's
/// and the positions agree with it to rounding (the same rules, summed term
/// by term); nothing is precomputed: the connectivity is refined in place
/// in arrays sized once for the last level refined, and new vertices are
/// evaluated straight from the rules (no stencil rows), so one call costs
/// about what one evaluation of a prepared ButterflySubdivider does plus the
/// connectivity. Use ButterflySubdivider to subdivide many position sets of
/// one topology. Throws InvalidInput as ButterflySubdivider.
TriMesh butterfly_subdivide(const TriMesh& mesh, int levels, const ButterflyOptions& options = {});

/// Row r of the stencils applied to row-major #V×3 positions `in`, written
/// to out[0..2]. The full and the local evaluations both use this, so they
/// agree bit for bit.
inline void stencil_row(const SparseRows& s, int r, const double* in, double* out) {
  double x = 0.0, y = 0.0, z = 0.0;
  for (int k = s.offsets[r]; k < s.offsets[r + 1]; ++k) {
    const double* p = in + 3 * static_cast<size_t>(s.cols[k]);
    const double w = s.weights[k];
    x += w * p[0];
    y += w * p[1];
    z += w * p[2];
  }
  out[0] = x;
  out[1] = y;
  out[2] = z;
}

/// A subdivided mesh with its attributes carried over.
struct SubdividedMesh {
  /// Positions and faces; per-vertex colours (clamped to [0,1]) and
  /// vertex_scalars subdivided with the same stencils; texture coordinates
  /// subdivided as their own mesh (FUV over UV, seams are its borders), the
  /// way seed 001 §4.3 refines its 2-D texture mesh with the same scheme;
  /// texture_file kept; normals dropped (they change).
  TriMesh mesh;
  /// False when the input had texture coordinates that could not be
  /// subdivided (a non-manifold texture layout); they are then dropped.
  bool texcoords_kept = true;
};

/// butterfly_subdivide with colours, scalars and texture coordinates.
/// Throws InvalidInput as ButterflySubdivider.
SubdividedMesh butterfly_subdivide_with_attributes(const TriMesh& mesh, int levels,
                                                   const ButterflyOptions& options = {});

/// out.row(nv + r) = Σ weights · V.row(cols) for every stencil row, and
/// out.topRows(nv) = V. `out` is resized to (nv + rows) × 3.
void apply_stencils(const SparseRows& s, const RowMatX3d& V, RowMatX3d& out);

}  // namespace headforge::subdiv
