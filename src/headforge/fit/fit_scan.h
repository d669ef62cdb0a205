#pragma once
// The whole scan fit (seed 000 §4–5): initial alignment → local feature
// alignment → global fitting → displaced Modified Butterfly hierarchy with
// the scan as detail target, with the table of seed 000 §7 (mean and
// maximum distance from the scan points to the current surface after each
// stage, in scan units and in percent of the scan's bounding-box diagonal).
//
// The generic model comes in as plain data (FitModel), so that any mesh
// with the same kind of annotations can be fitted.
//
// Distances in the table are measured from the scan points kept by the
// clipping planes of stage 1 (placed in the scan), evenly subsampled to at
// most `metric_points`, to the current surface: the control mesh after
// stages 1–3, the finest level with details after the hierarchy.
//
// Throws InvalidInput for an unusable scan (see the stages) and
// ProcessingError when a stage breaks down.
#include <Eigen/Core>
#include <array>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "headforge/core/mesh.h"
#include "headforge/core/point_index.h"
#include "headforge/core/progress.h"
#include "headforge/fit/global_fit.h"
#include "headforge/fit/initial_alignment.h"
#include "headforge/fit/local_alignment.h"
#include "headforge/subdiv/hierarchy.h"
#include "headforge/viz/image.h"

namespace headforge::fit {

/// A named point on the control mesh (triangle and barycentrics of
/// F(face, 0..2)).
struct ModelLandmark {
  std::string name;
  int face = -1;
  Eigen::Vector3d bary = Eigen::Vector3d::Zero();
};

/// The generic model as the fit needs it (generic frame: +Y up, +Z face).
struct FitModel {
  TriMesh control;
  std::vector<ClipPlane> clip_planes;  ///< used by stage 1 (generic frame)
  std::vector<FeatureBox> boxes;       ///< stage 2
  std::vector<std::array<int, 2>> binding_edges;
  std::vector<int> constrained_vertices;
  /// Vertices whose edges get global fitting's constant stiff membrane
  /// (GlobalFitOptions::stiff_vertices: the closed eye caps).
  std::vector<int> stiff_vertices;
  /// Vertices around the openings of a template that has them (eyes, mouth;
  /// fit::vertices_near_openings): scan points far behind their faces are
  /// seen through the opening and not fitted (GlobalFitOptions::opening_vertices).
  /// Empty for the generic head asset, whose eyes and mouth are closed.
  std::vector<int> opening_vertices;
  std::vector<ModelLandmark> landmarks;
};

struct FitModel;

/// Landmarks found on a scan by a landmark source (see
/// FitOptions::landmark_source): named positions in scan coordinates and
/// their weights (empty: all 1; 0 leaves a landmark out).
struct FoundLandmarks {
  std::vector<std::pair<std::string, Eigen::Vector3d>> landmarks;
  std::vector<double> weights;
  /// Each one's share of global fitting's stiff-start factor
  /// (SurfaceTarget::anchor; empty: all 1).
  std::vector<double> anchors;
  /// Each one's SurfaceTarget::along (empty, or a zero row: held in 3-D; a
  /// direction: held along it only, and left out of the affine ICP).
  std::vector<Eigen::Vector3d> directions;
  std::vector<std::string> warnings;
};

/// Finds landmarks on the scan, given the generic → scan map of stage 1
/// (x_scan = T · [x_generic; 1]) and the model (fit/face_landmarks.h
/// adapts the facial landmark detector).
using LandmarkSource =
    std::function<FoundLandmarks(const PointCloud& scan, const Eigen::Matrix4d& generic_to_scan, const FitModel& model)>;

struct FitOptions {
  /// Stage options; the fit fills in the model's planes, boxes, binding
  /// edges, constrained vertices and the stage-1 transform.
  SilhouetteAlignOptions initial;
  LocalAlignOptions local;
  GlobalFitOptions global;
  bool local_fitting = true;
  /// Named target positions in scan coordinates (e.g. picked in MeshLab),
  /// matched by name to the model's landmarks; unknown names are reported
  /// as warnings. With at least 4 matched, stage 1 starts from the
  /// similarity transform through them instead of the silhouettes (then
  /// the affine ICP), and global fitting pulls each matched landmark to its
  /// target with weight `global.landmark_weight`.
  std::vector<std::pair<std::string, Eigen::Vector3d>> landmarks;
  /// Relative weight of each landmark (empty: all 1; else one per
  /// landmark, ≥ 0, 0 ignores it): scales its pull in the affine ICP and in
  /// global fitting, e.g. by the confidence of a detected landmark.
  std::vector<double> landmark_weights;
  /// Used when no landmarks are given: after the silhouettes and the
  /// affine ICP it finds landmarks on the scan, which then act as given
  /// ones (the affine ICP runs again with them; global fitting pulls them)
  /// with their weights times `found_landmark_weight`. Empty: none (the
  /// library does not load a detector by itself; `headforge fit` and
  /// `demo` pass fit/found_landmarks.h's facial landmark detector).
  LandmarkSource landmark_source;
  /// 0.02 (so ω × 0.02 = 0.2 per landmark) and a share of 0.1: measured on
  /// the detector's points (2–7 mm off) over typical scans of random ICT
  /// heads and the realistic scan (docs/fit.md); weight 1 and share 0.5,
  /// right for exact landmarks, pinned the fit to the detector's errors.
  double found_landmark_weight = 0.02;
  /// Their share of the second affine ICP's weight (0: no second ICP; the
  /// found landmarks then act in global fitting only).
  double found_landmark_affine_share = 0.1;
  /// Global fitting's stiff start weights the found landmarks by up to this
  /// factor more (GlobalFitOptions::stiff_landmark_factor, relaxed with κ,
  /// each landmark by its FoundLandmarks::anchors share; 1: off). 300 with
  /// the detector's nose and mouth (fit/found_landmarks.h): they place the
  /// face while the mesh still moves as a whole, which the closest points
  /// cannot (covered face on random heads 0–7 0.01–0.13 mm better or
  /// within 0.02 mm; docs/fit.md, "Tried against the slide").
  double found_landmark_stiff_factor = 300.0;
  /// The shape global fitting's smoothness, membrane and binding keep: 0 the
  /// mesh after local fitting, 1 the generic under the stage-1 map (the boxes'
  /// motion is then data, not shape), between: the blend. 0.5 measured
  /// (docs/fit.md, "The tangential release"): covered face over random ICT
  /// heads 0–7 1.766 → 1.725 mm without the release (0.3: 1.730, 0.7: 1.785).
  double generic_shape_share = 0.5;
  /// Affine ICP after the silhouettes (part of stage 1): iterations (0: off)
  /// and the share α of the point-to-point residual next to the
  /// point-to-plane one.
  int affine_icp_iterations = 20;
  double affine_icp_point_share = 0.1;
  /// With landmarks: their share of the affine ICP's total weight (the
  /// points have the rest), so the map keeps the features where the
  /// landmarks put them instead of sliding the face along the surface.
  double affine_icp_landmark_share = 0.5;
  /// A scan whose silhouettes still differ from the generic head's by more
  /// than this (XOR score of stage 1) is refused as not a head
  /// (InvalidInput) before the later stages run; 0 disables the test.
  /// Measured scores: heads 0.04–0.09 (CGAL mannequin 0.040, Lee
  /// Perry-Smith bust 0.055, CGAL head.off 0.087), the CGAL bunny 0.238.
  double max_silhouette_mismatch = 0.18;
  /// Hierarchy levels (seed 000 §5; 0 skips the hierarchy).
  int levels = 3;
  /// The control vertices carry a detail too (seed 000 displaces every
  /// vertex of a level to the data). Unset: on for mesh scans (scan_faces
  /// given: the offset is exact and without it every control vertex leaves
  /// a pit), off for point clouds, where one normal line's estimate from
  /// sparse points moved the surface away from the data (ICT simulation,
  /// 10,000 points: subdivision-stage mean 0.406 → 0.442 with, 0.408 without).
  std::optional<bool> control_details;
  /// Detail search: half-length along the normal as a fraction of the
  /// diagonal, cylinder radius as a multiple of the median point spacing.
  double detail_max_distance = 0.02;
  double detail_radius_spacings = 1.5;
  /// The hierarchy's detail filters (subdiv::HierarchyOptions::max_detail_edge_ratio,
  /// detail_spike_ratio and unfold_rounds).
  double detail_edge_ratio = 0.5;
  double detail_spike_ratio = 0.25;
  int detail_unfold_rounds = 4;
  /// Triangles over the scan's points when the scan is a mesh (e.g. read
  /// with io::read_geometry): the hierarchy's details then come from the
  /// surface itself (subdiv/surface_target.h: ray along each normal line)
  /// instead of being estimated from the points near the line. Empty for a
  /// point cloud.
  RowMatX3i scan_faces;
  /// Points used for the stage table.
  int metric_points = 100000;
  /// Isolated points of the stage table (see FitResult::isolated_points):
  /// the rule of stage 1's splats (8 neighbours, 12 × the median spacing).
  int isolation_neighbours = 8;
  double isolation_factor = 12.0;
  /// ... or that exceeds this multiple of the median spacing of their
  /// neighbours (stage 1's outlier_spacing_factor: a stray point near the
  /// surface, whose neighbours lie on the surface, much denser than it)
  /// and `isolation_local_floor` × the median spacing of all measured
  /// points (a point closer than that to the surface is no outlier worth
  /// the name: on the CGAL mannequin, a mesh whose vertex density changes
  /// abruptly, the local test alone flags 50 of its 12,977 vertices, all
  /// within 4.5 × the median spacing). 0 disables the local test.
  double isolation_local_factor = 3.0;
  double isolation_local_floor = 5.0;
  Reporter* reporter = nullptr;
};

/// One row of the stage table.
struct StageMetrics {
  std::string name;  ///< initial_alignment, local_fitting, global_fitting, subdivision
  double mean = 0.0, max = 0.0;                  ///< scan units
  double mean_percent = 0.0, max_percent = 0.0;  ///< of the scan's diagonal
  /// Mean and maximum over the points that are not isolated
  /// (FitResult::isolated_points says which rule), scan units and percent of
  /// the diagonal.
  double inlier_mean = 0.0, inlier_mean_percent = 0.0;
  double inlier_max = 0.0, inlier_max_percent = 0.0;
  double seconds = 0.0;
};

struct FitResult {
  TriMesh control;  ///< fitted control mesh (generic topology, scan coordinates)
  SilhouetteAlignResult initial;
  LocalAlignResult local;
  GlobalFitResult global;
  subdiv::HierarchyBuildResult hierarchy;  ///< empty when levels = 0
  std::vector<StageMetrics> stages;
  /// Fitted landmark positions (scan coordinates), in the model's order.
  std::vector<std::pair<std::string, Eigen::Vector3d>> landmarks;
  /// Relative weight of each landmark (empty: all 1; else one per
  /// landmark, ≥ 0, 0 ignores it): scales its pull in the affine ICP and in
  /// global fitting, e.g. by the confidence of a detected landmark.
  std::vector<double> landmark_weights;
  double diagonal = 0.0;
  int points = 0;          ///< scan points given
  int metric_points = 0;   ///< points the table is measured on
  /// Of those, the isolated points (outliers by the data alone, whatever
  /// the fit; the rule of stage 1's splats): the mean distance to their
  /// `isolation_neighbours` nearest scan points exceeds `isolation_factor` ×
  /// the median of that spacing, or `isolation_local_factor` × the median
  /// spacing of those neighbours and `isolation_local_floor` × the median
  /// (isolated_points()).
  /// The table's inlier mean and maximum leave them out; mean and max include
  /// them.
  int isolated_points = 0;
  /// The measured points as indices into the scan (metric_points of them)
  /// and, per measured point, whether it is isolated.
  std::vector<int> metric_indices;
  std::vector<char> metric_isolated;
  /// Landmarks the landmark source found and the fit used, and the time it
  /// took (part of the initial alignment's time).
  int found_landmarks = 0;
  double landmark_seconds = 0.0;
  double seconds = 0.0;
  std::vector<std::string> warnings;
};

FitResult fit_scan(const FitModel& model, const PointCloud& scan, const FitOptions& options = {});

/// The stage table's isolated points (FitResult::isolated_points), by the
/// data alone: for each row of `points` listed in `measured`, whether the
/// mean distance to its `neighbours` nearest points (its spacing) exceeds
/// `factor` × the median spacing m of the measured points, or both
/// `local_factor` × the median spacing of those neighbours and
/// `local_floor` × m (local_factor 0: no local test). `index` is a
/// PointIndex over `points`. Nothing is tested when neighbours ≤ 0 or
/// there are too few points.
std::vector<char> isolated_points(const RowMatX3d& points, const PointIndex& index, const std::vector<int>& measured,
                                  int neighbours, double factor, double local_factor, double local_floor);

/// The stage table as text (one row per stage).
std::string format_stage_table(const FitResult& result);

/// Front and side renders of the fitted surface (e.g. the finest level)
/// beside the scan's points, seen in the head's frame found by stage 1, and
/// the scan points coloured by their distance to the surface with a colour
/// bar (scale: the 95th percentile of the distances).
viz::Image fit_preview(const TriMesh& surface, const PointCloud& scan, const FitResult& result);

}  // namespace headforge::fit
