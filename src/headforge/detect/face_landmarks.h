#pragma once
// The 68 facial landmarks (Multi-PIE / iBUG order, the generic head's
// "multipie68" set) detected automatically on a scan.
//
// Method
//  1. View. The head frame comes from the generic model's pose on the scan
//     (the generic → scan affine transform of the initial alignment,
//     fit/initial_alignment.h): up and facing directions are the transformed
//     generic axes, the image centre is the centre of the generic head's 68
//     landmarks placed on the scan. The camera is orthographic, in front of
//     the face, looking back along the facing direction, with the subject's
//     left on the image's right (a photograph of the person).
//  2. Render. Every scan point is a disc (splat) of a radius from the
//     sample spacing around it, written into a depth buffer; the nearest
//     surface wins. Small gaps (the scanner's dropouts) are closed. The
//     picture is the depth buffer shaded by its own normals (Lambert, a
//     light above the camera), since the scans of most heads carry no
//     colour; with per-point colours the colour of the nearest point is
//     used, shaded the same way. Each view (`views`: the front and views
//     turned by small yaws/pitches) is shaded under each of `lights`.
//  3. Predict. dlib's frontal face detector looks for the face; the
//     detection overlapping the rectangle of the generic head's landmarks
//     projected into the picture is kept, otherwise that projected
//     rectangle is used. dlib's 68-point shape predictor (an ensemble of
//     regression trees, Kazemi and Sullivan 2014, trained on iBUG 300-W)
//     places the points inside the rectangle and in copies of it shifted
//     by ±`prediction_jitter`. With `mirror_average` the picture is also
//     flipped left–right, predicted again, and each point averaged with its
//     mirror partner's flipped prediction (halves the bias of the predictor
//     on renders). The scatter of all predictions is the point's
//     uncertainty. The points of the lights are averaged in the picture.
//  4. Back-project. Each 2-D point is taken to the scan surface along its
//     pixel ray: the scan points whose pixel lies within
//     `backproject_radius_px` of it and which are at the front (within
//     `depth_tolerance` of the depth buffer) give the depth (their median);
//     the landmark is the point of the ray at that depth. A point with no
//     front scan point near it takes the depth of a closed gap under it,
//     else (a hole) gets no landmark (valid = false). The views' 3-D
//     points are combined per landmark (per-axis median in the first
//     view's frame).
//  5. Correct. Each point's mean signed error measured on other simulated
//     heads (`offsets`, in the picture's frame) is subtracted: dlib's
//     training data define the brows and eyes a few millimetres away from
//     the generic head's landmarks.
//
// The jaw points (0–16) lie on the face's outline in a frontal picture, not
// on fixed skin points: they are the least reliable (docs/detect.md has the
// measured errors per group). `group_weights` gives each group a weight for
// fitting; a weight of 0 marks the group as not to be used.
//
// Errors: IoError when the model file is missing or unreadable (naming it);
// InvalidInput for a scan with fewer than `min_points` points, non-finite
// coordinates, a singular pose, or generic landmarks that are not 68×3;
// ProcessingError when no point falls into the picture.
#include <Eigen/Core>
#include <array>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "headforge/core/mesh.h"
#include "headforge/generic/annotations.h"
#include "headforge/viz/image.h"

namespace headforge::detect {

/// Number of Multi-PIE landmarks.
inline constexpr int kFaceLandmarkCount = 68;

/// Groups of the 68 points: jaw 0–16, brows 17–26, nose 27–35, eyes 36–47,
/// mouth 48–67.
enum class LandmarkGroup : int { Jaw = 0, Brows = 1, Nose = 2, Eyes = 3, Mouth = 4 };
inline constexpr int kLandmarkGroupCount = 5;
LandmarkGroup landmark_group(int index);
/// "jaw", "brows", "nose", "eyes", "mouth".
const char* landmark_group_name(LandmarkGroup group);

/// The generic head's names of the 68 points in their order (jaw_00 …
/// jaw_16, brow_right_0 …, nose_bridge_0 …, nose_base_0 …, eye_right_0 …,
/// eye_left_0 …, lip_outer_00 … lip_outer_11, lip_inner_0 … lip_inner_7;
/// "right" is the subject's right, the image's left).
const std::vector<std::string>& multipie68_names();

/// The index of each point's left–right mirror partner (an involution).
const std::array<int, kFaceLandmarkCount>& multipie68_mirror();

/// The 68 points of the annotations' "multipie68" set on a control mesh
/// (68×3, in the mesh's frame). Throws InvalidInput when the set or one of
/// its landmarks is missing or the set does not have the names above.
RowMatX3d multipie68_positions(const TriMesh& control, const generic::Annotations& annotations);

/// Environment variable that overrides the default model path.
inline constexpr const char* kModelPathEnv = "HEADFORGE_DLIB_LANDMARK_MODEL";
/// Debian libdlib-data's trained 68-point predictor.
inline constexpr const char* kDebianModelPath = "/usr/share/dlib/shape_predictor_68_face_landmarks.dat";
/// $HEADFORGE_DLIB_LANDMARK_MODEL when set and not empty, else the Debian path.
std::string default_model_path();

/// The mean signed error of each point (right, up, toward the camera, mm)
/// measured by `detect_quality --calibrate --first-seed 201 --heads 7` on
/// typical scans of seven random ICT heads (seeds 201–207, none of the
/// evaluation heads), with the default options.
std::vector<Eigen::Vector3d> default_landmark_offsets();

struct FaceLandmarkOptions {
  /// The dlib shape predictor file (empty: default_model_path()).
  std::string model_path;
  /// Picture size (square, pixels).
  int image_size = 400;
  /// Width of the generic landmarks' box (jaw to jaw) as a fraction of the
  /// picture width. 0.5: a face about 200 pixels wide, the size of the
  /// faces of iBUG 300-W the predictor was trained on.
  double face_fraction = 0.5;
  /// Splat radius = splat_spacings × the median distance of a point to its
  /// 6th nearest neighbour (at least 0.75 pixel): closes the surface
  /// between neighbouring points.
  double splat_spacings = 1.0;
  /// Scan points further than this (fraction of the generic head's scale
  /// on the scan, i.e. millimetres for a millimetre scan) behind the depth
  /// buffer at their pixel are hidden (back-projection and colours).
  double depth_tolerance_mm = 3.0;
  /// Back-projection neighbourhood of a landmark pixel (at least the splat
  /// radius).
  double backproject_radius_px = 1.5;
  /// Smoothing of the depth buffer before shading (Gaussian σ in pixels):
  /// the scanner's noise would otherwise speckle the normals.
  double shading_blur_px = 1.5;
  /// Gaps in the depth buffer up to about this width (generic-model units
  /// scaled by the pose: mm on a millimetre scan) are closed before
  /// shading: the scanner's dropouts would show as dark specks (0: off).
  double close_gaps_mm = 6.0;
  /// The predictor also runs on the face rectangle shifted by ± this
  /// fraction of its size (a 3×3 grid of shifts), and all predictions are
  /// averaged (0: the rectangle only).
  double prediction_jitter = 0.06;
  /// Splat radii from each point's neighbourhood spacing (see the .cpp)
  /// instead of the scan's median spacing, for scans of uneven density;
  /// points in neighbourhoods sparser than max_splat_spacings × the median
  /// are outliers.
  bool adaptive_splats = true;
  double max_splat_spacings = 8.0;
  /// A landmark over a gap that the picture closed (close_gaps_mm) takes
  /// the gap's interpolated depth (else it is not valid).
  bool backproject_closed_gaps = true;
  /// Directions towards the light of the shading (picture frame: right,
  /// up, toward the camera). Each view is shaded under each light and the
  /// predictor's points averaged over the lights in the picture; the first
  /// light's picture is the one reported. Default: from above, one to each
  /// side (one light: the 51 points without the jaw 1.48 mm on eight random
  /// heads, the two 1.42; docs/detect.md).
  std::vector<Eigen::Vector3d> lights = {Eigen::Vector3d(-0.2, 0.5, 1.0), Eigen::Vector3d(0.2, 0.5, 1.0)};
  /// The views the points are predicted on: (yaw, pitch) in degrees from
  /// the front view (yaw about the head's up, positive: the camera moves to
  /// the subject's left; pitch positive: the camera moves up). The first
  /// is the reference (its picture, pixels and scatter are reported; the
  /// offsets are in its frame); each view's points are back-projected onto
  /// the scan and the 3-D positions combined per point. Default: the front
  /// and 5° to each side (±10° made the eyes worse; docs/detect.md).
  std::vector<Eigen::Vector2d> views = {Eigen::Vector2d(0.0, 0.0), Eigen::Vector2d(-5.0, 0.0), Eigen::Vector2d(5.0, 0.0)};
  /// Combine the views by the per-axis median (in the reference frame) when
  /// at least 3 of them back a point (else by the mean).
  bool view_median = true;
  /// Use dlib's frontal face detector (else the projected rectangle only).
  bool use_face_detector = true;
  /// A detection is used when its overlap (intersection over union) with
  /// the projected rectangle is at least this.
  double min_detection_overlap = 0.3;
  /// Also predict on the mirrored picture and average (see the method).
  bool mirror_average = true;
  /// Use the scan's colours when it has them (else normal shading only).
  bool use_colors = true;
  /// Weight of each group for fitting (0: do not use), in the order of
  /// LandmarkGroup. Defaults from the errors measured on typical scans of
  /// random ICT heads (docs/detect.md): the jaw outline is 3.3 mm off on
  /// average (up to 7 mm) and left out; nose, eyes and mouth 1.0–1.3 mm,
  /// brows 1.9 mm. Brows and eyes weigh half: their error is a bias that
  /// changes from head to head (up to 3 mm), which global fitting's
  /// tangential release carries into the face; covered face at the control
  /// level over random heads 0–7 1.523 → 1.490 mm, over the unseen heads
  /// 8–15 1.681 → 1.629 (docs/fit.md, "The tangential release").
  std::array<double, kLandmarkGroupCount> group_weights = {0.0, 0.5, 1.0, 0.5, 1.0};
  /// Per-point offset added to each detected landmark, in the picture's
  /// frame (right, up, toward the camera) in generic-model units scaled by
  /// the pose: where the predictor's training data put a point and where
  /// the generic head's landmark lies differ systematically (docs/detect.md).
  /// Empty: no correction; default: default_landmark_offsets().
  std::vector<Eigen::Vector3d> offsets = default_landmark_offsets();
  /// The generic model's up and facing directions (headforge's frame).
  Eigen::Vector3d generic_up = Eigen::Vector3d::UnitY();
  Eigen::Vector3d generic_forward = Eigen::Vector3d::UnitZ();
  /// Smallest number of scan points accepted.
  int min_points = 100;
};

/// One detected landmark.
struct FaceLandmark {
  int index = 0;         ///< 0..67
  std::string name;      ///< generic head's name
  LandmarkGroup group = LandmarkGroup::Jaw;
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();  ///< in `image` (x right, y down)
  /// Scan coordinates; meaningful only when valid.
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  /// A front scan point was found near the pixel.
  bool valid = false;
  /// Distance (pixels) between the prediction on the picture and the
  /// flipped prediction on the mirrored picture (0 without mirror_average):
  /// large where the predictor is unsure.
  double spread_px = 0.0;
  /// Root-mean-square distance (pixels) of the individual predictions
  /// (direct, mirrored, shifted rectangles) from their mean.
  double scatter_px = 0.0;
  /// The same scatter in scan units (scatter_px over the picture's scale):
  /// the point's uncertainty in the picture plane. On typical scans of
  /// random ICT heads the points (jaw excepted) of the lowest quarter of it
  /// were 0.9 mm off on average, those of the highest quarter 1.7 mm
  /// (docs/detect.md); a fit can weight a point by
  /// (reference / max(reference, uncertainty))².
  double uncertainty = 0.0;
  /// No scan point under the landmark: its depth was interpolated across a
  /// closed gap of the picture (backproject_closed_gaps).
  bool interpolated = false;
  /// Views whose prediction backs the point (FaceLandmarkOptions::views)
  /// and the root-mean-square distance (scan units) of their positions
  /// from the combined one.
  int views = 0;
  double view_spread = 0.0;
  /// Fitting weight: the group's weight for a valid point, 0 otherwise.
  double weight = 0.0;
};

/// The camera of the picture (orthographic).
struct FaceCamera {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();  ///< scan point at the picture's centre
  Eigen::Vector3d right = Eigen::Vector3d::UnitX();  ///< image x (subject's left)
  Eigen::Vector3d up = Eigen::Vector3d::UnitY();     ///< image −y
  Eigen::Vector3d view = -Eigen::Vector3d::UnitZ();  ///< direction the camera looks (into the face)
  double pixels_per_unit = 1.0;
  int size = 0;
  /// Pixel (x right, y down) and depth along `view` of a scan point.
  Eigen::Vector3d project(const Eigen::Vector3d& p) const;
  /// Scan point at a pixel and depth.
  Eigen::Vector3d unproject(double x, double y, double depth) const;
};

struct FaceLandmarkResult {
  std::vector<FaceLandmark> landmarks;  ///< 68, in order
  /// The rendered picture with the rectangle and the points drawn (green:
  /// valid, red: no surface), for people to look at.
  viz::Image image;
  /// The picture the predictor saw (no drawing).
  viz::Image render;
  FaceCamera camera;
  /// Face rectangle used (pixels, x0 y0 x1 y1) and whether it came from
  /// dlib's face detector (false: projected generic landmarks).
  Eigen::Vector4d rectangle = Eigen::Vector4d::Zero();
  bool face_detected = false;
  int valid_count = 0;
  int splatted_points = 0;
  double splat_radius_px = 0.0;
  /// Seconds: model loading (0 when a loaded detector was reused),
  /// rendering, face detection, shape prediction, back-projection, total.
  /// (spacing_seconds: the neighbour search inside rendering.)
  double load_seconds = 0.0, spacing_seconds = 0.0, render_seconds = 0.0, detect_seconds = 0.0, predict_seconds = 0.0,
         backproject_seconds = 0.0, seconds = 0.0;
  std::vector<std::string> warnings;

  /// (name, position) of the valid landmarks with weight ≥ min_weight, the
  /// form FitOptions::landmarks takes.
  std::vector<std::pair<std::string, Eigen::Vector3d>> targets(double min_weight = 1e-12) const;
};

/// The loaded predictor and face detector, reusable over many scans (the
/// model file is 100 MB and takes about a second to read). Thread safety:
/// detect() may not be called concurrently on one object.
class FaceLandmarkDetector {
 public:
  /// Reads options.model_path (or the default). Throws IoError when the
  /// file is missing or is not a dlib shape predictor.
  explicit FaceLandmarkDetector(const FaceLandmarkOptions& options = {});
  ~FaceLandmarkDetector();
  FaceLandmarkDetector(FaceLandmarkDetector&&) noexcept;
  FaceLandmarkDetector& operator=(FaceLandmarkDetector&&) noexcept;

  /// Detects the landmarks on `scan`, given the generic head's pose on it
  /// (x_scan = generic_to_scan · [x_generic; 1]) and the generic head's 68
  /// landmarks (68×3, generic frame, multipie68 order).
  FaceLandmarkResult detect(const PointCloud& scan, const Eigen::Matrix4d& generic_to_scan,
                            const RowMatX3d& generic_landmarks68) const;

  const FaceLandmarkOptions& options() const;
  double load_seconds() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// One-shot: loads the model and detects.
FaceLandmarkResult detect_face_landmarks(const PointCloud& scan, const Eigen::Matrix4d& generic_to_scan,
                                         const RowMatX3d& generic_landmarks68, const FaceLandmarkOptions& options = {});

}  // namespace headforge::detect
