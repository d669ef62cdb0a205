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
  Reporter* reporter = nullptr;
};

struct FeatureBoxResult {
  std::string name;
  Eigen::Matrix4d transform = Eigen::Matrix4d::Identity();  ///< A_b in scan coordinates
  int vertices = 0;
  int points = 0;
  double rms_before = 0.0;  ///< weighted RMS point-to-point distance, before and after
  double rms_after = 0.0;
  int iterations = 0;
  bool skipped = false;  ///< too few points in the box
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
  double seconds = 0.0;
};

/// `generic_V` (#V×3) are the undeformed generic positions that define box
/// membership; `mesh` holds the current positions (after stage 1, scan
/// units) and the faces.
LocalAlignResult align_features(const RowMatX3d& generic_V, const TriMesh& mesh, const PointCloud& scan,
                                const LocalAlignOptions& options);

}  // namespace headforge::fit
