#pragma once
// Where a bust scan's head ends: the neck level along a given up direction.
//
// Scans often carry the shoulders and chest (e.g. the Lee Perry-Smith scan),
// while the generic head stops below the chin. Initialising the initial
// alignment from the bounding boxes (the thesis's method) would then stretch
// the generic head over the whole bust. The neck is found from the width
// profile along `up`: the scan is cut into slices; a slice's width is the
// larger of its 2–98% percentile extents along two directions perpendicular
// to `up`. A slice j is a neck when it is narrower than the widest slice
// above it (the head) by `neck_ratio` and some slice below it is wider than
// that head width by `shoulder_ratio`; the narrowest such slice wins, and
// the cut is its lower edge. Head-only scans (the neck below the head never
// widens again) have no neck: nothing is cut.
#include <Eigen/Core>
#include <optional>

#include "headforge/core/mesh.h"

namespace headforge::fit {

struct NeckDetectionOptions {
  int slices = 40;
  /// Neck width ≤ neck_ratio × head width (a neck is about 0.6–0.75 of the
  /// head's width).
  double neck_ratio = 0.85;
  /// Shoulders ≥ shoulder_ratio × head width (shoulders are 2–3 head widths).
  double shoulder_ratio = 1.5;
  /// The neck lies between these fractions of the height below the top
  /// (a head is at least a fifth of a bust).
  double min_depth = 0.2;
  double max_depth = 0.85;
  /// Slices with fewer points are ignored.
  int min_slice_points = 8;
};

struct NeckLevel {
  double height = 0.0;       ///< cut level: up · x (points with up · x ≥ height are the head)
  double head_width = 0.0;   ///< widest slice above the neck
  double neck_width = 0.0;   ///< the neck slice
  double below_width = 0.0;  ///< widest slice below the neck
};

/// The neck level of `points` along the unit vector `up`, or nullopt when the
/// width profile shows no neck with shoulders below it.
std::optional<NeckLevel> find_neck_level(const RowMatX3d& points, const Eigen::Vector3d& up,
                                         const NeckDetectionOptions& options = {});

}  // namespace headforge::fit
