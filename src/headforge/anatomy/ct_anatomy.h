#pragma once
// The CT anatomy pipeline of seed 002, end to end and without hand-made input:
// iso-values from the histogram → skin and skull isosurfaces → skull axis →
// cylindrical range map → automatic (or given) fill/discard masks → membrane
// fill → exosurface → skin thickness of the face mesh → prismatic elements
// with automatic repair of inverted ones.
//
// The face mesh is given by the caller (e.g. the generic head fitted to the
// CT skin). Without one, the skin isosurface of the volume block-averaged to
// `default_face_spacing` is used (one vertex per few millimetres).
#include <array>
#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "headforge/anatomy/iso_values.h"
#include "headforge/anatomy/range_map.h"
#include "headforge/anatomy/skin_thickness.h"
#include "headforge/anatomy/soft_tissue.h"
#include "headforge/core/mesh.h"
#include "headforge/core/progress.h"
#include "headforge/core/volume.h"

namespace headforge::anatomy {

struct CtAnatomyOptions {
  /// Iso-values in the volume's units; NaN: from the histogram.
  double skin_iso = std::nan("");
  double bone_iso = std::nan("");
  /// Taubin smoothing steps of the skin and skull isosurfaces.
  int smoothing_iterations = 5;
  /// Range map size: Np planes × Nr rays. 128 × 256 samples the skull every
  /// ~1.5 mm vertically and ~2 mm around at a 80 mm radius (the thesis: 100 × 100).
  int range_rows = 128;
  int range_columns = 256;
  /// Masks; when unset they are found automatically from the range map.
  std::optional<Mask> fill_mask, discard_mask;
  /// Automatic masks, with outward-spike filling off: on a real skull the
  /// nasal bones, teeth and chin rise more than any spike threshold above a
  /// morphological opening, and filling them moved the exosurface of the whole
  /// lower face inwards (shared CT: mean thickness 13.7 mm with spike filling
  /// at 6 mm, 9.7 mm without; published facial means are 5–15 mm).
  AutoMaskOptions auto_masks = [] {
    AutoMaskOptions o;
    o.spike_height = std::numeric_limits<double>::infinity();
    return o;
  }();
  SkullAxisOptions axis;
  SkinThicknessOptions thickness;
  PrismRepairOptions prisms;
  /// Build prisms only over face triangles whose three vertices were
  /// measured or flagged (skull beneath them); false: over every triangle,
  /// including those whose thickness was only interpolated across missing
  /// bone (neck, the discarded back of the head).
  bool prisms_over_measured_only = true;
  /// Voxel size (mm) of the block-averaged volume whose skin isosurface is
  /// the face mesh when none is given.
  double default_face_spacing = 4.0;
  int threads = 0;
  Reporter* reporter = nullptr;
};

struct CtAnatomyResult {
  IsoValues histogram;
  double skin_iso = 0, bone_iso = 0;
  TriMesh skin, skull, exosurface, face;
  bool face_given = false;
  SkullAxis axis;
  RangeMap range_map;
  FaceMasks masks;
  bool masks_automatic = true;
  MembraneResult membrane;
  SkinThicknessResult thickness;
  PrismRepairResult prisms;
  /// The face triangles the prisms were built over (prism w is over
  /// face triangle prism_faces[w]) and the sub-mesh they form.
  std::vector<int> prism_faces;
  TriMesh prism_surface;
  /// Wall-clock seconds per step, in order.
  std::vector<std::pair<std::string, double>> seconds;
  double total_seconds = 0;
};

/// Runs the pipeline. `face` may be null (see the file comment); `interpolate`
/// flags face vertices whose thickness is interpolated instead of measured
/// (empty: none). Throws InvalidInput for an invalid volume or masks of the
/// wrong size, ProcessingError when a surface comes out empty.
CtAnatomyResult build_ct_anatomy(const Volume& volume, const TriMesh* face,
                                 const std::vector<std::uint8_t>& interpolate = {},
                                 const CtAnatomyOptions& options = {});

}  // namespace headforge::anatomy
