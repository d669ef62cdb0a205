#pragma once
// Prismatic soft-tissue elements (seed 002 §5.2): every face-mesh triangle
// and its copy offset inwards by the skin thickness along the vertex
// normals form a wedge (a triangular prism) spanning the soft tissue between
// skin and skull.
//
// Inversion. With outer (skin) corners o_k, inner corners i_k = o_k − t_k d_k
// and the outward vertical edges e_k = o_k − i_k, a wedge is valid when at all
// six corners the frame (two triangle edges, the vertical edge) is positively
// oriented:
//   ((o_{k+1} − o_k) × (o_{k+2} − o_k)) · e_k > 0   and
//   ((i_{k+1} − i_k) × (i_{k+2} − i_k)) · e_k > 0,   k = 0, 1, 2,
// the corner Jacobians of the trilinear wedge map (positive at every corner
// is the usual finite-element validity test). Zero thickness gives a flat,
// degenerate wedge, counted as inverted. The thesis saw 3–5 % inverted
// elements around lips and eyes and repaired them by hand; build_prisms does
// it automatically by Laplacian smoothing of the inner surface, only around
// the inverted elements (a neighbourhood that grows while some stay
// inverted), until none is inverted; directions and thicknesses follow from
// the smoothed inner corners. Wedges the smoothing cannot untangle (sharp
// folds of the face surface, where a vertex direction lies behind one of its
// triangles) are fixed as a last resort at their own corners: the direction
// becomes one on the outer side of all the corner's triangles (fan_direction)
// and the thickness shrinks. Before any smoothing, every direction that lies
// behind one of its vertex's triangles is replaced the same way (that alone
// inverts a wedge whatever the thickness).
#include <Eigen/Core>
#include <vector>

#include "headforge/anatomy/unfold.h"
#include "headforge/core/mesh.h"

namespace headforge::anatomy {

/// Wedge w has outer corners outer.row(F(w, k)) and inner corners inner.row(F(w, k)).
struct PrismMesh {
  RowMatX3d outer;
  RowMatX3d inner;
  RowMatX3i F;
  int num_prisms() const { return static_cast<int>(F.rows()); }
};

/// Inner surface: outer − thickness · direction (directions unit, per vertex, outward).
PrismMesh make_prisms(const TriMesh& face, const Eigen::VectorXd& thickness, const RowMatX3d& outward_directions);

/// Minimum of the six corner Jacobians of wedge w (≤ 0: inverted or flat).
double prism_min_jacobian(const PrismMesh& prisms, int w);
/// Indices of the inverted (or flat) wedges.
std::vector<int> inverted_prisms(const PrismMesh& prisms);

struct PrismRepairOptions {
  /// Smoothing rounds before giving up.
  int max_iterations = 200;
  /// Each round moves an inner corner this fraction of the way to the mean
  /// of its one-ring's inner corners.
  double step = 0.5;
  /// Vertices within this many rings of an inverted wedge are smoothed
  /// (one more ring every 20 rounds while wedges stay inverted).
  int rings = 1;
  /// Last resort, for wedges still inverted after smoothing: rounds in which
  /// the corners of each such wedge turn their direction halfway towards the
  /// mean unit normal of their outer triangles and shrink their thickness by
  /// `shrink` (a thin wedge whose vertical edges lie on the outer side of all
  /// its corner's triangles is valid). Only those corners change.
  /// The rounds stop as soon as no wedge is inverted; each round's turned
  /// directions can invert a neighbouring wedge, which the next round
  /// takes up (the shared CT head: 47–62 rounds; a cap of 60 left 3).
  int max_shrink_rounds = 200;
  double shrink = 0.85;
};

struct PrismRepairResult {
  PrismMesh prisms;
  Eigen::VectorXd thickness;   ///< after repair
  RowMatX3d directions;        ///< after repair (unit, outward)
  int inverted_before = 0, inverted_after = 0;
  /// Directions turned to the outer side of their fan before smoothing, and
  /// the wedges inverted after that.
  int directions_turned = 0, inverted_after_turning = 0;
  /// Still inverted after the smoothing rounds (before the last resort).
  int inverted_after_smoothing = 0;
  std::vector<int> inverted_before_list;
  /// Wedges whose outer (face) triangle has zero area: flat whatever the
  /// thickness, counted in inverted_after when present.
  int degenerate_outer = 0;
  int iterations = 0, shrink_rounds = 0;
  int vertices_changed = 0, vertices_shrunk = 0;
  /// Largest and mean change of a changed vertex's thickness (mesh units),
  /// largest change of a direction (degrees).
  double max_thickness_change = 0, mean_thickness_change = 0, max_direction_change_degrees = 0;
  /// The thinnest vertex after repair (mesh units), and the vertices left
  /// with less than a tenth of their measured thickness (the last resort
  /// shrinks a corner by `shrink` per round, to almost nothing over many).
  double min_thickness = 0;
  int thinned_below_tenth = 0;
};

/// Builds the wedges and repairs inverted ones (see the file comment).
PrismRepairResult build_prisms(const TriMesh& face, const Eigen::VectorXd& thickness,
                               const RowMatX3d& outward_directions, const PrismRepairOptions& options = {});

}  // namespace headforge::anatomy

namespace headforge::io {
struct VtuGrid;
}

namespace headforge::anatomy {

/// The wedges as a VTK unstructured grid (cell type 13): points are the
/// outer vertices followed by the inner ones; each cell lists its outer
/// triangle, whose normal points away from the inner one (VTK's wedge
/// orientation, checked with vtkCellValidator in the tests), then the inner
/// triangle. Point array "thickness", cell array "min_corner_jacobian".
io::VtuGrid prism_grid(const PrismMesh& prisms, const Eigen::VectorXd& thickness);

}  // namespace headforge::anatomy
