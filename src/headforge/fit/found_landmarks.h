#pragma once
// The facial landmark detector (detect/face_landmarks.h) as the fit's
// landmark source (FitOptions::landmark_source): after stage 1 the scan's
// front view is rendered in the head frame the alignment found, dlib's
// 68-point predictor places the Multi-PIE points, and they are
// back-projected onto the scan. Each point enters the fit with the
// detector's weight (its group's weight when a scan point backs it, 0 for
// the jaw outline and for points over holes), so only the groups the
// detector reports as reliable are used.
//
// The generic model needs the annotations' 68 Multi-PIE landmarks by the
// detector's names; a model without them gets no landmarks (a warning).
#include <array>
#include <memory>
#include <string>

#include "headforge/detect/face_landmarks.h"
#include "headforge/fit/fit_scan.h"

namespace headforge::fit {

struct FoundLandmarkOptions {
  /// Each point's weight is its group's × (u₀ / max(u₀, uncertainty))²,
  /// u₀ this many millimetres of the generic model scaled into the scan by
  /// the stage-1 map (the detector's per-point scatter, docs/detect.md);
  /// 0: the group's weight alone.
  double uncertainty_reference_mm = 0.0;
  /// Each group's share of global fitting's stiff-start landmark factor
  /// (FoundLandmarks::anchors, FitOptions::found_landmark_stiff_factor; by
  /// detect::LandmarkGroup: jaw, brows, nose, eyes, mouth). Nose and mouth
  /// only: the detector's brows and eyes carry biases of 1.5–3 mm that
  /// change sign between heads, and anchoring them too moved random head 5's
  /// face 0.17 mm further off (docs/fit.md).
  std::array<double, detect::kLandmarkGroupCount> anchor_groups = {0.0, 0.0, 1.0, 0.0, 1.0};
  /// Weight of the jaw outline's points held along the outline only
  /// (SurfaceTarget::along: the tangent of the 17-point jaw polyline in the
  /// picture), where the detector's group weight for the jaw is 0: a point
  /// of the face's outline in a frontal picture is a poor 3-D point (its
  /// depth is 3.3 mm off on average) but says how high, or how far to the
  /// side, the outline's point lies. 0: not used (default). Measured at
  /// the control level (covered face, docs/fit.md): 0.5 took random heads
  /// 0–7 1.482 → 1.469 mm but heads 8–15 only 1.604 → 1.603 and the
  /// realistic scan 0.73 → 0.75; 1: 1.470 and 0.76.
  double jaw_outline_weight = 0.0;
};

/// A landmark source over a loaded detector (shared: one model file serves
/// many fits; detect() is not re-entrant, so one fit at a time uses it).
LandmarkSource facial_landmark_source(std::shared_ptr<const detect::FaceLandmarkDetector> detector,
                                      const FoundLandmarkOptions& found = {});

/// The detector with its default model (detect::default_model_path()), or
/// an empty source and the reason in `*why_not` when the model file cannot
/// be read (the fit then runs without landmarks).
LandmarkSource default_facial_landmark_source(std::string* why_not = nullptr,
                                              const detect::FaceLandmarkOptions& options = {},
                                              const FoundLandmarkOptions& found = {});

}  // namespace headforge::fit
