#pragma once
// Stage 1 of scan fitting (seed 000 §4.1): the affine transform (rotation,
// translation, non-uniform scale) that brings the generic head onto a scan
// by minimising the summed XOR difference of their silhouettes in the three
// axis-aligned orthographic views.
//
// Method
//  - The scan's silhouettes are point splats on a square grid framed around
//    the scan (SilhouetteGrid::around). A splat's radius is the local sample
//    spacing (mean distance to the k nearest neighbours) times
//    `splat_growth`, so splats grow where the points are sparse and the
//    silhouette stays closed; enclosed holes are filled. This replaces the
//    thesis's "repeat with a larger glPointSize until covered", which grows
//    every splat at once and fattens the outline everywhere. Isolated points
//    (spacing above `outlier_spacing_factor` × the median spacing of their
//    neighbours) are left out.
//  - The generic head is rasterised triangle by triangle on the CPU
//    (fit/silhouette.h) after the transform, clipped by the planes.
//  - Parameters: x_scan = c_s + t + R_k · R(ω) · diag(s₀ ∘ exp(σ)) · (x − c_g),
//    with c_g, c_s the centres of the (clipped) bounding boxes, s₀ the
//    ratio of their extents (the thesis's initialisation), R_k one of the
//    candidate orientations and R(ω) = exp([ω]×). The nine unknowns
//    (t, ω, σ) are optimised by NLopt's BOBYQA (Powell's derivative-free
//    trust-region method; PRAXIS, Brent's version of Powell's method, can be
//    chosen) on grids from coarse to fine, each level starting where the
//    previous one stopped.
//  - Clipping planes (neck, back of head) are given in the generic model's
//    frame and mapped into the scan frame by the current transform at the
//    start of every level; during a level they stay fixed in the scan frame
//    (as in the thesis), so both the scan and the generic model are cut by
//    the same world planes. Planes given in the scan frame stay where they are.
//  - Orientation: the thesis assumes the scan looks along the generic
//    model's axes. Here every one of the 24 axis-aligned rotations R_k is
//    initialised from the bounding boxes and scored on the coarsest grid;
//    the `orientation_prescreen` best are optimised there, the
//    `orientation_keep` best of those continue on the next grid, and the
//    best of those to the end. `up` / `forward` (scan-frame directions of the head's up and
//    facing directions) restrict the candidates (4 with one of them, 1 with
//    both) and need not be axis-aligned.
//
// Score: XOR pixels summed over the three views divided by the scan's
// silhouette pixels summed over the views (0 is a perfect match; resolution
// independent).
//
// Throws InvalidInput for a generic mesh without faces, a scan with fewer
// than `min_points` finite points (or any non-finite coordinate), a scan
// whose points all lie in a plane or on a line, degenerate up/forward
// vectors and invalid options.
#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "headforge/core/mesh.h"
#include "headforge/core/progress.h"
#include "headforge/fit/silhouette.h"
#include "headforge/viz/image.h"

namespace headforge::fit {

enum class SilhouetteOptimizer {
  Bobyqa,  ///< NLopt LN_BOBYQA (default: fewest evaluations in our tests)
  Praxis,  ///< NLopt LN_PRAXIS (Brent's principal-axis variant of Powell's method)
};

struct SilhouetteAlignOptions {
  /// Grid resolutions, coarse to fine (pixels per side of each view).
  std::vector<int> resolutions = {32, 64, 128, 192};
  /// Grid side as a multiple of the scan's largest bounding-box extent.
  double frame_margin = 1.4;
  /// At most this many scan points are splatted (an even subsample).
  int max_silhouette_points = 40000;
  /// Neighbours used for the local spacing of each point.
  int spacing_neighbours = 8;
  /// Splat radius = splat_growth × local spacing (world units). A disc as
  /// wide as the spacing on each boundary point fattens the outline by that
  /// much; 0.6 closes the interior (with the hole filling) and fattens less:
  /// on the CGAL mannequin and the Lee Perry-Smith scan the final XOR drops
  /// from 6.3% / 7.0% (1.0) to 4.2% / 5.1%.
  double splat_growth = 0.6;
  /// Points whose spacing exceeds this multiple of the median spacing of
  /// their neighbours are treated as outliers and not splatted.
  double outlier_spacing_factor = 3.0;
  /// Points whose spacing exceeds this multiple of the median spacing of
  /// all points are not splatted either (groups of stray points).
  double max_splat_factor = 12.0;
  /// Weight of pixels covered by the generic model but not by the scan,
  /// relative to pixels covered by the scan only (1: the thesis's plain
  /// XOR). Values below 1 trust the scan's silhouette less where it may
  /// have holes (hair, shadowed regions) than where it has points.
  double uncovered_weight = 1.0;
  /// Fill holes enclosed by the silhouettes of both the scan and the generic
  /// model (eye and mouth openings seen through a clipped head, gaps
  /// between splats).
  bool fill_holes = true;
  /// Clipping planes in the generic model's frame ((n, d): n·x + d ≥ 0
  /// keeps), typically the annotations' neck and back-of-head planes.
  std::vector<ClipPlane> clip_planes;
  /// Clipping planes fixed in the scan frame (e.g. from command-line flags).
  std::vector<ClipPlane> scan_clip_planes;
  /// Busts: initialise each candidate's boxes from the part of the scan
  /// above the neck found along its up direction (fit/neck_detection.h), so
  /// that shoulders do not inflate the generic head. Head-only scans are
  /// unaffected (no neck with shoulders below is found).
  bool detect_neck = true;
  /// Search the 24 axis-aligned orientations (ignored when up and forward
  /// are both given). When false, R_k is the identity (or from up/forward).
  bool auto_orientation = true;
  /// Also try every orientation turned by 45° about the generic up axis
  /// (48 candidates; with `up` given, 8 turns about it), so that a scan
  /// yawed by any angle starts within 22.5° of a candidate. Without them a
  /// 46° yaw of an ICT head ended 113° off.
  bool eighth_turns = true;
  /// Every orientation is also tried with a box initialisation that matches
  /// the tops of the boxes along the generic up axis with the mean
  /// horizontal scale (necks differ in length; the crown does not move).
  /// Whole-box matching alone sent ICT heads with their full neck yawed by
  /// 46° sideways; the anchored start alone made the Lee Perry-Smith scan
  /// (shoulders) end at 11.6% XOR instead of 5%.
  bool anchor_top = true;
  /// Scan-frame direction of the head's up / facing direction; restrict or
  /// fix the orientation.
  std::optional<Eigen::Vector3d> up;
  std::optional<Eigen::Vector3d> forward;
  /// The generic model's up and facing directions (headforge's frame).
  Eigen::Vector3d generic_up = Eigen::Vector3d::UnitY();
  Eigen::Vector3d generic_forward = Eigen::Vector3d::UnitZ();
  /// Orientation candidates optimised on the coarsest grid: the best by the
  /// score of their box initialisation (on the ICT tests the right one
  /// ranks first or second of 24 before any optimisation).
  int orientation_prescreen = 16;
  /// Orientation candidates kept after the coarsest grid.
  int orientation_keep = 3;
  /// Objective evaluations allowed per candidate and grid level.
  int max_evaluations_per_level = 300;
  /// Bounds of the unknowns: |t| ≤ translation_bound × scan diagonal per
  /// axis, |ω| ≤ rotation_bound (radians) per component, |σ| ≤ log_scale_bound.
  double translation_bound = 0.25;
  double rotation_bound = 0.6;
  double log_scale_bound = 0.7;
  /// Initial step of each unknown in pixels of the current grid (translation
  /// in pixels, rotation and scale as the motion of a point at the scan's
  /// half-extent in pixels).
  double initial_step_pixels = 2.0;
  /// Stop a level when the steps fall below this many pixels.
  double tolerance_pixels = 0.25;
  SilhouetteOptimizer optimizer = SilhouetteOptimizer::Bobyqa;
  /// Smallest number of scan points accepted.
  int min_points = 100;
  /// Receives progress (stage "initial alignment") and warnings; may be null.
  Reporter* reporter = nullptr;
};

/// One grid level of the winning candidate.
struct SilhouetteLevel {
  int resolution = 0;
  int evaluations = 0;
  double score_before = 0.0;
  double score_after = 0.0;
  double seconds = 0.0;
};

/// The coarse-grid result of one orientation candidate.
struct OrientationCandidate {
  int index = 0;                                        ///< into the candidate list
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  ///< R_k
  double initial_score = 0.0;                           ///< after the box initialisation
  double score = 0.0;                                   ///< after the coarse optimisation
};

struct SilhouetteAlignResult {
  /// Generic → scan: x_scan = transform · [x_generic; 1] (last row 0 0 0 1).
  Eigen::Matrix4d transform = Eigen::Matrix4d::Identity();
  /// transform = [rotation · diag(scale) | translation].
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d scale = Eigen::Vector3d::Ones();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  /// The axis-aligned (or up/forward) orientation that won, and its index
  /// among `candidates`.
  Eigen::Matrix3d orientation = Eigen::Matrix3d::Identity();
  int orientation_index = 0;
  /// Final XOR score at the finest grid, and the score of the box
  /// initialisation of the winner at that grid.
  double xor_score = 0.0;
  double initial_xor_score = 0.0;
  /// Total objective evaluations (all candidates, all levels).
  int evaluations = 0;
  std::vector<SilhouetteLevel> levels;
  std::vector<OrientationCandidate> candidates;
  /// The planes (scan frame) used at the finest level.
  std::vector<ClipPlane> final_scan_planes;
  /// Points splatted (after subsampling and outlier removal).
  int splatted_points = 0;
  /// Total time, and the parts spent preparing the scan (subsample,
  /// spacing) and on the coarsest grid (all orientation candidates).
  double seconds = 0.0;
  double prepare_seconds = 0.0;
  double orientation_seconds = 0.0;
  std::vector<std::string> warnings;
};

/// Aligns `generic` (a triangle mesh in its own frame) to `scan`.
SilhouetteAlignResult align_silhouettes(const TriMesh& generic, const PointCloud& scan,
                                        const SilhouetteAlignOptions& options = {});

/// The 24 rotations that map coordinate axes to signed coordinate axes;
/// index 0 is the identity.
std::vector<Eigen::Matrix3d> axis_aligned_rotations();

/// The scan's and the transformed generic's silhouettes on one grid, as one
/// picture of the three views side by side: grey where both cover a pixel,
/// red where only the scan does, blue where only the generic model does;
/// each view captioned, with the XOR score. Grid from the scan as in
/// align_silhouettes (same options: planes, splats).
viz::Image silhouette_overlay(const TriMesh& generic, const PointCloud& scan, const Eigen::Matrix4d& transform,
                              const SilhouetteAlignOptions& options, int resolution = 256,
                              const std::string& title = "");

}  // namespace headforge::fit
