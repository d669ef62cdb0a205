#include "headforge/subdiv/hierarchy.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "headforge/core/errors.h"
#include "headforge/core/morton.h"

namespace headforge::subdiv {

namespace {

/// Brent's method on a bracket [a, b] with g(a), g(b) of opposite signs.
template <class G>
double brent_root(const G& g, double a, double b, double ga, double gb, double tol, int max_iterations) {
  double c = a, gc = ga, d = b - a, e = d;
  const double eps = std::numeric_limits<double>::epsilon();
  for (int it = 0; it < max_iterations; ++it) {
    if ((gb > 0.0) == (gc > 0.0)) {
      c = a, gc = ga;
      d = e = b - a;
    }
    if (std::abs(gc) < std::abs(gb)) {
      a = b, b = c, c = a;
      ga = gb, gb = gc, gc = ga;
    }
    const double tol1 = 2.0 * eps * std::abs(b) + 0.5 * tol;
    const double xm = 0.5 * (c - b);
    if (std::abs(xm) <= tol1 || gb == 0.0) return b;
    if (std::abs(e) >= tol1 && std::abs(ga) > std::abs(gb)) {
      // Inverse quadratic interpolation (secant when only two points).
      const double s = gb / ga;
      double p, q;
      if (a == c) {
        p = 2.0 * xm * s;
        q = 1.0 - s;
      } else {
        const double qq = ga / gc, r = gb / gc;
        p = s * (2.0 * xm * qq * (qq - r) - (b - a) * (r - 1.0));
        q = (qq - 1.0) * (r - 1.0) * (s - 1.0);
      }
      if (p > 0.0) q = -q;
      p = std::abs(p);
      if (2.0 * p < std::min(3.0 * xm * q - std::abs(tol1 * q), std::abs(e * q))) {
        e = d;
        d = p / q;
      } else {  // bisection
        d = xm;
        e = d;
      }
    } else {
      d = xm;
      e = d;
    }
    a = b, ga = gb;
    b += std::abs(d) > tol1 ? d : (xm > 0.0 ? tol1 : -tol1);
    gb = g(b);
    if (!std::isfinite(gb)) return std::numeric_limits<double>::quiet_NaN();
  }
  return b;
}

inline void displace_row(const double* w, double d, const double* n, double* out) {
  out[0] = w[0] + d * n[0];
  out[1] = w[1] + d * n[1];
  out[2] = w[2] + d * n[2];
}

void check_target_options(double max_distance) {
  if (!(max_distance > 0.0) || !std::isfinite(max_distance))
    throw InvalidInput("detail target: max_distance must be positive and finite");
}

}  // namespace

// ---------------------------------------------------------------- targets

ImplicitTarget::ImplicitTarget(std::function<double(const Eigen::Vector3d&)> f, const Options& options)
    : f_(std::move(f)), options_(options) {
  if (!f_) throw InvalidInput("implicit target: no function given");
  check_target_options(options.max_distance);
  if (options.samples < 1) throw InvalidInput("implicit target: samples must be ≥ 1");
  if (!(options.tolerance > 0.0)) throw InvalidInput("implicit target: tolerance must be positive");
}

std::optional<double> ImplicitTarget::offset(const Eigen::Vector3d& p, const Eigen::Vector3d& n) const {
  auto g = [&](double t) { return f_(p + t * n); };
  const double g0 = g(0.0);
  if (!std::isfinite(g0)) return std::nullopt;
  if (g0 == 0.0) return 0.0;
  const double step = options_.max_distance / options_.samples;
  const double tol = options_.tolerance * options_.max_distance;
  double gp_prev = g0, gn_prev = g0;
  bool pos_alive = true, neg_alive = true;
  for (int k = 1; k <= options_.samples && (pos_alive || neg_alive); ++k) {
    const double t = k * step;
    std::optional<double> rp, rn;
    if (pos_alive) {
      const double gp = g(t);
      if (!std::isfinite(gp)) {
        pos_alive = false;
      } else if (gp == 0.0) {
        rp = t;
      } else if ((gp > 0.0) != (gp_prev > 0.0)) {
        const double r = brent_root(g, t - step, t, gp_prev, gp, tol, options_.max_iterations);
        if (std::isfinite(r)) rp = r;
      }
      gp_prev = gp;
    }
    if (neg_alive) {
      const double gn = g(-t);
      if (!std::isfinite(gn)) {
        neg_alive = false;
      } else if (gn == 0.0) {
        rn = -t;
      } else if ((gn > 0.0) != (gn_prev > 0.0)) {
        const double r = brent_root(g, -t + step, -t, gn_prev, gn, tol, options_.max_iterations);
        if (std::isfinite(r)) rn = r;
      }
      gn_prev = gn;
    }
    if (rp && rn) return std::abs(*rp) <= std::abs(*rn) ? *rp : *rn;
    if (rp) return rp;
    if (rn) return rn;
  }
  return std::nullopt;
}

// ---------------------------------------------------------------- evaluator

HierarchyEvaluator::HierarchyEvaluator(const RowMatX3i& F0, int num_vertices, int levels,
                                       const ButterflyOptions& options)
    : subdivider_(F0, num_vertices, levels, options) {
  const RegularMask reg = regular_tangent_mask(options.tension);
  masks_.resize(levels);
  for (int i = 0; i < levels; ++i)
    masks_[i] = limit_tangent_masks(subdivider_.topology(i + 1), reg, options.tension, subdivider_.num_vertices(i),
                                    subdivider_.num_vertices(i + 1));
  control_masks_ = limit_tangent_masks(subdivider_.topology(0), reg, options.tension);
}

RowMatX3d HierarchyEvaluator::displaced_control(const RowMatX3d& V0, const Eigen::VectorXd& d0) const {
  const int nv = subdivider_.num_vertices(0);
  if (V0.rows() != nv)
    throw InvalidInput("hierarchy: expected " + std::to_string(nv) + " control positions, got " +
                       std::to_string(V0.rows()));
  if (d0.size() == 0) return V0;
  if (d0.size() != nv)
    throw InvalidInput("hierarchy: expected " + std::to_string(nv) + " level-0 details, got " +
                       std::to_string(d0.size()));
  RowMatX3d out(nv, 3);
#pragma omp parallel for schedule(static) if (nv > 20000)
  for (int v = 0; v < nv; ++v) {
    const Eigen::Vector3d n = mask_normal(control_masks_, v, V0.data());
    displace_row(V0.data() + 3 * static_cast<size_t>(v), d0(v), n.data(), out.data() + 3 * static_cast<size_t>(v));
  }
  return out;
}

void HierarchyEvaluator::subdivide_with_normals(int i, const RowMatX3d& Vi, RowMatX3d& W, RowMatX3d& normals) const {
  subdivider_.step(i, Vi, W);
  const TangentMasks& m = masks_.at(i);
  const int rows = m.rows();
  normals.resize(rows, 3);
#pragma omp parallel for schedule(static) if (rows > 20000)
  for (int r = 0; r < rows; ++r) normals.row(r) = mask_normal(m, r, W.data()).transpose();
}

std::vector<RowMatX3d> HierarchyEvaluator::evaluate(const RowMatX3d& V0, const Eigen::VectorXd& d0,
                                                    const std::vector<Eigen::VectorXd>& details) const {
  if (static_cast<int>(details.size()) > levels())
    throw InvalidInput("hierarchy: " + std::to_string(details.size()) + " detail levels but only " +
                       std::to_string(levels()) + " prepared");
  std::vector<RowMatX3d> out;
  out.reserve(details.size() + 1);
  out.push_back(displaced_control(V0, d0));
  RowMatX3d W, N;
  for (size_t i = 0; i < details.size(); ++i) {
    const int nv = subdivider_.num_vertices(static_cast<int>(i));
    const int ne = subdivider_.topology(static_cast<int>(i)).num_edges();
    if (details[i].size() != ne)
      throw InvalidInput("hierarchy: level " + std::to_string(i + 1) + " needs " + std::to_string(ne) +
                         " details, got " + std::to_string(details[i].size()));
    subdivide_with_normals(static_cast<int>(i), out.back(), W, N);
    RowMatX3d next = W;
    const Eigen::VectorXd& d = details[i];
#pragma omp parallel for schedule(static) if (ne > 20000)
    for (int r = 0; r < ne; ++r)
      displace_row(W.data() + 3 * static_cast<size_t>(nv + r), d(r), N.data() + 3 * static_cast<size_t>(r),
                   next.data() + 3 * static_cast<size_t>(nv + r));
    out.push_back(std::move(next));
  }
  return out;
}

// ---------------------------------------------------------------- build

namespace {

// The new vertices of level i+1 that share a face with edge e's new vertex
// come from the other edges of e's (one or two) faces at level i.
int remove_detail_spikes(const LevelTopology& t, const RowMatX3d& Vi, double ratio, Eigen::VectorXd& d,
                         std::vector<char>& ok, int* isolated) {
  const int ne = t.num_edges();
  std::vector<std::array<int, 4>> nb(static_cast<size_t>(ne));
  std::vector<int> count(static_cast<size_t>(ne), 0);
  for (int f = 0; f < t.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int e = t.halfedge_edge[3 * f + k];
      for (int j = 1; j < 3; ++j)
        if (count[e] < 4) nb[e][count[e]++] = t.halfedge_edge[3 * f + (k + j) % 3];
    }
  const Eigen::VectorXd measured = d;
  const std::vector<char> was_ok = ok;
  int replaced = 0;
  std::array<double, 4> v{};
  for (int e = 0; e < ne; ++e) {
    if (!was_ok[e]) continue;
    int m = 0;
    for (int j = 0; j < count[e]; ++j)
      if (was_ok[nb[e][j]]) v[m++] = measured(nb[e][j]);
    if (m < 2 && count[e] >= 3) {
      // A lone measurement amid vertices without data (a stray point in a
      // hole of the scan): no data either.
      d(e) = 0.0;
      ok[e] = 0;
      ++*isolated;
      continue;
    }
    if (m < 3) continue;
    for (int a = 1; a < m; ++a)  // insertion sort of at most 4 values
      for (int b = a; b > 0 && v[b - 1] > v[b]; --b) std::swap(v[b - 1], v[b]);
    const double median = m % 2 ? v[m / 2] : 0.5 * (v[m / 2 - 1] + v[m / 2]);
    const double len = (Vi.row(t.edges[e][0]) - Vi.row(t.edges[e][1])).norm();
    if (std::abs(measured(e) - median) > ratio * len) {
      d(e) = median;
      ++replaced;
    }
  }
  return replaced;
}

/// Halves the details of the new vertices (rows ≥ nv of `next`) of every
/// face F whose normal on `next` points against its normal on W, displaces
/// them again, and repeats; the last round sets them to 0. Returns the
/// number of details changed; `folded_after` the faces still folded (zeroing
/// a detail can fold a neighbouring face).
int unfold_details(const RowMatX3i& F, int nv, const RowMatX3d& W, const RowMatX3d& N, int rounds, Eigen::VectorXd& d,
                   RowMatX3d& next, int& folded_after) {
  const int nf = static_cast<int>(F.rows());
  auto normal = [&](const RowMatX3d& V, int f) {
    const Eigen::RowVector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    return Eigen::RowVector3d((b - a).cross(c - a));
  };
  RowMatX3d undisplaced(nf, 3);  // the faces' normals on W, which the rounds do not change
  for (int f = 0; f < nf; ++f) undisplaced.row(f) = normal(W, f);
  std::vector<char> changed(static_cast<size_t>(d.size()), 0);
  std::vector<char> mark(static_cast<size_t>(d.size()), 0);
  for (int round = 0;; ++round) {
    std::fill(mark.begin(), mark.end(), 0);
    int folded = 0;
    bool any = false;
    for (int f = 0; f < nf; ++f) {
      if (undisplaced.row(f).dot(normal(next, f)) >= 0.0) continue;
      ++folded;
      for (int k = 0; k < 3; ++k) {
        const int r = F(f, k) - nv;
        if (r >= 0 && d(r) != 0.0) {
          mark[static_cast<size_t>(r)] = 1;
          any = true;
        }
      }
    }
    if (round == rounds || !any) {
      folded_after = folded;
      break;
    }
    const bool last = round + 1 == rounds;
    for (Eigen::Index r = 0; r < d.size(); ++r) {
      if (!mark[static_cast<size_t>(r)]) continue;
      d(r) = last ? 0.0 : 0.5 * d(r);
      changed[static_cast<size_t>(r)] = 1;
      displace_row(W.data() + 3 * static_cast<size_t>(nv + r), d(r), N.data() + 3 * static_cast<size_t>(r),
                   next.data() + 3 * static_cast<size_t>(nv + r));
    }
  }
  return static_cast<int>(std::count(changed.begin(), changed.end(), 1));
}

}  // namespace

HierarchyBuildResult build_hierarchy(const HierarchyEvaluator& ev, const TriMesh& control, const DetailTarget& target,
                                     const HierarchyOptions& options) {
  if (options.levels < 0 || options.levels > ev.levels())
    throw InvalidInput("hierarchy: " + std::to_string(options.levels) + " levels requested, " +
                       std::to_string(ev.levels()) + " prepared");
  const LevelTopology& t0 = ev.subdivider().topology(0);
  if (control.num_vertices() != t0.num_vertices || control.F.rows() != t0.F.rows() || control.F != t0.F)
    throw InvalidInput("hierarchy: the control mesh does not have the prepared topology");
  validate_mesh(control, "control mesh");
  if (!(options.max_detail_edge_ratio >= 0.0) || !std::isfinite(options.max_detail_edge_ratio))
    throw InvalidInput("hierarchy: max_detail_edge_ratio must be a finite number ≥ 0");
  if (!(options.detail_spike_ratio >= 0.0) || !std::isfinite(options.detail_spike_ratio))
    throw InvalidInput("hierarchy: detail_spike_ratio must be a finite number ≥ 0");
  if (options.unfold_rounds < 0) throw InvalidInput("hierarchy: unfold_rounds must not be negative");

  HierarchyBuildResult res;
  Hierarchy& h = res.hierarchy;
  h.V0 = control.V;
  h.F0 = control.F;
  h.tension = ev.subdivider().tension();
  h.creases = options.scheme.creases;
  res.stats.resize(options.levels + 1);

  auto measure = [&](const double* p, const double* n, double& d) {
    const Eigen::Vector3d nn(n[0], n[1], n[2]);
    d = 0.0;
    if (nn.squaredNorm() == 0.0) return false;
    const std::optional<double> o = target.offset(Eigen::Vector3d(p[0], p[1], p[2]), nn);
    if (!o || !std::isfinite(*o)) return false;
    d = *o;
    return true;
  };
  auto summarize = [](const Eigen::VectorXd& d, const std::vector<char>& ok, LevelDetailStats& s) {
    s.vertices = static_cast<int>(d.size());
    double sum = 0.0;
    for (Eigen::Index k = 0; k < d.size(); ++k)
      if (ok[k]) {
        ++s.measured;
        sum += std::abs(d(k));
        s.max_abs = std::max(s.max_abs, std::abs(d(k)));
      }
    s.mean_abs = s.measured ? sum / s.measured : 0.0;
  };

  const int nv0 = control.num_vertices();
  if (options.level0_details) {
    h.d0.setZero(nv0);
    std::vector<char> ok(nv0, 0);
#pragma omp parallel for schedule(dynamic, 256)
    for (int v = 0; v < nv0; ++v) {
      const Eigen::Vector3d n = mask_normal(ev.control_masks(), v, control.V.data());
      ok[v] = measure(control.V.data() + 3 * static_cast<size_t>(v), n.data(), h.d0(v));
    }
    summarize(h.d0, ok, res.stats[0]);
  }
  res.levels.push_back(ev.displaced_control(control.V, h.d0));
  report_progress(options.reporter, "hierarchy", 0.0);

  RowMatX3d W, N;
  for (int i = 0; i < options.levels; ++i) {
    const int nv = ev.subdivider().num_vertices(i);
    const int ne = ev.subdivider().topology(i).num_edges();
    ev.subdivide_with_normals(i, res.levels.back(), W, N);
    Eigen::VectorXd d = Eigen::VectorXd::Zero(ne);
    std::vector<char> ok(ne, 0);
    // Queries in Morton order of the new vertices: consecutive queries touch
    // the same parts of the target's spatial index.
    const std::vector<int> order = ne > 4096 ? morton_order(W.bottomRows(ne)) : std::vector<int>{};
#pragma omp parallel for schedule(dynamic, 256)
    for (int j = 0; j < ne; ++j) {
      const int r = order.empty() ? j : order[static_cast<size_t>(j)];
      ok[r] = measure(W.data() + 3 * static_cast<size_t>(nv + r), N.data() + 3 * static_cast<size_t>(r), d(r));
    }
    if (options.max_detail_edge_ratio > 0.0) {
      const auto& edges = ev.subdivider().topology(i).edges;
      const RowMatX3d& Vi = res.levels.back();
      int rejected = 0;
      for (int r = 0; r < ne; ++r) {
        if (!ok[r]) continue;
        const double len = (Vi.row(edges[r][0]) - Vi.row(edges[r][1])).norm();
        if (std::abs(d(r)) > options.max_detail_edge_ratio * len) {
          d(r) = 0.0;
          ok[r] = 0;
          ++rejected;
        }
      }
      res.stats[i + 1].rejected = rejected;
    }
    if (options.detail_spike_ratio > 0.0) res.stats[i + 1].despiked = remove_detail_spikes(
        ev.subdivider().topology(i), res.levels.back(), options.detail_spike_ratio, d, ok, &res.stats[i + 1].isolated);
    RowMatX3d next = W;
#pragma omp parallel for schedule(static) if (ne > 20000)
    for (int r = 0; r < ne; ++r)
      displace_row(W.data() + 3 * static_cast<size_t>(nv + r), d(r), N.data() + 3 * static_cast<size_t>(r),
                   next.data() + 3 * static_cast<size_t>(nv + r));
    if (options.unfold_rounds > 0)
      res.stats[i + 1].unfolded = unfold_details(ev.subdivider().faces(i + 1), nv, W, N, options.unfold_rounds, d, next,
                                                 res.stats[i + 1].folded_after);
    summarize(d, ok, res.stats[i + 1]);
    h.details.push_back(std::move(d));
    res.levels.push_back(std::move(next));
    report_progress(options.reporter, "hierarchy", double(i + 1) / options.levels);
  }
  res.faces = ev.subdivider().faces(options.levels);
  return res;
}

HierarchyBuildResult build_hierarchy(const TriMesh& control, const DetailTarget& target,
                                     const HierarchyOptions& options) {
  if (options.levels < 0) throw InvalidInput("hierarchy: levels must be ≥ 0");
  HierarchyEvaluator ev(control.F, control.num_vertices(), options.levels, options.scheme);
  return build_hierarchy(ev, control, target, options);
}

std::vector<RowMatX3d> reconstruct(const Hierarchy& h, const RowMatX3d& V0) {
  ButterflyOptions o;
  o.tension = h.tension;
  o.creases = h.creases;
  HierarchyEvaluator ev(h.F0, static_cast<int>(h.V0.rows()), h.levels(), o);
  return ev.evaluate(V0, h.d0, h.details);
}

TriMesh hierarchy_level_mesh(const Hierarchy& h, int level) {
  if (level < 0 || level > h.levels())
    throw InvalidInput("hierarchy has levels 0.." + std::to_string(h.levels()) + ", not " + std::to_string(level));
  ButterflyOptions o;
  o.tension = h.tension;
  o.creases = h.creases;
  HierarchyEvaluator ev(h.F0, static_cast<int>(h.V0.rows()), level, o);
  const std::vector<Eigen::VectorXd> d(h.details.begin(), h.details.begin() + level);
  TriMesh m;
  m.V = ev.evaluate(h.V0, h.d0, d).back();
  m.F = ev.subdivider().faces(level);
  return m;
}

}  // namespace headforge::subdiv
