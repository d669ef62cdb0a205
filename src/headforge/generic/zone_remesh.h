#pragma once
// Isotropic remeshing of a triangle mesh zone by zone, each zone with its own
// target edge length, keeping constrained polylines as edges (CGAL 5.5
// Polygon_mesh_processing::isotropic_remeshing: Botsch & Kobbelt, "A
// remeshing approach to multiresolution modeling", SGP 2004). CGAL 5.5 only
// supports one target length per call, so the zones are remeshed one after
// the other; every zone's border is a constrained polyline of its pass.
// This file is the only one that includes CGAL.
#include <array>
#include <functional>
#include <vector>

#include "headforge/core/mesh.h"

namespace headforge::generic {

struct ZoneRemeshOptions {
  /// Target edge length of each zone id (zone ids index this vector).
  std::vector<double> zone_edge_length;
  /// Zones in the order they are remeshed (usually coarsest first).
  std::vector<int> zone_order;
  int iterations = 6;        ///< remeshing iterations per zone
  int relaxation_steps = 2;  ///< tangential relaxation steps per iteration
  /// Last pass over every face with flips, relaxation and projection only.
  int final_iterations = 2;
  /// Vertices on constrained polylines slide along them during relaxation
  /// (they are not projected: callers put them back on their curves).
  bool relax_constraints = false;
  /// Projects a point onto the surface being approximated (closest point).
  std::function<Eigen::Vector3d(const Eigen::Vector3d&)> project;
};

struct ZoneRemeshInput {
  RowMatX3d V;
  RowMatX3i F;
  std::vector<int> face_zone;                        ///< #F zone ids
  std::vector<std::array<int, 2>> constrained_edges; ///< kept as polylines (may be split/collapsed along themselves)
  std::vector<int> fixed_vertices;                   ///< never moved or removed
};

struct ZoneRemeshResult {
  RowMatX3d V;
  RowMatX3i F;
  std::vector<int> face_zone;
  /// Constrained edges of the result (every boundary edge included).
  std::vector<std::array<int, 2>> constrained_edges;
  /// Indices of the input's fixed vertices in the result (same order).
  std::vector<int> fixed_vertices;
};

/// Remeshes the input as described above. Boundary edges are always
/// constrained; their vertices and those of the constrained polylines slide
/// along them. Throws ProcessingError if the result is not a valid mesh.
ZoneRemeshResult remesh_by_zones(const ZoneRemeshInput& input, const ZoneRemeshOptions& options);

}  // namespace headforge::generic
