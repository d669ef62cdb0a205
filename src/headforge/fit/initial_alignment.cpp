#include "headforge/fit/initial_alignment.h"
#include "headforge/fit/neck_detection.h"

#include <nlopt.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>
#include <unordered_map>

#include "headforge/core/errors.h"
#include "headforge/core/point_index.h"
#include "headforge/viz/colormap.h"
#include "headforge/viz/render.h"

namespace headforge::fit {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// ---- the scan, prepared once ----
struct PreparedScan {
  RowMatX3d points;        // splatted points (subsampled, outliers removed)
  Eigen::VectorXd radius;  // splat radius per point (world units)
  Aabb frame_box;          // box the grids are framed around
  double diagonal = 0.0;
};

PreparedScan prepare_scan(const PointCloud& scan, const SilhouetteAlignOptions& o) {
  const int n = scan.size();
  if (n < o.min_points)
    throw InvalidInput("the scan has " + std::to_string(n) + " points; initial alignment needs at least " +
                       std::to_string(o.min_points));
  if (!scan.P.allFinite()) throw InvalidInput("the scan has non-finite point coordinates");
  // Degenerate point sets: all in a plane or on a line.
  {
    const Eigen::RowVector3d mean = scan.P.colwise().mean();
    const Eigen::Matrix3d cov = (scan.P.rowwise() - mean).transpose() * (scan.P.rowwise() - mean) / n;
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
    const Eigen::Vector3d ev = es.eigenvalues().cwiseMax(0.0);
    if (!(ev[2] > 0.0) || std::sqrt(ev[0] / ev[2]) < 1e-3)
      throw InvalidInput("the scan's points all lie in a plane or on a line");
  }
  const int stride = std::max(1, (n + o.max_silhouette_points - 1) / std::max(1, o.max_silhouette_points));
  const int m = (n + stride - 1) / stride;
  RowMatX3d sub(m, 3);
  for (int i = 0; i < m; ++i) sub.row(i) = scan.P.row(static_cast<Eigen::Index>(i) * stride);
  PreparedScan ps;
  const int k = std::min(std::max(1, o.spacing_neighbours), m - 1);
  const PointIndex index(sub);
  const KnnResult knn = index.knn(sub, k + 1);
  Eigen::VectorXd spacing(m);
  for (int i = 0; i < m; ++i) {
    double s = 0.0;
    for (int j = 1; j < knn.indices.cols(); ++j) s += std::sqrt(knn.sq_distances(i, j));
    spacing[i] = s / std::max<Eigen::Index>(1, knn.indices.cols() - 1);
  }
  // Outliers: points much farther from their neighbours than their
  // neighbours are from theirs (a local test, so that regions sampled more
  // sparsely than the rest, like the shoulders of a scan decimated where it
  // is flat, are kept), and points far sparser than the median (groups of
  // stray points, which are each other's neighbours).
  std::vector<double> sorted(spacing.data(), spacing.data() + m);
  std::nth_element(sorted.begin(), sorted.begin() + m / 2, sorted.end());
  const double median = sorted[m / 2];
  std::vector<int> keep;
  keep.reserve(m);
  std::vector<double> local;
  for (int i = 0; i < m; ++i) {
    local.clear();
    for (int j = 1; j < knn.indices.cols(); ++j) local.push_back(spacing[knn.indices(i, j)]);
    double local_median = spacing[i];
    if (!local.empty()) {
      std::nth_element(local.begin(), local.begin() + local.size() / 2, local.end());
      local_median = local[local.size() / 2];
    }
    if (spacing[i] <= o.outlier_spacing_factor * local_median && spacing[i] <= o.max_splat_factor * median)
      keep.push_back(i);
  }
  ps.points.resize(static_cast<int>(keep.size()), 3);
  ps.radius.resize(static_cast<int>(keep.size()));
  for (size_t i = 0; i < keep.size(); ++i) {
    ps.points.row(static_cast<int>(i)) = sub.row(keep[i]);
    ps.radius[static_cast<int>(i)] = o.splat_growth * spacing[keep[i]];
  }
  ps.frame_box = bounding_box(ps.points);
  ps.diagonal = ps.frame_box.diagonal();
  return ps;
}

// ---- a candidate's parameterisation ----
struct Candidate {
  Eigen::Matrix3d Rk = Eigen::Matrix3d::Identity();
  Eigen::Vector3d s0 = Eigen::Vector3d::Ones();
  Eigen::Vector3d cg = Eigen::Vector3d::Zero();
  Eigen::Vector3d cs = Eigen::Vector3d::Zero();
  std::array<double, 9> x{};  // (t / L, ω, σ)
  double initial_score = 0.0;
  double score = 0.0;
  int index = 0;
  bool anchor_top = false;  ///< box initialisation from the top (see match_boxes_from_top)
};

Eigen::Matrix4d make_transform(const Candidate& c, const double* x, double L) {
  const Eigen::Vector3d t(x[0] * L, x[1] * L, x[2] * L);
  const Eigen::Vector3d w(x[3], x[4], x[5]);
  const double angle = w.norm();
  const Eigen::Matrix3d Rw =
      angle > 0.0 ? Eigen::AngleAxisd(angle, w / angle).toRotationMatrix() : Eigen::Matrix3d::Identity();
  const Eigen::Vector3d s(c.s0[0] * std::exp(x[6]), c.s0[1] * std::exp(x[7]), c.s0[2] * std::exp(x[8]));
  const Eigen::Matrix3d A = c.Rk * Rw * s.asDiagonal();
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = A;
  T.topRightCorner<3, 1>() = c.cs + t - A * c.cg;
  return T;
}

std::vector<ClipPlane> world_planes(const SilhouetteAlignOptions& o, const Eigen::Matrix4d& T) {
  std::vector<ClipPlane> planes = o.scan_clip_planes;
  for (const ClipPlane& p : o.clip_planes) planes.push_back(transform_plane(p, T));
  return planes;
}

Aabb kept_box(const RowMatX3d& P, const std::vector<ClipPlane>& planes) {
  Aabb box;
  for (int i = 0; i < P.rows(); ++i) {
    const Eigen::Vector3d x = P.row(i).transpose();
    if (kept_by_planes(planes, x)) box.extend(x);
  }
  return box;
}

// The thesis's initialisation: same box centre and size, for orientation Rk.
// The first round matches the whole boxes (both are heads); with clipping
// planes, the planes are then placed by that transform, both sides are
// clipped, and the boxes of the clipped parts are matched again (twice, so
// that the planes land where the refined transform puts them).
// Extent along each world axis of the generic vertices kept by the planes,
// rotated by R (exact, where |R| · box extent overestimates the box of a
// head turned by 45°).
Eigen::Vector3d rotated_extent(const RowMatX3d& V, const std::vector<ClipPlane>& planes, const Eigen::Matrix3d& R) {
  Aabb box;
  for (int i = 0; i < V.rows(); ++i) {
    const Eigen::Vector3d x = V.row(i).transpose();
    if (kept_by_planes(planes, x)) box.extend(R * x);
  }
  return box.empty() ? Eigen::Vector3d::Ones() : Eigen::Vector3d(box.extent());
}

void match_boxes(Candidate& c, const Aabb& gbox, const Aabb& sbox, const Eigen::Vector3d& generic_world_extent) {
  const Eigen::Vector3d es = sbox.extent().cwiseMax(1e-12 * sbox.diagonal());
  // Extent of the rotated generic model along each world axis, and the
  // per-world-axis ratio distributed back onto the generic axes.
  const Eigen::Matrix3d absR = c.Rk.cwiseAbs();
  const Eigen::Vector3d eg_world = generic_world_extent.cwiseMax(1e-12 * gbox.diagonal());
  const Eigen::Vector3d ratio = es.cwiseQuotient(eg_world);
  for (int j = 0; j < 3; ++j) c.s0[j] = absR.col(j).dot(ratio) / absR.col(j).sum();
  c.cg = gbox.center();
  c.cs = sbox.center();
  c.x.fill(0.0);
}

// The first box match: a scan's neck (or shoulders) can reach far below the
// generic model's, so along the generic up axis (`up`, a coordinate axis of
// the generic frame) the scale is the mean of the other two and the tops of
// the boxes coincide. On ICT heads with their full neck (a third longer than
// the generic head's) matching the whole boxes squashed the head and the
// orientation search picked a sideways head.
void match_boxes_from_top(Candidate& c, const Aabb& gbox, const Aabb& sbox, const Eigen::Vector3d& extent, int up) {
  match_boxes(c, gbox, sbox, extent);
  const int a = (up + 1) % 3, b = (up + 2) % 3;
  c.s0[up] = 0.5 * (c.s0[a] + c.s0[b]);
  // World direction of generic up under R_k (a signed coordinate axis for
  // the axis-aligned candidates; any direction for the others).
  const Eigen::Vector3d uw = c.Rk.col(up);
  double scan_top = -std::numeric_limits<double>::infinity();
  for (int corner = 0; corner < 8; ++corner) {
    Eigen::Vector3d p;
    for (int k = 0; k < 3; ++k) p[k] = (corner >> k & 1) ? sbox.max[k] : sbox.min[k];
    scan_top = std::max(scan_top, uw.dot(p));
  }
  const double generic_top = gbox.max[up] - c.cg[up];
  // Move the scan-side centre along uw so that the generic top lands on
  // the scan top: uw·cs = scan_top − s_up · generic_top.
  c.cs += (scan_top - c.s0[up] * generic_top - uw.dot(c.cs)) * uw;
}

void initialise_candidate(Candidate& c, const TriMesh& generic, const PreparedScan& scan,
                          const SilhouetteAlignOptions& o) {
  // A bust (head with shoulders): the first box match uses the part above
  // the neck found along this candidate's up direction.
  std::vector<ClipPlane> first_planes = o.scan_clip_planes;
  if (o.detect_neck) {
    const Eigen::Vector3d up = c.Rk * o.generic_up.normalized();
    if (const auto neck = find_neck_level(scan.points, up)) first_planes.push_back(ClipPlane(up.x(), up.y(), up.z(), -neck->height));
  }
  Aabb sbox = kept_box(scan.points, first_planes);
  if (sbox.empty()) sbox = kept_box(scan.points, o.scan_clip_planes);
  if (sbox.empty()) sbox = scan.frame_box;
  int up = 0;
  const Eigen::Vector3d gu = o.generic_up.normalized();
  gu.cwiseAbs().maxCoeff(&up);
  const Eigen::Vector3d full_extent = rotated_extent(generic.V, {}, c.Rk);
  if (c.anchor_top && std::abs(gu[up]) > 0.999 && gu[up] > 0.0)
    match_boxes_from_top(c, bounding_box(generic.V), sbox, full_extent, up);
  else
    match_boxes(c, bounding_box(generic.V), sbox, full_extent);
  if (o.clip_planes.empty()) return;
  Aabb gbox = kept_box(generic.V, o.clip_planes);
  if (gbox.empty()) return;
  const Eigen::Vector3d clipped_extent = rotated_extent(generic.V, o.clip_planes, c.Rk);
  for (int round = 0; round < 2; ++round) {
    const std::vector<ClipPlane> planes = world_planes(o, make_transform(c, c.x.data(), scan.diagonal));
    const Aabb clipped = kept_box(scan.points, planes);
    if (clipped.empty()) return;
    match_boxes(c, gbox, clipped, clipped_extent);
  }
}

// ---- vertex clustering for coarse grids ----
// Merges vertices into cubic cells of side `cell` (cluster position = mean);
// faces that collapse are dropped. The silhouette moves by at most about a
// cell diagonal, so with cells of a fraction of a pixel it is unchanged at
// that grid's resolution, while most of the tiny triangles disappear.
TriMesh cluster_vertices(const TriMesh& m, double cell) {
  const Aabb box = bounding_box(m.V);
  std::unordered_map<std::uint64_t, int> cluster_of_cell;
  cluster_of_cell.reserve(static_cast<size_t>(m.num_vertices()));
  std::vector<int> cluster(m.num_vertices());
  std::vector<Eigen::Vector3d> sum;
  std::vector<int> count;
  for (int v = 0; v < m.num_vertices(); ++v) {
    const Eigen::Vector3d q = (m.V.row(v).transpose() - box.min) / cell;
    const std::uint64_t key = (static_cast<std::uint64_t>(q[0]) & 0x1FFFFF) |
                              ((static_cast<std::uint64_t>(q[1]) & 0x1FFFFF) << 21) |
                              ((static_cast<std::uint64_t>(q[2]) & 0x1FFFFF) << 42);
    auto [it, inserted] = cluster_of_cell.emplace(key, static_cast<int>(sum.size()));
    if (inserted) {
      sum.emplace_back(Eigen::Vector3d::Zero());
      count.push_back(0);
    }
    cluster[v] = it->second;
    sum[it->second] += m.V.row(v).transpose();
    ++count[it->second];
  }
  TriMesh out;
  out.V.resize(static_cast<int>(sum.size()), 3);
  for (size_t c = 0; c < sum.size(); ++c) out.V.row(static_cast<int>(c)) = (sum[c] / count[c]).transpose();
  std::vector<Eigen::Vector3i> faces;
  faces.reserve(static_cast<size_t>(m.num_faces()));
  for (int f = 0; f < m.num_faces(); ++f) {
    const int a = cluster[m.F(f, 0)], b = cluster[m.F(f, 1)], c = cluster[m.F(f, 2)];
    if (a != b && b != c && a != c) faces.emplace_back(a, b, c);
  }
  out.F.resize(static_cast<int>(faces.size()), 3);
  for (size_t f = 0; f < faces.size(); ++f) out.F.row(static_cast<int>(f)) = faces[f].transpose();
  return out;
}

// ---- one level of optimisation ----
struct LevelContext {
  const TriMesh* mesh = nullptr;  // generic (possibly clustered)
  const Candidate* candidate = nullptr;
  SilhouetteGrid grid;
  std::vector<ClipPlane> planes_pix;
  Silhouettes scan_sil;
  double scan_total = 1.0;
  double L = 1.0;
  double uncovered_weight = 1.0;
  bool fill_holes = true;
  Silhouettes scratch;
  RowMatX3d Vpix;
  int evaluations = 0;
};

double evaluate(LevelContext& ctx, const double* x) {
  ++ctx.evaluations;
  const Eigen::Matrix4d T = make_transform(*ctx.candidate, x, ctx.L);
  const Eigen::Matrix3d A = T.topLeftCorner<3, 3>() / ctx.grid.pixel_size;
  const Eigen::RowVector3d b =
      ((T.topRightCorner<3, 1>() - ctx.grid.origin) / ctx.grid.pixel_size).transpose();
  ctx.Vpix.noalias() = ctx.mesh->V * A.transpose();
  ctx.Vpix.rowwise() += b;
  rasterize_mesh_pixels(ctx.Vpix, ctx.mesh->F, ctx.grid.resolution, ctx.planes_pix, ctx.scratch);
  if (ctx.fill_holes) fill_enclosed_holes(ctx.scratch);
  double diff = 0.0;
  for (int view = 0; view < 3; ++view) {
    const auto& a = ctx.scan_sil.mask[view];
    const auto& b = ctx.scratch.mask[view];
    int scan_only = 0, generic_only = 0;
    for (size_t k = 0; k < a.size(); ++k) {
      scan_only += a[k] & (b[k] ^ 1);
      generic_only += b[k] & (a[k] ^ 1);
    }
    diff += scan_only + ctx.uncovered_weight * generic_only;
  }
  return diff / ctx.scan_total;
}

double nlopt_objective(unsigned /*n*/, const double* x, double* /*grad*/, void* data) {
  return evaluate(*static_cast<LevelContext*>(data), x);
}

struct LevelOutcome {
  double before = 0.0;
  double after = 0.0;
  int evaluations = 0;
  double seconds = 0.0;
};

// Sets up the grid, planes and silhouettes of one level for candidate c at
// its current parameters.
void setup_level(LevelContext& ctx, const TriMesh& generic, std::vector<TriMesh>& clustered_cache, int level_index,
                 const Candidate& c, const PreparedScan& scan, const SilhouetteAlignOptions& o, int res) {
  ctx.candidate = &c;
  ctx.L = scan.diagonal;
  ctx.uncovered_weight = o.uncovered_weight;
  ctx.fill_holes = o.fill_holes;
  ctx.grid = SilhouetteGrid::around(scan.frame_box, res, o.frame_margin);
  const Eigen::Matrix4d T = make_transform(c, c.x.data(), scan.diagonal);
  const std::vector<ClipPlane> planes = world_planes(o, T);
  ctx.planes_pix.clear();
  for (const ClipPlane& p : planes) ctx.planes_pix.push_back(plane_in_pixels(p, ctx.grid));
  splat_points(scan.points, scan.radius, ctx.grid, planes, ctx.scan_sil);
  if (o.fill_holes) fill_enclosed_holes(ctx.scan_sil);
  ctx.scan_total = std::max(1, ctx.scan_sil.count(0) + ctx.scan_sil.count(1) + ctx.scan_sil.count(2));
  // Coarse grids use a clustered copy of the generic mesh (cells of half a
  // pixel in generic units); cached per level.
  if (clustered_cache[level_index].F.rows() == 0) {
    const double smax = T.topLeftCorner<3, 3>().colwise().norm().maxCoeff();
    const double cell = ctx.grid.pixel_size / (2.0 * smax);
    TriMesh simple = cluster_vertices(generic, cell);
    clustered_cache[level_index] =
        simple.num_faces() > 0 && simple.num_vertices() < 0.8 * generic.num_vertices() ? std::move(simple) : generic;
  }
  ctx.mesh = &clustered_cache[level_index];
  ctx.evaluations = 0;
}

LevelOutcome optimise_level(LevelContext& ctx, Candidate& c, const PreparedScan& scan, const SilhouetteAlignOptions& o) {
  const auto t0 = Clock::now();
  LevelOutcome out;
  const double h = ctx.grid.pixel_size;
  const double L = scan.diagonal;
  const double half_extent = 0.5 * scan.frame_box.extent().maxCoeff();
  const double step_t = o.initial_step_pixels * h / L;
  const double step_r = o.initial_step_pixels * h / half_extent;
  double steps[9], lb[9], ub[9], tol[9];
  for (int i = 0; i < 9; ++i) {
    const bool is_t = i < 3;
    const bool is_r = i >= 3 && i < 6;
    steps[i] = is_t ? step_t : step_r;
    tol[i] = steps[i] * o.tolerance_pixels / o.initial_step_pixels;
    const double bound = is_t ? o.translation_bound : (is_r ? o.rotation_bound : o.log_scale_bound);
    lb[i] = -bound;
    ub[i] = bound;
  }
  double x[9];
  for (int i = 0; i < 9; ++i) x[i] = std::clamp(c.x[i], lb[i], ub[i]);
  out.before = evaluate(ctx, x);
  nlopt_opt opt = nlopt_create(o.optimizer == SilhouetteOptimizer::Praxis ? NLOPT_LN_PRAXIS : NLOPT_LN_BOBYQA, 9);
  if (!opt) throw ProcessingError("could not create the NLopt optimiser");
  nlopt_set_min_objective(opt, nlopt_objective, &ctx);
  nlopt_set_lower_bounds(opt, lb);
  nlopt_set_upper_bounds(opt, ub);
  nlopt_set_initial_step(opt, steps);
  nlopt_set_xtol_abs(opt, tol);
  nlopt_set_maxeval(opt, std::max(20, o.max_evaluations_per_level));
  double fmin = out.before;
  const nlopt_result r = nlopt_optimize(opt, x, &fmin);
  nlopt_destroy(opt);
  // NLopt returns the best point it evaluated; a failure code (e.g. a
  // roundoff stop on the piecewise-constant objective) still leaves it valid.
  (void)r;
  if (std::isfinite(fmin) && fmin <= out.before) {
    for (int i = 0; i < 9; ++i) c.x[i] = x[i];
    out.after = fmin;
  } else {
    out.after = out.before;
  }
  out.evaluations = ctx.evaluations;
  out.seconds = seconds_since(t0);
  return out;
}

Eigen::Matrix3d frame_from(const Eigen::Vector3d& up, const Eigen::Vector3d& fwd) {
  Eigen::Matrix3d M;
  M.col(0) = up.normalized();
  M.col(1) = (fwd - fwd.dot(M.col(0)) * M.col(0)).normalized();
  M.col(2) = M.col(0).cross(M.col(1));
  return M;
}

std::vector<Eigen::Matrix3d> candidate_rotations(const SilhouetteAlignOptions& o) {
  auto check = [](const Eigen::Vector3d& v, const char* name) {
    if (!v.allFinite() || v.norm() < 1e-12) throw InvalidInput(std::string("the ") + name + " direction is zero or not finite");
  };
  check(o.generic_up, "generic up");
  check(o.generic_forward, "generic forward");
  if (o.up) check(*o.up, "up");
  if (o.forward) check(*o.forward, "forward");
  const Eigen::Vector3d gu = o.generic_up.normalized();
  const Eigen::Vector3d gf = o.generic_forward.normalized();
  if (std::abs(gu.dot(gf)) > 0.99) throw InvalidInput("the generic model's up and forward directions are parallel");
  if (o.up && o.forward) {
    if (std::abs(o.up->normalized().dot(o.forward->normalized())) > 0.99)
      throw InvalidInput("the up and forward directions are parallel");
    return {frame_from(*o.up, *o.forward) * frame_from(gu, gf).transpose()};
  }
  if (o.up || o.forward) {
    // Rotations taking the generic direction onto the given one, and the
    // four quarter turns about it.
    const Eigen::Vector3d target = (o.up ? *o.up : *o.forward).normalized();
    const Eigen::Vector3d source = o.up ? gu : gf;
    const Eigen::Vector3d other_source = o.up ? gf : gu;
    // A start direction perpendicular to the target: the coordinate axis
    // most perpendicular to it, made exactly perpendicular.
    int axis = 0;
    target.cwiseAbs().minCoeff(&axis);
    const Eigen::Vector3d perp = Eigen::Vector3d::Unit(axis);
    std::vector<Eigen::Matrix3d> out;
    const int turns = o.eighth_turns && o.up ? 8 : 4;
    for (int q = 0; q < turns; ++q) {
      const Eigen::Vector3d p = Eigen::AngleAxisd(q * 2 * M_PI / turns, target) * (perp - perp.dot(target) * target).normalized();
      out.push_back(frame_from(target, p) * frame_from(source, other_source).transpose());
    }
    return out;
  }
  if (!o.auto_orientation) return {Eigen::Matrix3d::Identity()};
  std::vector<Eigen::Matrix3d> out = axis_aligned_rotations();
  if (o.eighth_turns) {
    // Each orientation also turned by 45° about the generic up axis: a scan
    // yawed by 45° is as far as it gets from every axis-aligned one, beyond
    // the rotation bound of the optimisation.
    const Eigen::Matrix3d eighth = Eigen::AngleAxisd(M_PI / 4, gu).toRotationMatrix();
    const size_t n = out.size();
    for (size_t i = 0; i < n; ++i) out.push_back(out[i] * eighth);
  }
  return out;
}

void validate_options(const SilhouetteAlignOptions& o) {
  if (o.resolutions.empty()) throw InvalidInput("initial alignment needs at least one grid resolution");
  for (int r : o.resolutions)
    if (r < 8 || r > 4096) throw InvalidInput("silhouette resolutions must lie in [8, 4096]");
  if (!(o.frame_margin >= 1.0) || !std::isfinite(o.frame_margin)) throw InvalidInput("frame_margin must be ≥ 1");
  if (!(o.splat_growth >= 0.0)) throw InvalidInput("splat_growth must be ≥ 0");
  if (!(o.translation_bound > 0.0 && o.rotation_bound > 0.0 && o.log_scale_bound > 0.0))
    throw InvalidInput("the parameter bounds must be positive");
  if (!(o.initial_step_pixels > 0.0 && o.tolerance_pixels > 0.0))
    throw InvalidInput("initial_step_pixels and tolerance_pixels must be positive");
  for (const ClipPlane& p : o.clip_planes)
    if (!p.allFinite() || p.head<3>().norm() == 0.0) throw InvalidInput("a clipping plane has a zero or non-finite normal");
  for (const ClipPlane& p : o.scan_clip_planes)
    if (!p.allFinite() || p.head<3>().norm() == 0.0) throw InvalidInput("a clipping plane has a zero or non-finite normal");
}

void fill_result_transform(SilhouetteAlignResult& r, const Candidate& c, double L) {
  r.transform = make_transform(c, c.x.data(), L);
  const Eigen::Vector3d w(c.x[3], c.x[4], c.x[5]);
  const double angle = w.norm();
  const Eigen::Matrix3d Rw =
      angle > 0.0 ? Eigen::AngleAxisd(angle, w / angle).toRotationMatrix() : Eigen::Matrix3d::Identity();
  r.rotation = c.Rk * Rw;
  r.scale = Eigen::Vector3d(c.s0[0] * std::exp(c.x[6]), c.s0[1] * std::exp(c.x[7]), c.s0[2] * std::exp(c.x[8]));
  r.translation = r.transform.topRightCorner<3, 1>();
  r.orientation = c.Rk;
  r.orientation_index = c.index;
}

}  // namespace

std::vector<Eigen::Matrix3d> axis_aligned_rotations() {
  std::vector<Eigen::Matrix3d> out;
  out.push_back(Eigen::Matrix3d::Identity());
  int perm[3] = {0, 1, 2};
  do {
    for (int signs = 0; signs < 8; ++signs) {
      Eigen::Matrix3d R = Eigen::Matrix3d::Zero();
      for (int c = 0; c < 3; ++c) R(perm[c], c) = (signs >> c & 1) ? -1.0 : 1.0;
      if (R.determinant() < 0.0) continue;
      if (R.isIdentity()) continue;
      out.push_back(R);
    }
  } while (std::next_permutation(perm, perm + 3));
  return out;
}

SilhouetteAlignResult align_silhouettes(const TriMesh& generic, const PointCloud& scan,
                                        const SilhouetteAlignOptions& options) {
  const auto t_start = Clock::now();
  const SilhouetteAlignOptions& o = options;
  validate_options(o);
  if (generic.num_faces() == 0) throw InvalidInput("the generic model has no faces");
  validate_mesh(generic, "the generic model");
  const PreparedScan ps = prepare_scan(scan, o);
  SilhouetteAlignResult result;
  result.prepare_seconds = seconds_since(t_start);
  result.splatted_points = static_cast<int>(ps.points.rows());

  const std::vector<Eigen::Matrix3d> rotations = candidate_rotations(o);
  // Each rotation with the whole-box initialisation and, when asked, also
  // with the top-anchored one.
  const int inits = o.anchor_top ? 2 : 1;
  std::vector<Candidate> cands(rotations.size() * inits);
  for (size_t i = 0; i < cands.size(); ++i) {
    cands[i].Rk = rotations[i / inits];
    cands[i].anchor_top = inits == 2 && i % 2 == 1;
    cands[i].index = static_cast<int>(i);
    initialise_candidate(cands[i], generic, ps, o);
  }
  const std::vector<int>& res = o.resolutions;
  std::vector<TriMesh> clustered(res.size());
  LevelContext ctx;
  // Level 0 for every candidate.
  std::vector<SilhouetteLevel> winner_levels;
  std::vector<std::vector<SilhouetteLevel>> cand_levels(cands.size());
  // Every candidate's box initialisation is scored on the coarsest grid;
  // the best `orientation_prescreen` are optimised there.
  for (size_t i = 0; i < cands.size(); ++i) {
    setup_level(ctx, generic, clustered, 0, cands[i], ps, o, res[0]);
    cands[i].initial_score = cands[i].score = evaluate(ctx, cands[i].x.data());
    result.evaluations += 1;
  }
  std::vector<int> screened(cands.size());
  std::iota(screened.begin(), screened.end(), 0);
  std::stable_sort(screened.begin(), screened.end(),
                   [&](int a, int b) { return cands[a].initial_score < cands[b].initial_score; });
  screened.resize(std::min<size_t>(screened.size(), std::max(1, o.orientation_prescreen)));
  for (size_t k = 0; k < screened.size(); ++k) {
    const int i = screened[k];
    setup_level(ctx, generic, clustered, 0, cands[i], ps, o, res[0]);
    const LevelOutcome lo = optimise_level(ctx, cands[i], ps, o);
    cands[i].score = lo.after;
    cand_levels[i].push_back({res[0], lo.evaluations, lo.before, lo.after, lo.seconds});
    result.evaluations += lo.evaluations;
    report_progress(o.reporter, "initial alignment", 0.5 * (k + 1) / screened.size());
  }
  result.orientation_seconds = seconds_since(t_start) - result.prepare_seconds;
  for (const Candidate& c : cands) result.candidates.push_back({c.index, c.Rk, c.initial_score, c.score});
  // Keep the best few for the next level, then the best one.
  std::vector<int> order(cands.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return cands[a].score < cands[b].score; });
  std::vector<int> alive(order.begin(), order.begin() + std::min<size_t>(order.size(), std::max(1, o.orientation_keep)));
  for (size_t level = 1; level < res.size(); ++level) {
    for (int i : alive) {
      setup_level(ctx, generic, clustered, static_cast<int>(level), cands[i], ps, o, res[level]);
      const LevelOutcome lo = optimise_level(ctx, cands[i], ps, o);
      cands[i].score = lo.after;
      cand_levels[i].push_back({res[level], lo.evaluations, lo.before, lo.after, lo.seconds});
      result.evaluations += lo.evaluations;
    }
    std::stable_sort(alive.begin(), alive.end(), [&](int a, int b) { return cands[a].score < cands[b].score; });
    alive.resize(1);
    report_progress(o.reporter, "initial alignment", 0.5 + 0.5 * level / (res.size() - 1));
  }
  const Candidate& best = cands[alive[0]];
  fill_result_transform(result, best, ps.diagonal);
  result.levels = cand_levels[alive[0]];
  result.xor_score = best.score;
  {
    // The box initialisation of the winner, scored on the finest grid.
    Candidate init = best;
    initialise_candidate(init, generic, ps, o);
    setup_level(ctx, generic, clustered, static_cast<int>(res.size() - 1), init, ps, o, res.back());
    result.initial_xor_score = evaluate(ctx, init.x.data());
    result.evaluations += 1;
  }
  result.final_scan_planes = world_planes(o, result.transform);
  // Warnings: a poor final match, or a winner that needed extreme scales.
  if (result.xor_score > 0.25) {
    std::ostringstream w;
    w << "the silhouettes still differ by " << 100.0 * result.xor_score
      << "% after the initial alignment; the scan may not be a head or may be badly clipped";
    result.warnings.push_back(w.str());
  }
  for (const std::string& w : result.warnings) report_message(o.reporter, w, true);
  result.seconds = seconds_since(t_start);
  return result;
}

viz::Image silhouette_overlay(const TriMesh& generic, const PointCloud& scan, const Eigen::Matrix4d& transform,
                              const SilhouetteAlignOptions& options, int resolution, const std::string& title) {
  const PreparedScan ps = prepare_scan(scan, options);
  const SilhouetteGrid grid = SilhouetteGrid::around(ps.frame_box, resolution, options.frame_margin);
  const std::vector<ClipPlane> planes = world_planes(options, transform);
  Silhouettes s, g;
  splat_points(ps.points, ps.radius, grid, planes, s);
  if (options.fill_holes) fill_enclosed_holes(s);
  RowMatX3d V = (generic.V * transform.topLeftCorner<3, 3>().transpose()).rowwise() +
                transform.topRightCorner<3, 1>().transpose();
  rasterize_mesh(V, generic.F, grid, planes, g);
  if (options.fill_holes) fill_enclosed_holes(g);
  int diff = 0, total = 0;
  std::vector<viz::Image> panels;
  const char* names[3] = {"along x (right y, up z)", "along y (right x, up z)", "along z (right x, up y)"};
  for (int view = 0; view < 3; ++view) {
    viz::Image img(resolution, resolution, viz::kWhite);
    for (int j = 0; j < resolution; ++j)
      for (int i = 0; i < resolution; ++i) {
        const size_t k = static_cast<size_t>(j) * resolution + i;
        const bool a = s.mask[view][k], b = g.mask[view][k];
        viz::Rgb c = viz::kWhite;
        if (a && b) c = viz::Rgb{170, 170, 170};
        else if (a) c = viz::kRed;
        else if (b) c = viz::kBlue;
        img.set(i, resolution - 1 - j, c);
      }
    diff += xor_count(s, g, view);
    total += s.count(view);
    panels.push_back(viz::with_caption(img, names[view], 1));
  }
  std::ostringstream cap;
  if (!title.empty()) cap << title << "  ";
  cap << "XOR " << viz::format_number(100.0 * diff / std::max(1, total)) << "% (red: scan only, blue: generic only)";
  return viz::with_caption(viz::hstack(panels), cap.str(), 1);
}

}  // namespace headforge::fit
