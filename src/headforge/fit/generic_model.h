#pragma once
// The generic head asset (generic/generic_head.h) as the plain-data model
// the scan fit uses (fit/fit_scan.h).
#include <string>
#include <vector>

#include "headforge/fit/fit_scan.h"
#include "headforge/generic/generic_head.h"

namespace headforge::fit {

struct GenericModelOptions {
  /// Use the annotations' back-of-head clipping plane in the initial
  /// alignment too. Off by default: on scans with holes at the crown it
  /// removes the far side of the head that covers them (docs/fit.md).
  bool clip_back_of_head = false;
  /// Use the neck plane.
  bool clip_neck = true;
  /// Annotation groups whose binding edges the global fit uses: the
  /// thesis's (lips, behind the ears) and the nostrils. The "under_chin"
  /// group is left out: binding pulls edges towards zero length, which on
  /// scans with data under the chin (busts such as the Lee Perry-Smith scan)
  /// gathers the jaw line into a point; the shape-preserving smoothness term
  /// already keeps that region where there is no data.
  std::vector<std::string> binding_groups = {"lips", "behind_ear_left", "behind_ear_right", "nostrils"};
  /// Annotation regions whose vertices are FitModel::stiff_vertices: the
  /// eye caps and lid margins, which eyeball points seen through an open
  /// eye pull back (docs/fit.md). Empty: none.
  std::vector<std::string> stiff_regions = {"eyes"};
};

/// Control mesh, clipping planes (by name: "neck", "back_of_head"), feature
/// boxes (their landmarks by the landmarks' nearest vertices), binding
/// edges of the chosen groups, constrained vertices and every landmark. Throws InvalidInput when
/// a box names an unknown landmark.
FitModel fit_model_from(const generic::GenericHead& head, const GenericModelOptions& options = {});

/// For a template without annotations (a plain head mesh given as the
/// generic model): the vertices of its openings' rims and `rings` rings
/// around them, as FitModel::stiff_vertices. Openings are the boundary
/// loops but the longest (the template's outer cut, e.g. at the neck):
/// eyes and mouth, behind which a scan sees eyeballs, teeth and the mouth's
/// inside that the template does not model, and which pull the lid and lip
/// linings in when those are free (docs/fit.md, "Against the peers").
std::vector<int> vertices_near_openings(const TriMesh& control, int rings);

}  // namespace headforge::fit
