#pragma once
// Computes the annotations of the generic head (generic/annotations.h) for a
// control mesh that approximates the skin of the ICT Face Model neutral head.
//
// Every feature is defined once on the ICT skin — by the ICT vertex indices of
// the 68 Multi-PIE landmarks, or by a geometric construction on the skin
// (extreme, deepest or most lateral points of the midline profile, of the ear
// and of the face; see docs/generic_annotations.md for each definition) — and
// carried to the control mesh by closest points; the midline profile points
// are found again by the same definitions on the control mesh's own midline
// curve. Features of the subject's left side (+X) and of the midline are placed; the right side is their
// mirror image through the control mesh's mirror map, so left/right pairs are
// exact mirror images. Midline points are placed on the intersection of the
// control mesh with the plane x = 0.
//
// Works for any control mesh that approximates the ICT skin in ICT's frame
// (millimetres, +Y up, +Z the face direction, +X the subject's left) and is
// mirror-symmetric about x = 0 with the given map.
//
// Throws InvalidInput when the mirror map does not fit the mesh (wrong size,
// not an involution, mirror triangles missing), and ProcessingError when a
// feature cannot be found on the ICT skin (e.g. an input that is not the ICT
// head).
#include <string>
#include <vector>

#include "headforge/core/mesh.h"
#include "headforge/core/progress.h"
#include "headforge/generic/annotations.h"
#include "headforge/generic/ict_source.h"

namespace headforge::generic {

struct AnnotateOptions {
  /// Feature boxes are the feature's bounding box grown on every side by
  /// max(box_margin_mm, box_margin_fraction × the box's extent along that
  /// axis). 12 mm and 30 % cover the spread of adult ear, nose and mouth
  /// positions relative to the head after an affine alignment (adult ear
  /// length varies by about ±10 % around 60 mm and its height on the head by
  /// a similar amount; nose and mouth width by about ±15 %).
  double box_margin_mm = 12.0;
  double box_margin_fraction = 0.30;
  /// Soft-tissue menton is the lowest chin point no more than this far
  /// behind pogonion (mm); behind it the contour turns into the neck.
  double menton_depth_mm = 15.0;
  /// An ear-flap vertex stands at least this far (mm) lateral of the head
  /// surface that a ray towards the midline reaches next.
  double ear_flap_gap_mm = 1.0;
  /// The attached front of the ear (helix root, tragus, antihelix) stands
  /// at least this far (mm) lateral of a quadratic fitted to the head
  /// surface around the ear.
  double ear_protrusion_mm = 2.5;
  /// The neck clipping plane lies this far below menton (mm).
  double neck_clip_below_menton_mm = 10.0;
  /// The back-of-head clipping plane lies this far behind the most posterior
  /// ear point (mm).
  double back_clip_behind_ear_mm = 10.0;
  /// Optional progress/log sink.
  Reporter* reporter = nullptr;
};

/// Named points and vertex sets located on the ICT skin (ICT vertex indices),
/// before they are carried to a control mesh. Only the midline and the
/// subject's left side are listed; the right side is their mirror image.
struct IctFeatures {
  /// Mirror map of the ICT skin vertices (nearest reflected vertex).
  std::vector<int> mirror;
  /// (name, ICT vertex) of every geometric feature point, midline and left.
  std::vector<std::pair<std::string, int>> points;
  /// Left ear: flap (stands off the head) and whole ear (flap + concha).
  std::vector<int> left_ear_flap, left_ear;
  /// Left side surfaces a scanner usually misses behind the ear: the medial
  /// side of the flap and the head surface under it.
  std::vector<int> left_behind_ear;
  /// The boundary loop of the mouth opening and of each eye opening.
  std::vector<int> mouth_loop, left_eye_loop, right_eye_loop;
  /// Nostril and nasal-cavity vertices (both sides).
  std::vector<int> nostrils;
  /// The 14 ear feature points of the left ear in order p1..p14.
  std::vector<int> left_ear14;

  int find(const std::string& name) const;  ///< ICT vertex or -1
};

/// Locates the features on the ICT skin (throws ProcessingError when one
/// cannot be found).
IctFeatures locate_ict_features(const IctHead& ict, const AnnotateOptions& options = {});

/// All annotations of a control mesh (units of the mesh: mm).
Annotations annotate_generic_head(const TriMesh& control, const std::vector<int>& mirror, const IctHead& ict,
                                  const AnnotateOptions& options = {});

/// For every ICT skin vertex its closest point (triangle, barycentric) on the
/// control mesh: the per-vertex correspondence between ICT-derived heads and
/// heads fitted from the generic control mesh.
std::vector<SurfacePoint> ict_correspondence(const TriMesh& control, const IctHead& ict);

/// The 68 Multi-PIE landmark names in their standard order (index 0..67).
const std::vector<std::string>& multipie68_names();

}  // namespace headforge::generic
