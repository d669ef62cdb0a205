#pragma once
// The displaced multiresolution hierarchy (seed 000 §5, seed 001 §3.4–3.5,
// §4.2): a control mesh M0 and one scalar detail per vertex introduced on
// each level, (M0, D1, …, DL) (seed 001 eq. 2). Going from level i to i+1:
//   W      = S_i V_i                         Modified Butterfly step (butterfly.h)
//   n_j    = limit normal at new vertex j from the tangent masks of the
//            subdivided mesh W (limit_frame.h), i.e. the frame determined by
//            S and V_i (seed 001: "F^{i+1}(j) self-determined by S and V^i")
//   V_{i+1,j} = W_j + d_j n_j               (seed 001 eq. 1 and 3)
// Vertices kept from level i are not moved. Optionally the control vertices
// carry details too (D0, seed 000 displaces every vertex of a level to the
// data): V_0 = M0 + d0 n0 with n0 the limit normals of M0.
//
// Details are measured against a DetailTarget: the signed distance along the
// normal line from the subdivided (undisplaced) vertex to the target surface,
// 0 where the target has no surface within reach, so the subdivision stays
// smooth there (seed 000 §5). Reconstruction applies the same details on a
// different control mesh of the same topology, in its own frames (seed 001
// §4.2, eq. 3).
#include <Eigen/Core>
#include <functional>
#include <memory>
#include <optional>
#include <vector>

#include "headforge/core/mesh.h"
#include "headforge/core/point_index.h"
#include "headforge/core/progress.h"
#include "headforge/subdiv/butterfly.h"
#include "headforge/subdiv/limit_frame.h"

namespace headforge::subdiv {

/// Where details come from. offset(p, n) is the signed t with p + t n on the
/// target surface (|n| = 1), or nullopt when there is none within the
/// target's search distance. Implementations must be safe to call
/// concurrently (the hierarchy queries in parallel).
class DetailTarget {
 public:
  virtual ~DetailTarget() = default;
  virtual std::optional<double> offset(const Eigen::Vector3d& p, const Eigen::Vector3d& n) const = 0;
};

/// Target (b): the zero set of an implicit function f (seed 001 §3.4, e.g.
/// Hoppe's signed distance). The offset is the root of g(t) = f(p + t n)
/// nearest to t = 0 within |t| ≤ max_distance: the interval is scanned
/// outward from 0 in `samples` steps per side for the first sign change
/// (both sides at each step; the nearer root wins), and the bracket is
/// refined by Brent's method. f must be continuous; NaN values count as "no
/// data". Roots of even multiplicity (tangential touching) are not found.
class ImplicitTarget : public DetailTarget {
 public:
  struct Options {
    double max_distance = 1.0;  ///< search half-length along the normal (> 0), units of the mesh
    int samples = 16;           ///< scan steps per side (≥ 1); a root pair closer than a step can be missed
    double tolerance = 1e-12;   ///< bracket width at which Brent stops, relative to max_distance
    int max_iterations = 100;   ///< Brent iterations
  };
  /// Throws InvalidInput for non-positive max_distance, samples < 1 or an empty function.
  ImplicitTarget(std::function<double(const Eigen::Vector3d&)> f, const Options& options);
  std::optional<double> offset(const Eigen::Vector3d& p, const Eigen::Vector3d& n) const override;

 private:
  std::function<double(const Eigen::Vector3d&)> f_;
  Options options_;
};

/// Target (a): an unstructured point cloud (seed 000 §5). The points within
/// `radius` of the normal line and within ±max_distance along it are taken
/// (a cylinder around the line); their signed positions t along the line are
/// sorted and split into layers wherever two consecutive values differ by
/// more than `layer_gap` (so a second surface behind the first, e.g. the
/// other side of an ear, is a separate layer). The layer holding the point
/// nearest to t = 0 is the surface. Fewer than `min_points` points in that
/// layer, or none in the cylinder, means no data (detail 0). Outliers further
/// than max_distance are never seen.
///
/// The offset from the layer (`estimate`):
///  - Median (default): the median t of the layer (seed 000), robust to
///    outliers and noise within the layer; but it rests on the few points of
///    the cylinder, and where the line meets the surface obliquely their t
///    values spread over ±radius·tan(angle) and the median scatters with them;
///  - Plane: a local plane fitted to the scan around the median's point x
///    (moving least squares of degree 1): the points within `plane_radius` of
///    x that lie near the layer (within layer_gap + 0.7 × their distance from
///    the line along it, i.e. surfaces tilted up to 35° against the normal
///    line), Gaussian-weighted by their distance from x, principal-component
///    plane, refitted once without the points further than 2.5 robust
///    standard deviations (1.4826 × the weighted median absolute residual)
///    from it; the offset is the line's intersection with that plane. It
///    averages many more points than the cylinder holds and models the tilt.
///    Falls back to the median when fewer than `plane_min_points` points
///    remain, the plane is degenerate or meets the line at more than 75° from
///    its normal, or the intersection lies outside the layer's range of t
///    grown by one radius.
///
/// The points are held in a bounding-volume hierarchy of their own (median
/// splits on the longest axis, leaves of at most 8 points stored together),
/// traversed along the cylinder: a query visits only the boxes the cylinder
/// crosses instead of every point within a sphere of radius max_distance.
class PointCloudTarget : public DetailTarget {
 public:
  enum class Estimate { Median, Plane };
  struct Options {
    double max_distance = 1.0;  ///< search half-length along the normal (> 0)
    double radius = 0.1;        ///< cylinder radius (> 0): about 1–2 sample spacings
    double layer_gap = 0.0;     ///< gap that separates layers; ≤ 0 means 2 × radius
    int min_points = 3;         ///< points required in the chosen layer (≥ 1)
    Estimate estimate = Estimate::Median;  ///< how the layer gives the offset (see above)
    double plane_radius = 0.0;  ///< Plane: neighbourhood radius; ≤ 0 means 3 × radius
    int plane_min_points = 8;   ///< Plane: fewer points in the neighbourhood means the median (≥ 3)
  };
  /// Builds the hierarchy over the cloud's points. Throws InvalidInput for an
  /// empty cloud, non-finite coordinates or invalid options.
  PointCloudTarget(const PointCloud& cloud, const Options& options);
  ~PointCloudTarget() override;
  PointCloudTarget(PointCloudTarget&&) noexcept;
  PointCloudTarget& operator=(PointCloudTarget&&) noexcept;
  std::optional<double> offset(const Eigen::Vector3d& p, const Eigen::Vector3d& n) const override;
  const Options& options() const { return options_; }

  /// The signed line parameters t of the points in the cylinder of the line
  /// p + t n (|n| = 1), ascending: the data offset() decides on.
  void line_points(const Eigen::Vector3d& p, const Eigen::Vector3d& n, std::vector<double>& t) const;

 private:
  struct Tree;
  std::unique_ptr<const Tree> tree_;
  Options options_;
};

/// The model: control mesh, scheme parameters and details. Plain data; the
/// file format is in hierarchy_io.h.
struct Hierarchy {
  RowMatX3d V0;   ///< #V0×3 control positions (undisplaced)
  RowMatX3i F0;   ///< #F0×3 control faces
  double tension = 0.0;
  std::vector<std::array<int, 2>> creases;
  Eigen::VectorXd d0;                    ///< #V0 level-0 details, or empty (no level-0 details)
  std::vector<Eigen::VectorXd> details;  ///< details[i]: #E_i details of the new vertices of level i+1

  int levels() const { return static_cast<int>(details.size()); }
  bool has_level0_details() const { return d0.size() > 0; }
};

/// Precomputed operators of the displaced hierarchy for one topology:
/// butterfly stencils per level, tangent masks of every level's new vertices
/// and (for level-0 details) of the control vertices. Shared by every
/// subject with that topology; evaluation is OpenMP-parallel.
class HierarchyEvaluator {
 public:
  /// Throws InvalidInput as ButterflySubdivider.
  HierarchyEvaluator(const RowMatX3i& F0, int num_vertices, int levels, const ButterflyOptions& options = {});

  int levels() const { return subdivider_.levels(); }
  const ButterflySubdivider& subdivider() const { return subdivider_; }
  /// Masks of the new vertices of level i+1 (rows nv_i .. nv_{i+1}-1),
  /// columns on level i+1.
  const TangentMasks& new_vertex_masks(int i) const { return masks_.at(i); }
  /// Masks of the control vertices (level 0).
  const TangentMasks& control_masks() const { return control_masks_; }

  /// All level positions V_0..V_L for control positions V0 and the details.
  /// d0 may be empty; details[i] must have #E_i entries (i < levels()), and
  /// fewer levels of details than prepared evaluate only that many levels.
  /// Throws InvalidInput for size mismatches.
  std::vector<RowMatX3d> evaluate(const RowMatX3d& V0, const Eigen::VectorXd& d0,
                                  const std::vector<Eigen::VectorXd>& details) const;

  /// Level 0 after its details: V0 + d0 n0(V0) (V0 itself when d0 is empty).
  RowMatX3d displaced_control(const RowMatX3d& V0, const Eigen::VectorXd& d0) const;

  /// One step: the subdivided positions W = S_i V_i (#V_{i+1}×3) and the
  /// unit normals of the new vertices (#E_i×3, zero where undefined).
  void subdivide_with_normals(int i, const RowMatX3d& Vi, RowMatX3d& W, RowMatX3d& normals) const;

 private:
  ButterflySubdivider subdivider_;
  std::vector<TangentMasks> masks_;
  TangentMasks control_masks_;
};

struct HierarchyOptions {
  int levels = 3;                                ///< number of refinement levels L (≥ 0)
  ButterflyOptions scheme;                       ///< tension and creases
  bool level0_details = false;                   ///< also displace the control vertices (seed 000)
  /// A new vertex's detail is rejected (set to 0, as where there is no data)
  /// when |d| exceeds this multiple of the length of the edge it splits.
  /// A normal offset longer than the local edge folds the surface: normal
  /// lines from a smooth level that does not yet follow a deep concavity
  /// (eye sockets, the gap between open lips, nostrils, ear folds) reach far
  /// surfaces, and neighbouring vertices land on different ones. Offsets of
  /// that size belong to coarser levels. 0 disables the test.
  double max_detail_edge_ratio = 0.5;
  /// A detail that differs from the median detail of its neighbours on the
  /// same level (the new vertices of the other edges of its two parent
  /// faces) by more than this multiple of its split edge's length is
  /// replaced by that median: a lone spike is a normal line that reached a
  /// different surface than its neighbours'. A detail measured where fewer
  /// than 2 of those neighbours have data (a stray point in a hole of the
  /// scan, which would raise a lone pyramid) counts as no data. 0 disables
  /// the filter.
  double detail_spike_ratio = 0.25;
  /// Rounds of unfolding: a face of the new level whose normal turns by
  /// more than 90° from the same face undisplaced is folded by its new
  /// vertices' details (normal lines of neighbours that reached different
  /// surfaces: lips against teeth, the two sides of an ear fold); those
  /// details are halved, and the test repeated, up to this many rounds, the
  /// last setting them to 0. 0 disables it.
  int unfold_rounds = 4;
  Reporter* reporter = nullptr;                  ///< progress per level, or null
};

/// Per-level statistics of a build (index 0: the control level).
struct LevelDetailStats {
  int vertices = 0;      ///< vertices that received a detail on this level
  int measured = 0;      ///< of which the target gave an offset
  int rejected = 0;      ///< offsets longer than max_detail_edge_ratio × the split edge (set to 0)
  int despiked = 0;      ///< details replaced by their neighbours' median (detail_spike_ratio)
  int isolated = 0;      ///< lone measurements amid no data, set to 0 (detail_spike_ratio)
  int unfolded = 0;      ///< details reduced because they folded the level (unfold_rounds)
  int folded_after = 0;  ///< faces of the level still turned over after the unfolding
  double mean_abs = 0.0; ///< mean |d| over the measured ones
  double max_abs = 0.0;  ///< max |d|
};

struct HierarchyBuildResult {
  Hierarchy hierarchy;
  std::vector<RowMatX3d> levels;       ///< V_0 .. V_L (V_0 displaced when level0_details)
  std::vector<LevelDetailStats> stats; ///< levels 0..L (level 0 empty unless level0_details)
  RowMatX3i faces;                     ///< faces of the finest level: {levels.back(), faces} is its mesh
};

/// Builds the hierarchy of a control mesh against a target (seed 001 §3.4;
/// seed 000 §5). Throws InvalidInput for unusable meshes or options.
HierarchyBuildResult build_hierarchy(const TriMesh& control, const DetailTarget& target,
                                     const HierarchyOptions& options = {});
/// The same with precomputed operators (must match control's topology).
HierarchyBuildResult build_hierarchy(const HierarchyEvaluator& evaluator, const TriMesh& control,
                                     const DetailTarget& target, const HierarchyOptions& options = {});

/// Reconstruction on another control mesh of the same topology (seed 001
/// §4.2, eq. 3): positions of levels 0..L. Throws InvalidInput when V0 does
/// not have the hierarchy's vertex count.
std::vector<RowMatX3d> reconstruct(const Hierarchy& h, const RowMatX3d& V0);

/// The mesh of level `level` (0..L) of the hierarchy on its own control mesh.
TriMesh hierarchy_level_mesh(const Hierarchy& h, int level);

}  // namespace headforge::subdiv
