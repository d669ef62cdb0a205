#pragma once
// Facial skin (soft-tissue) thickness at every vertex of a face mesh, measured
// to the skull exosurface (seed 002 §5.1).
//
// For each vertex a ray is cast from the vertex along its negative normal.
// The measurement is valid when the ray meets the exosurface within
// `max_thickness` and arrives on the exosurface's outer side, i.e. the angle
// between the vertex normal and the normal of the triangle hit is under 90°.
// Vertices whose ray fails, and vertices flagged for interpolation (the
// generic head's eyes, nostrils and lower jaw, where a ray would meet the
// wrong bone or none), get values interpolated from the valid ones: the
// harmonic interpolant over the mesh graph (the fixed point of the thesis's
// iterative neighbour averaging, solved directly as one sparse system).
#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "headforge/core/mesh.h"

namespace headforge::anatomy {

struct SkinThicknessOptions {
  /// Longest accepted ray (mesh units; 40 mm covers the deepest adult facial
  /// soft tissue, about 30 mm at the gonion/cheek in obese subjects).
  double max_thickness = 40.0;
  /// Threads for ray casting (0: all).
  int threads = 0;
};

/// How a vertex got its value.
enum class ThicknessSource : std::uint8_t {
  Measured = 0,      ///< valid ray hit
  Flagged = 1,       ///< interpolated: in the region flagged for interpolation
  Missed = 2,        ///< interpolated: the ray met nothing within max_thickness
  BackFacing = 3,    ///< interpolated: the ray met the exosurface from inside (angle ≥ 90°)
};

struct SkinThicknessResult {
  Eigen::VectorXd thickness;            ///< per face-mesh vertex, mesh units
  std::vector<ThicknessSource> source;  ///< per vertex
  RowMatX3d normals;                    ///< the unit vertex normals used (angle-weighted)
  int measured = 0, flagged = 0, missed = 0, back_facing = 0;
  /// Interpolated vertices whose connected component holds no measured
  /// vertex: they get the median of all measured values (0 if none).
  int unreached = 0;
  std::vector<int> unreached_vertices;
  double cast_seconds = 0, interpolate_seconds = 0;
  /// Statistics of all values (after interpolation).
  double mean = 0, median = 0, min = 0, max = 0;
};

/// Thickness of `face` over `exosurface`. `interpolate` is empty or has one
/// entry per face vertex (non-zero: interpolate instead of measuring).
/// Throws InvalidInput for empty meshes or a flag vector of the wrong size.
SkinThicknessResult skin_thickness(const TriMesh& face, const TriMesh& exosurface,
                                   const std::vector<std::uint8_t>& interpolate = {},
                                   const SkinThicknessOptions& options = {});

/// Harmonic interpolation over the vertex graph of `faces`: rows with
/// known[v] keep values[v]; the others solve Σ_j∈N(v) (x_v − x_j) = 0.
/// Unknown vertices whose component holds no known vertex get `fallback` and
/// are listed in `unreached` (if not null). Returns the completed values.
Eigen::VectorXd harmonic_fill(const RowMatX3i& faces, const Eigen::VectorXd& values, const std::vector<bool>& known,
                              double fallback, std::vector<int>* unreached = nullptr);

}  // namespace headforge::anatomy
