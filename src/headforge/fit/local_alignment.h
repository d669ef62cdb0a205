#pragma once
// Stage 2 of scan fitting (seed 000 §4.2): adaptive local alignment of the
// feature regions (ears, nose, mouth) after the global affine alignment.
//
// For every feature box b (an oriented box in the generic model's frame)
// the mesh part G^b inside it (vertices whose generic position lies in the
// box, and the triangles made of them) gets its own affine map
// A_b(x) = c_b + M_b (x − c_b) + t_b (c_b the centroid of the part) that
// minimises
//
//   E_local = E_dist + k E_stretch
//   E_dist    = (1 / Σ w_p) Σ_{p ∈ P^b} w_p [ (n_p·(Π(p) − p))² + α |Π(p) − p|² ]
//               over the scan points inside the box (mapped by the stage-1
//               transform), Π the projection on the transformed part and n_p
//               the normal of the triangle it falls on: point-to-plane with
//               a share α (`point_share`) of point-to-point, as the affine
//               ICP of stage 1 (`point_to_plane` false: the thesis's
//               point-to-point |Π(p) − p|² alone);
//   E_stretch = (|G^b|_diag²) mean_e ((|M_b e| − r_e) / r_e)²  over the
//               part's edges, r_e the length before this stage: relative
//               stretch, expressed at the size of the part, so that k is
//               unit-free (the thesis's spring term Σ k(|e| − r_e)²).
//
// It is minimised by alternating projections (fixed triangle and
// barycentrics, so that Π(p) = A_b(q_p) is affine in the unknowns) and
// Gauss–Newton steps on the 12 affine parameters, with Huber weights and an
// outlier cut-off as in global fitting (fit/global_fit.h).
//
// Blending: vertices inside a box move by its map. Vertices outside every
// box move by
//   BlendMode::BoxBoundary (default): Σ_b exp(−δ_b(v)/c) · (A_b(y_b) − y_b),
//     y_b the point of box b nearest to v and δ_b = |v − y_b| (scan units):
//     equal to the box's own motion at its border, so there is no seam;
//   BlendMode::Landmarks (the thesis): Σ_{l} exp(−|v − l|/c) · (A_b(l) − l)
//     over the landmarks l of every box. Its motion just outside a box
//     differs from the box's map just inside (a seam), which
//     LocalAlignResult::seam reports.
// c = falloff × the scan's bounding-box diagonal (thesis: 1/30).
//
// Blend search (`search_blend`, default on): the stage is never above
// stage 1. Each box's fit minimises its own robust energy over its own
// points; its blend outside the box is an extrapolation that no data were
// fitted to, and on the mannequin scan the nose box's blend into the cheeks
// and eyes lifted the stage's mean distance above stage 1's (docs/fit.md).
// The displacement is taken from the family
//   D(v; t, s) = Σ_b t_b · D_b(v; s_b c),
// D_b box b's displacement with fall-off length s_b c (inside the box its
// map), measured by the mean distance of `measured_points` (the points of
// fit_scan's stage table) to the blended mesh. The thesis's blend (every
// t_b = s_b = 1) is kept when it is no worse than stage 1. Otherwise, while
// the stage is above stage 1, the box whose next step down the grid
// `falloff_factors` lowers the distance most takes that step (the box's own
// fit stays inside the box; only its reach shrinks); if the fall-offs run
// out, the motions t_b step down `motion_factors` the same way, and should
// no step help, every t_b is 0 (stage 1 itself). The thesis's blend is thus
// changed only as far as the stage's bar requires: choosing the fall-offs
// that minimise the distance instead (tried) takes most blends away
// (s_b = 0) and leaves the seams to global fitting, which then ends worse
// on the simulated ICT heads (docs/fit.md).
//
// Throws InvalidInput for mismatched vertex counts, empty boxes or
// non-orthonormal box axes, landmark indices out of range, a singular stage-1 transform.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "headforge/core/mesh.h"
#include "headforge/core/progress.h"

namespace headforge::fit {

/// A feature region of the generic model: the oriented box of points
/// center + axes · t with |t_k| ≤ half_extent(k), in the generic frame.
struct FeatureBox {
  std::string name;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();  ///< orthonormal columns
  Eigen::Vector3d half_extent = Eigen::Vector3d::Zero();
  std::vector<int> landmarks;  ///< vertex indices (blending landmarks)

  bool contains(const Eigen::Vector3d& x) const;
  /// The point of the box nearest to x.
  Eigen::Vector3d clamp(const Eigen::Vector3d& x) const;
};

enum class BlendMode { BoxBoundary, Landmarks };

struct LocalAlignOptions {
  std::vector<FeatureBox> boxes;
  /// Generic → scan transform of stage 1 (places the boxes in the scan).
  Eigen::Matrix4d generic_to_scan = Eigen::Matrix4d::Identity();
  /// k of E_stretch.
  double stretch_weight = 0.5;
  /// c = falloff × scan diagonal.
  double falloff = 1.0 / 30.0;
  BlendMode blend = BlendMode::BoxBoundary;
  /// Outer iterations (new projections) and Gauss–Newton steps per iteration.
  int max_iterations = 30;
  int gauss_newton_steps = 3;
  /// Stop when the parameters change by less than this (relative).
  double tolerance = 1e-4;
  /// Huber scale and outlier cut-off, fractions of the scan diagonal (see global fitting).
  double huber_scale = 0.002;
  double outlier_min = 0.01;
  double outlier_factor = 5.0;
  /// E_dist along the projections' face normals plus point_share × the
  /// point-to-point distance (true, default), or point-to-point alone (the
  /// thesis). Point-to-point with correspondences fixed per iteration
  /// slides a part along the scan only by a fraction of the remaining
  /// offset per iteration: on the Lee Perry-Smith scan, where stage 1
  /// leaves the ears a tenth of their height behind the scan's, the left
  /// ear box's weighted RMS went 0.068 → 0.044 scan units in 12 iterations
  /// and 0.029 only after 100; point-to-plane reaches 0.029 in 30
  /// (docs/fit.md).
  bool point_to_plane = true;
  double point_share = 0.1;
  /// At most this many scan points per box, evenly thinned (0: all). The
  /// 12 unknowns need far fewer than a dense scan puts into a box, and an
  /// iteration costs one projection per point (a 300,000-point scan puts
  /// tens of thousands into each box).
  int max_points = 5000;
  /// Fewer scan points than this in a box: the box keeps the identity map.
  int min_points = 30;
  /// Shorten blends (and, if need be, motions) until the stage is no worse
  /// than stage 1 (see "Blend search" above); false: the thesis's blend
  /// whatever it does to the stage.
  bool search_blend = true;
  /// The fall-off factors s_b a box steps through, in decreasing order
  /// (c_b = s_b c; 0: no blend, the vertices outside the boxes stay).
  std::vector<double> falloff_factors = {0.5, 0.25, 0.125, 0.0};
  /// The motion factors t_b a box steps through, in decreasing order, when
  /// the fall-offs alone leave the stage above stage 1 (0: the box's part
  /// stays where stage 1 put it).
  std::vector<double> motion_factors = {0.75, 0.5, 0.25, 0.0};
  /// The points the stage is judged on (scan units; fit_scan passes the
  /// stage table's points). Empty: the scan's finite points.
  RowMatX3d measured_points;
  Reporter* reporter = nullptr;
};

struct FeatureBoxResult {
  std::string name;
  /// A_b in scan coordinates (the part moves by I + t_b (A_b − I), t_b =
  /// motion_factor).
  Eigen::Matrix4d transform = Eigen::Matrix4d::Identity();
  int vertices = 0;
  int points = 0;
  double rms_before = 0.0;  ///< weighted RMS point-to-point distance, before and after
  double rms_after = 0.0;
  int iterations = 0;
  bool skipped = false;  ///< too few points in the box
  double falloff_factor = 1.0;  ///< s_b chosen by the blend search
  double motion_factor = 1.0;   ///< t_b chosen by the blend search
};

struct LocalAlignResult {
  RowMatX3d V;  ///< blended positions (#V×3, scan units)
  std::vector<FeatureBoxResult> boxes;
  /// The jump of the displacement across box borders (scan units): the
  /// maximum over mesh edges (i inside box b, j outside every box) of
  /// |d_j − d_i − (M_b − I)(x_j − x_i)|, the change of the displacement d
  /// along the edge beyond what the box's own map gives. A seamless blend
  /// gives about one edge length times the fall-off gradient (small); the
  /// thesis's landmark blend about the box's whole displacement.
  double seam = 0.0;
  /// Mean distance of the measured points to the mesh (scan units): at
  /// stage 1, with the thesis's blend, and with the blend chosen
  /// (≤ distance_before); 0 without the blend search.
  double distance_before = 0.0;
  double distance_full = 0.0;
  double distance_after = 0.0;
  int search_evaluations = 0;  ///< blends measured by the search
  double seconds = 0.0;
};

/// `generic_V` (#V×3) are the undeformed generic positions that define box
/// membership; `mesh` holds the current positions (after stage 1, scan
/// units) and the faces.
LocalAlignResult align_features(const RowMatX3d& generic_V, const TriMesh& mesh, const PointCloud& scan,
                                const LocalAlignOptions& options);

}  // namespace headforge::fit
