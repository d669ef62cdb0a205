#pragma once
// The CT anatomy pipeline of seed 002, end to end and without hand-made input:
// iso-values from the histogram → skin and skull isosurfaces → skull axis →
// cylindrical range map → automatic (or given) fill/discard masks → membrane
// fill → exosurface → skin thickness of the face mesh (to the exosurface, and
// the soft-tissue depth to the first bone in the volume) → prismatic elements
// with automatic repair of inverted ones.
//
// The face mesh is, in this order of preference: the one given by the caller
// (in the volume's coordinates); the generic head fitted to the CT skin
// isosurface (ct_face_fit.h) when `generic_head` is set, with its eye,
// nostril and lower-jaw regions flagged for interpolation and its named
// landmarks carried to the face mesh (or, with `generic_topology_face`, a
// given face in the generic topology registered to the CT by the fitted
// head's landmarks), then refined onto the outer skin (face_refine.h); else
// the skin isosurface of the volume block-averaged to `default_face_spacing`
// (one vertex per few millimetres). The face mesh's distance to the outer
// skin (ISD, seed 002 §4.5, over the part of the skin it represents) is
// measured in every case.
#include <array>
#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "headforge/align/closest_point_deform.h"
#include "headforge/align/registration.h"
#include "headforge/align/surface_distance.h"
#include "headforge/anatomy/ct_face_fit.h"
#include "headforge/anatomy/face_refine.h"
#include "headforge/anatomy/head_mask.h"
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
  /// The soft-tissue depth to the first bone in the volume (skin_thickness.h),
  /// beside the thickness to the exosurface; needs the histogram's
  /// soft-tissue mode (skipped when the volume has none).
  bool measure_tissue_depth = true;
  TissueDepthOptions tissue_depth;
  TissueLevelOptions tissue_levels;
  PrismRepairOptions prisms;
  /// Build prisms only over face triangles whose three vertices were
  /// measured or flagged (skull beneath them); false: over every triangle,
  /// including those whose thickness was only interpolated across missing
  /// bone (neck, the discarded back of the head).
  bool prisms_over_measured_only = true;
  /// The generic head to fit to the CT skin as the face mesh when no face
  /// is given (null: the block-averaged skin isosurface below).
  const generic::GenericHead* generic_head = nullptr;
  CtFaceFitOptions face_fit;
  /// A face mesh in the generic head's topology at level `face_fit.levels`
  /// (the control mesh for 0), in its own coordinates: e.g. the generic head
  /// fitted to a surface scan of the same subject (`headforge fit`). Needs
  /// `generic_head`, which is fitted to the CT skin as usual; the named
  /// landmarks of both (the same triangles and barycentrics on both meshes)
  /// register the given face to the CT by a similarity transform
  /// (align/registration.h), and it then takes the fitted face's place
  /// (refinement, snap, thickness, prisms). Null: the fitted face is used.
  const TriMesh* generic_topology_face = nullptr;
  /// After the fit, refine the face mesh onto the outer skin (face_refine.h:
  /// non-rigid ICP with a Laplacian stiffness, correspondences both ways).
  bool refine_face = true;
  FaceRefineOptions refine;
  /// After the refinement, move the face mesh's vertices onto the skin surface by
  /// the closest-point deformation of seed 002 §4.4 (align/closest_point_deform.h),
  /// within `snap.max_distance` and where the skin faces the same way.
  bool snap_face_to_skin = true;
  align::ClosestPointDeformOptions snap = [] {
    align::ClosestPointDeformOptions o;
    o.max_distance = 8.0;  // mm: the fit's typical residual is a few millimetres
    o.min_normal_cosine = 0.5;
    o.smoothing_iterations = 2;  // removes single vertices snapped to another sheet
    return o;
  }();
  /// After the snap, unfold the face mesh where it folds over itself
  /// (unfold.h); wedges over a folded fan cannot all be valid.
  UnfoldOptions unfold;
  /// Outer skin selection (the threshold is set from the iso-values).
  OuterSkinOptions outer_skin;
  /// Voxel size (mm) of the block-averaged volume whose skin isosurface is
  /// the face mesh when neither a face nor a generic head is given.
  double default_face_spacing = 4.0;
  int threads = 0;
  Reporter* reporter = nullptr;
};

/// Thickness at a named landmark: the barycentric interpolation of the
/// values at the corners of its face-mesh triangle.
struct LandmarkThickness {
  std::string name;
  double thickness = 0.0;  ///< mm
  /// Corners of the landmark's triangle whose value was measured by a ray
  /// (3: measured; 0: interpolated, e.g. in a flagged region).
  int measured_corners = 0;
  /// The point at that depth along the landmark's inward normal lies on the
  /// membrane of the exosurface (a filled range-map pixel: no skull there,
  /// e.g. across the nasal aperture or an orbit), not on bone.
  bool over_membrane = false;
  /// The soft-tissue depth to the first bone along the landmark's own inward
  /// ray in the volume (skin_thickness.h: tissue_depth_along): depth (NaN
  /// when none), where the search ended, the skin's offset from the
  /// landmark, the largest value met, and (only when the search found no
  /// bone) the profile at 1 mm steps from the skin.
  TissueDepthSample tissue;
};

struct CtAnatomyResult {
  IsoValues histogram;
  double skin_iso = 0, bone_iso = 0;
  TriMesh skin, skull, exosurface, face;
  bool face_given = false;
  /// The generic head fitted to the skin, when it gave the face mesh.
  std::optional<CtFaceFitResult> face_fit;
  /// The registration of generic_topology_face to the CT (when given).
  std::optional<align::RegistrationResult> face_registration;
  /// The refinement onto the outer skin and the closest-point snap of the
  /// fitted face (when done).
  std::optional<FaceRefineResult> refine;
  std::optional<align::ClosestPointDeformResult> snap;
  /// Unfolding of the refined face mesh (soft_tissue.h).
  UnfoldResult unfold;
  /// The outer skin (head_mask.h): skin vertices of the head's outside
  /// surface, without cavity walls and support, and its surface.
  OuterSkinResult outer_skin;
  OuterSkinSurface outer_surface;
  /// Face mesh against the outer skin over the region it represents
  /// (face_refine.h: ISD, both directions, per region), as the fit left it
  /// (fitted face only) and in the end.
  std::optional<FaceSkinDistance> face_to_skin_fitted;
  FaceSkinDistance face_to_skin;
  /// Regions of the generic head on the face mesh (fitted face only).
  FaceRegions face_regions;
  /// Thickness at the face fit's named landmarks (as measured and
  /// interpolated, before prism repair), in
  /// the order of face_fit->landmarks.
  std::vector<LandmarkThickness> landmark_thickness;
  SkullAxis axis;
  RangeMap range_map;
  FaceMasks masks;
  bool masks_automatic = true;
  MembraneResult membrane;
  SkinThicknessResult thickness;
  /// Levels and per-vertex soft-tissue depth to bone (when measured).
  std::optional<TissueLevels> tissue_levels;
  TissueDepthResult tissue_depth;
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
/// (empty: none, or the fitted generic head's regions). Throws InvalidInput for an invalid volume or masks of the
/// wrong size, ProcessingError when a surface comes out empty.
CtAnatomyResult build_ct_anatomy(const Volume& volume, const TriMesh* face,
                                 const std::vector<std::uint8_t>& interpolate = {},
                                 const CtAnatomyOptions& options = {});

}  // namespace headforge::anatomy
