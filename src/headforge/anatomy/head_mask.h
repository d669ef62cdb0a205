#pragma once
// The outer skin of the head: which vertices of the skin isosurface belong to
// the head's outside surface, as opposed to the walls of air cavities joined
// to it (nasal cavity, airway, mouth, ear canals, all inside the largest
// isosurface component because the nostrils and the mouth open them) and to
// the support the head lies on (a table or cloth touching the back of the
// head joins the skin surface).
//
// Method, on the voxel grid:
//  1. tissue = voxels above `threshold` (between the skin iso-value and the
//     soft-tissue mode: thin foam and cloth fall below it);
//  2. an in-plane opening (erosion then dilation by a square of
//     `opening_mm` half-width in each axial slice) cuts thin supports off;
//  3. the largest 6-connected component is the head, grown back into the
//     tissue by up to `reconstruct_mm` in-plane (the opening also cuts the
//     head's own narrow parts: the nose, which an axial slice cuts into a
//     thin wedge, and the ears);
//  4. holes are filled slice by slice (2-D: enclosed cavities of each slice);
//  5. a skin vertex is outer skin when its voxel lies within `margin_mm` of
//     the filled head (so the support is left out) and not deeper inside it
//     than `depth_mm` (so cavity walls are left out).
#include <cstdint>
#include <vector>

#include "headforge/core/mesh.h"
#include "headforge/core/volume.h"

namespace headforge::anatomy {

struct OuterSkinOptions {
  /// Tissue threshold in the volume's units (required, e.g. the midpoint of
  /// the skin iso-value and the soft-tissue mode).
  double threshold = 0.0;
  /// Half-width of the in-plane opening square (mm): supports thinner than
  /// about twice this are cut off.
  double opening_mm = 3.0;
  /// Regrowth of the opened head into the tissue (mm). The opening removes
  /// the nose's front ~10 mm (shared CT: without regrowth the outer skin
  /// had no nose at all from z = 95 to 130 mm, and the face fitted to it a
  /// nose 5–10 mm too short); a support touching the head regrows by as
  /// much, a strip next to the contact.
  double reconstruct_mm = 12.0;
  /// Vertices farther than this from the filled head are dropped (mm).
  double margin_mm = 4.0;
  /// Vertices deeper than this inside the filled head are dropped (mm).
  double depth_mm = 4.0;
};

struct OuterSkinResult {
  std::vector<std::uint8_t> outer;  ///< per skin vertex
  int outer_count = 0;
  long long head_voxels = 0;  ///< of the filled head mask
};

/// See the file comment. Throws InvalidInput for an invalid volume or
/// options; ProcessingError when no voxel is above the threshold.
OuterSkinResult outer_skin(const Volume& volume, const TriMesh& skin, const OuterSkinOptions& options);

}  // namespace headforge::anatomy
