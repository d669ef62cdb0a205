#pragma once
// Stage 3 of scan fitting (seed 000 §4.3): global fitting of all control
// vertices to the scan points by minimising
//
//   E = E_dist + λ E_smooth + μ E_binding + ν E_constraint
//
//   E_dist       = (#V / Σ w_p) Σ_p w_p |Π(p) − p|², Π(p) the projection of
//                  point p on the mesh (its closest point), written as the
//                  barycentric combination of its triangle's corners;
//                  normalised by the total weight times the vertex count, so
//                  that λ, μ, ν do not depend on the point density (the
//                  thesis notes that the raw sum grows with it);
//   E_smooth     = Σ_v |U(v)|², U the umbrella operator
//                  U(v) = v − (1/valence v) Σ_{u ∈ star(v)} u, applied to the
//                  positions (SmoothnessTerm::Umbrella, the thesis's term) or
//                  to the displacements from the start shape
//                  (SmoothnessTerm::UmbrellaOfDisplacement, the default: it
//                  keeps the generic shape where there is no data instead of
//                  flattening it, so holes neither shrink nor collapse);
//   E_binding    = Σ_{(i,j)} |v_i − v_j − (v̂_i − v̂_j)|² over the binding
//                  edges (mesh edges behind the ears, virtual edges between
//                  upper and lower lip vertices): each keeps its start vector
//                  (BindingTerm::EdgeVector); the thesis's |v_i − v_j|²
//                  (BindingTerm::Length) pulls the ends together;
//   E_constraint = Σ_{v ∈ C} |v − v₀|², v₀ the start position;
//   E_membrane   = κ Σ_{edges (i,j)} |(v_i − v_j) − (v̂_i − v̂_j)|² (off by
//                  default): the edges' change, with its own stiff-to-soft
//                  schedule (GlobalFitOptions::membrane).
//
// Each iteration fixes every point's projection (triangle and barycentric
// coordinates), which makes E quadratic in the vertex positions; its normal
// equations (one sparse SPD matrix, three right-hand sides) are solved by a
// sparse Cholesky factorisation (Eigen's SimplicialLDLT) or by conjugate
// gradients warm-started at the current positions. Iterations stop when
// the relative change of E falls below `tolerance`.
//
// A fixed projection holds its point's foot tangentially during the solve:
// the surface can slide along the scan only as far as the other terms pull
// it against every point's hold, a little per iteration, so the tangential
// placement the earlier stages gave it stays. The tangential release
// (`tangential_release_steps`) re-solves with each point's target moved to
// its foot on the new solution plus the point's offset along the face
// normal: the points then hold the surface along the normals only (the
// fixed point of the re-solves minimises the point-to-plane distance), and
// the landmarks and the smoothness decide where it lies along the scan.
// The re-solves reuse the iteration's factorisation.
//
// v̂ is the reference shape: the start positions, or `reference_shape`.
//
// Two terms go beyond the thesis (docs/fit.md has the measurements):
//
//   E_dist mixes the point-to-point residual with the point-to-plane one:
//                  (1 − β) |Π(p) − p|² + β |Π(p) − p̂|², p̂ = Π₀(p) + n n·(p − Π₀(p))
//                  where Π₀(p) is the projection at the start of the
//                  iteration and n its face normal: the point pulls the
//                  surface along the normal only and holds it tangentially
//                  where it is, so the mesh does not slide along the scan
//                  (β = `point_to_plane`);
//   E_sym        = γ (#V / Σ w_v) Σ_v w_v |v − t̂_v|², the mesh → scan term:
//                  t_v the mean of the vertex's nearest scan points (the same
//                  β mix towards the tangent plane), so data pulls both ways
//                  and concave features (nose wings, ear folds) are reached;
//                  matches are rejected when they lie off the vertex's
//                  tangent disc (holes: the nearest points are at the hole's
//                  border), when the matched point's own projection lies on
//                  a face turned away from the vertex normal (the other side
//                  of a lip or ear), and beyond the outlier cut-off;
//   E_landmark   = ω Σ_l |Σ_k b_lk v_{F(f_l,k)} − x_l|², landmarks given on
//                  the mesh (triangle, barycentrics) pulled to target
//                  positions x_l (user-picked or detected); a landmark
//                  with a direction a_l (SurfaceTarget::along) counts
//                  (a_l · (Σ_k b_lk v_{F(f_l,k)} − x_l))² only.
//
// Robustness: a point's weight is 1 up to the Huber scale τ and τ/d beyond
// (d its distance to the surface); points farther than the outlier cut-off
// get weight 0 and are not interpolated. The cut-off is
// max(outlier_min × diagonal, outlier_factor × the median distance), so it
// follows the fit as it converges. Points outside the clipping planes and
// points whose projection lies on the mesh boundary (data beyond the
// generic model's extent, e.g. shoulders below the neck) are not used, and
// neither are points far behind the faces around the template's openings
// (eyeballs and teeth seen through open eyes and mouths). The
// smoothness weight starts at `smoothness_initial` and halves every
// iteration down to `smoothness` (stiff first, so that the mesh moves as a
// whole before it follows details).
//
// Throws InvalidInput for a mesh without faces, non-finite positions, a scan
// with no finite points, binding edges or constrained vertices out of range,
// or negative weights.
#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "headforge/core/mesh.h"
#include "headforge/core/progress.h"
#include "headforge/fit/silhouette.h"

namespace headforge::fit {

enum class SmoothnessTerm {
  UmbrellaOfDisplacement,  ///< |U(v − v̂)|²: shape-preserving (default)
  Umbrella,                ///< |U(v)|²: the thesis's term (flattens where there is no data)
};

enum class BindingTerm {
  /// |(v_i − v_j) − (v̂_i − v̂_j)|²: each binding edge keeps its start
  /// vector (default). The thesis's |v_i − v_j|² pulls the ends together:
  /// on the generic head it folded the ears onto the head and tripled the
  /// correspondence error (docs/fit.md).
  EdgeVector,
  Length,  ///< |v_i − v_j|²: the thesis's term
};

enum class LinearSolver {
  Cholesky,           ///< SimplicialLDLT, refactorised every iteration (default)
  ConjugateGradient,  ///< Eigen's ConjugateGradient, diagonal preconditioner, warm start
};

/// A point of the mesh (triangle, barycentrics of F(face, 0..2)) and where
/// it should go (scan coordinates).
struct SurfaceTarget {
  int face = -1;
  Eigen::Vector3d bary = Eigen::Vector3d::Zero();
  Eigen::Vector3d target = Eigen::Vector3d::Zero();
  double weight = 1.0;  ///< relative (× landmark_weight)
  /// Its share of the stiff start's landmark factor (GlobalFitOptions::
  /// stiff_landmark_factor): 1 all of it, 0 none.
  double anchor = 1.0;
  /// Zero: the point is pulled to `target` (default). Otherwise the point
  /// is held along this direction only (any length; normalised): the term
  /// is (a·(q − target))², a the unit direction, and the point is free
  /// across it, e.g. a point of the face's outline in a frontal picture
  /// known only along the outline. Solved like the tangential release: each
  /// solve pulls the point to its current position moved along a onto the
  /// target's plane.
  Eigen::Vector3d along = Eigen::Vector3d::Zero();
};

struct GlobalFitOptions {
  /// λ at convergence and at the first iteration (halved per iteration).
  /// The stiff start (64, with the membrane's 16) was chosen on typical
  /// scans of random ICT heads and the realistic scan (docs/fit.md); the
  /// thesis-like 8 without the membrane left every region 0.1 mm worse.
  double smoothness = 0.5;
  double smoothness_initial = 64.0;
  SmoothnessTerm smoothness_term = SmoothnessTerm::UmbrellaOfDisplacement;
  /// κ at convergence and at the first iteration (halved per iteration
  /// like λ; below 1/64 of its start it takes its final value): weight of the membrane term on the displacement,
  /// E_membrane = Σ_{edges (i,j)} |(v_i − v_j) − (v̂_i − v̂_j)|², the change
  /// of every mesh edge from the start shape. Unlike the umbrella of the
  /// displacement, which is blind to any smooth (locally affine)
  /// displacement field, it charges a region for sliding relative to its
  /// neighbours, so a stiff start moves the mesh almost as a whole
  /// (the stiffness schedule of non-rigid ICP). 0, 0: off. Defaults 16 →
  /// 0.04 measured (docs/fit.md): a final 0.06–0.25 keeps the eyes off the
  /// eyeballs seen through the lids on the realistic scan but stops a
  /// random head's smaller nose from shrinking into place; with the
  /// tangential release 0.04 beats 0.02 on every scan set (random heads
  /// 0–7 1.490 → 1.482 mm, 8–15 1.629 → 1.604, realistic 0.79 → 0.73).
  double membrane = 0.04;
  double membrane_initial = 16.0;
  /// A constant membrane weight on the edges of `stiff_vertices` (e.g. the
  /// generic head's closed eye caps, which eyeball points seen through an
  /// open eye pull back; 0: off). 0.5 measured (docs/fit.md): realistic
  /// scan's eyes 1.92 → 1.25 mm, typical heads a little better too; 2 the same.
  std::vector<int> stiff_vertices;
  double stiff_membrane = 0.5;
  /// The landmarks anchor the stiff start: while κ is above its final
  /// value a landmark's weight is ω × (1 + (stiff_landmark_factor − 1) a s),
  /// a its SurfaceTarget::anchor and s = ((κ − κ_final) / (κ_initial −
  /// κ_final))^stiff_decay the share of the stiff start left (1 at the first
  /// iteration, 0 once κ is final; stiff_decay 1 halves it with κ, 0 holds
  /// it until κ is final). 1: off (the default here; fit_scan sets it for
  /// the landmarks it finds on the scan, FitOptions::found_landmark_stiff_factor).
  double stiff_landmark_factor = 1.0;
  double stiff_decay = 1.0;
  /// Vertices around the template's openings (eyes, mouth: FitModel::opening_vertices,
  /// fit::vertices_near_openings) and how far behind a face touching one of
  /// them a scan point may lie, as a multiple of the Huber scale τ (0: no
  /// limit). A point farther behind (against the face normal) is seen through
  /// the opening, an eyeball or the teeth that the template does not model,
  /// and is not used: on the ICT neutral skin such points, 3.5–6.2 mm behind
  /// the outer eye corner's faces at the start (its skin points 0.6–1.1 mm in
  /// front), pulled the corner 22 mm into the socket (docs/fit.md, "Against
  /// the peers"). Default 2 τ measured there.
  std::vector<int> opening_vertices;
  double behind_opening = 2.0;
  /// μ and ν.
  double binding = 1.0;
  double constraint = 10.0;
  BindingTerm binding_term = BindingTerm::EdgeVector;
  std::vector<std::array<int, 2>> binding_edges;
  std::vector<int> constrained_vertices;
  /// Points outside these planes (scan frame) are not fitted.
  std::vector<ClipPlane> scan_clip_planes;
  /// Huber scale τ as a fraction of the scan's bounding-box diagonal.
  double huber_scale = 0.002;
  /// Outlier cut-off: max(outlier_min × diagonal, outlier_factor × median distance).
  double outlier_min = 0.01;
  double outlier_factor = 5.0;
  /// β: share of the point-to-plane residual in E_dist (0: the thesis's
  /// point-to-point term).
  double point_to_plane = 0.0;
  /// γ: weight of the mesh → scan term (0: off), the number of nearest scan
  /// points averaged per vertex, the largest tangential offset of a match
  /// (a multiple of the vertex's mean edge length) and the largest angle
  /// between the vertex normal and the normal of the face the matched point
  /// projects to.
  double mesh_to_scan = 0.0;
  int mesh_to_scan_neighbours = 6;
  double mesh_to_scan_tangential = 0.5;
  double max_normal_angle_degrees = 60.0;
  /// Scan points whose normal (when the scan has normals) differs from the
  /// normal of the face they project to by more than max_normal_angle are
  /// not used either.
  bool use_scan_normals = true;
  /// Landmark constraints and their weight ω.
  std::vector<SurfaceTarget> landmarks;
  double landmark_weight = 10.0;
  /// Iterations and stopping tolerance (relative change of E). With the
  /// stiff start the correspondence keeps improving after the distance has
  /// settled: on typical scans of random ICT heads 5e-3 stopped after 17–19
  /// iterations, 1e-3 runs to the cap of 30 and gains 0.06–0.13 mm of
  /// covered-face error (docs/fit.md), about 0.1 s per iteration. With the
  /// tangential release the energy settles within two iterations of the
  /// weights reaching their final values while the surface still moves: on
  /// the CGAL mannequin the fit stopped after 10 iterations at 0.3009 mean
  /// distance, after at least 20 at 0.2794 (30: 0.2784); on random ICT
  /// heads the extra iterations change the covered face by ≤ 0.02 mm.
  int max_iterations = 30;
  int min_iterations = 20;
  double tolerance = 1e-3;
  /// At most this many points are fitted (an even subsample); the reported
  /// distances use the same points.
  int max_points = 100000;
  LinearSolver solver = LinearSolver::Cholesky;
  /// Conjugate gradient: relative residual and iteration cap.
  double cg_tolerance = 1e-6;
  int cg_max_iterations = 200;
  /// Tangential release: after each solve, this many re-solves (the same
  /// factorisation) with every point's target moved to its foot on the
  /// solution plus its normal offset. 0: the points hold their feet
  /// tangentially (each solve lets the surface slide only as far as the
  /// other terms pull it against the data); many: point-to-plane. 20
  /// measured (docs/fit.md, "The tangential release"): covered face over
  /// random ICT heads 0–7 1.725 → 1.514 mm, 50 steps 1.496 but the
  /// realistic scan 0.73 → 0.77.
  int tangential_release_steps = 20;
  /// The share of the held target kept in the released one (the fixed point
  /// then has a tangential spring of about this weight against the normal
  /// one's 1). The release replaces β's targets after the first solve.
  double tangential_hold = 0.0;
  /// The shape the smoothness, membrane and binding terms keep (#V×3, scan
  /// units; empty: the start positions).
  RowMatX3d reference_shape;
  Reporter* reporter = nullptr;
};

/// Distances from the (used, in-plane) scan points to the current surface.
struct FitDistances {
  double mean = 0.0;
  double max = 0.0;
  double rms = 0.0;
  int points = 0;
};

struct GlobalFitIteration {
  double energy = 0.0;  ///< E at the fixed projections, after the solve
  double e_dist = 0.0;
  double e_smooth = 0.0;
  double e_binding = 0.0;
  double e_constraint = 0.0;
  double e_mesh_to_scan = 0.0;
  double e_landmark = 0.0;
  double e_membrane = 0.0;
  int matched_vertices = 0;  ///< vertices with a mesh → scan match
  double smoothness = 0.0;  ///< λ used
  double membrane = 0.0;    ///< κ used
  /// Distances to the surface before this iteration's solve (all in-plane
  /// points; max includes the ones treated as outliers).
  FitDistances before;
  int weighted_points = 0;  ///< points with weight > 0
  int behind_openings = 0;  ///< points left out as seen through an opening (behind_opening)
  double cutoff = 0.0;      ///< outlier cut-off distance used
  double seconds = 0.0;
};

struct GlobalFitResult {
  RowMatX3d V;  ///< fitted positions (#V×3, scan units)
  std::vector<GlobalFitIteration> iterations;
  FitDistances initial;  ///< before the first iteration
  FitDistances final;    ///< after the last
  bool converged = false;
  double seconds = 0.0;
};

/// Fits the vertices of `mesh` (start positions, in scan coordinates) to the
/// scan's points. The faces never change.
GlobalFitResult fit_global(const TriMesh& mesh, const PointCloud& scan, const GlobalFitOptions& options = {});

/// Distances from the points kept by `planes` to the mesh (all of them).
FitDistances point_to_surface_distances(const TriMesh& mesh, const RowMatX3d& points,
                                        const std::vector<ClipPlane>& planes = {});

}  // namespace headforge::fit
