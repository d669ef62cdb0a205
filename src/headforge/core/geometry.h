#pragma once
// Per-face and per-vertex differential quantities of a triangle mesh.
#include <vector>

#include "headforge/core/mesh.h"

namespace headforge {

/// Unit face normals (#F×3), from the right-hand rule on (v0, v1, v2).
/// Degenerate (zero-area) faces get a zero normal.
RowMatX3d face_normals(const TriMesh& mesh);

/// Face areas (#F).
Eigen::VectorXd face_areas(const TriMesh& mesh);

/// How face normals are combined into vertex normals.
enum class NormalWeighting {
  /// Weight by the interior angle of the face at the vertex (Thürmer and
  /// Wüthrich 1998). Independent of how a region is triangulated; the default.
  Angle,
  /// Weight by face area (the sum of unnormalised cross products).
  Area,
  /// Every incident face counts once.
  Uniform,
};

/// Unit vertex normals (#V×3). Isolated vertices get a zero normal.
RowMatX3d vertex_normals(const TriMesh& mesh, NormalWeighting weighting = NormalWeighting::Angle);

/// Total surface area.
double surface_area(const TriMesh& mesh);

/// How much a surface turns from face to face: the angles between the unit
/// normals of the two faces of each interior edge. A smooth surface sampled
/// finely has small angles everywhere (they halve with each subdivision
/// level); a crumpled one has large angles, and an edge whose faces' normals
/// differ by more than 90° is a fold (the surface doubles back on itself).
struct NormalTurning {
  int edges = 0;              ///< interior edges counted (two faces, both in the mask, neither degenerate)
  double mean_degrees = 0.0;  ///< mean angle
  double p95_degrees = 0.0;   ///< 95th percentile of the angles
  int folded = 0;             ///< edges with an angle above 90°
};

/// The normal turning over the edges between faces that are both in
/// `face_mask` (#F entries, non-zero: counted; empty: every face). Edges of
/// more than two faces are left out. Throws InvalidInput for a mask of the
/// wrong size.
NormalTurning normal_turning(const TriMesh& mesh, const std::vector<char>& face_mask = {});

}  // namespace headforge
