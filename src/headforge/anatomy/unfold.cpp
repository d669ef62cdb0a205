#include "headforge/anatomy/unfold.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

#include "headforge/core/geometry.h"
#include "headforge/core/topology.h"

namespace headforge::anatomy {

namespace {

/// The unit direction maximising the smallest n_f · d over the triangles
/// [b, e) of `faces`, and that smallest value: the centre of the smallest
/// spherical cap around the unit normals, which is fixed by one, two or
/// three of them (the normal itself, the bisector of two, or the point
/// equally far from three), so enumerating those candidates is exact.
double best_fan_direction(const RowMatX3d& fn, const std::vector<int>& faces, int b, int e, Eigen::Vector3d& best) {
  std::vector<Eigen::Vector3d> n;
  for (int i = b; i < e; ++i) {
    const Eigen::Vector3d f = fn.row(faces[static_cast<size_t>(i)]).transpose();
    if (f.squaredNorm() > 0) n.push_back(f);
  }
  const int k = static_cast<int>(n.size());
  double best_min = -std::numeric_limits<double>::infinity();
  const auto consider = [&](Eigen::Vector3d d) {
    const double len = d.norm();
    if (!(len > 0)) return;
    d /= len;
    double lowest = std::numeric_limits<double>::infinity();
    for (const Eigen::Vector3d& f : n) lowest = std::min(lowest, f.dot(d));
    if (lowest > best_min) {
      best_min = lowest;
      best = d;
    }
  };
  for (int i = 0; i < k; ++i) {
    consider(n[i]);
    for (int j = i + 1; j < k; ++j) {
      consider(n[i] + n[j]);
      for (int q = j + 1; q < k; ++q) {
        const Eigen::Vector3d c = (n[j] - n[i]).cross(n[q] - n[i]);
        consider(c);
        consider(-c);
      }
    }
  }
  return best_min;
}

}  // namespace

bool fan_direction(const RowMatX3d& fn, const std::vector<int>& offsets, const std::vector<int>& faces, int v,
                   Eigen::Vector3d& d, double margin) {
  const int b = offsets[static_cast<size_t>(v)], e = offsets[static_cast<size_t>(v) + 1];
  d.setZero();
  for (int i = b; i < e; ++i) d += fn.row(faces[static_cast<size_t>(i)]).transpose();
  if (!(d.norm() > 0)) d = fn.row(faces[static_cast<size_t>(b)]).transpose();
  if (!(d.norm() > 0)) return false;
  d.normalize();
  // A perceptron pass first (fast on the usual, nearly flat fan); the exact
  // search when it does not converge (it can cycle on a tight fan).
  for (int pass = 0; pass < 100; ++pass) {
    int worst = -1;
    double lowest = std::numeric_limits<double>::infinity();
    for (int i = b; i < e; ++i) {
      const int f = faces[static_cast<size_t>(i)];
      if (!(fn.row(f).squaredNorm() > 0)) continue;  // a degenerate triangle has no side
      const double c = fn.row(f).dot(d);
      if (c < lowest) {
        lowest = c;
        worst = f;
      }
    }
    if (worst < 0) return false;
    if (lowest >= margin) return true;
    d += fn.row(worst).transpose();
    if (!(d.norm() > 0)) break;
    d.normalize();
  }
  Eigen::Vector3d exact = d;
  const double lowest = best_fan_direction(fn, faces, b, e, exact);
  d = exact;
  return lowest >= margin;
}

double kernel_centre(const Eigen::Matrix<double, Eigen::Dynamic, 2>& P, Eigen::Vector2d& centre) {
  const int m = static_cast<int>(P.rows());
  if (m < 3) return 0.0;
  double area2 = 0;
  for (int i = 0; i < m; ++i) {
    const int j = (i + 1) % m;
    area2 += P(i, 0) * P(j, 1) - P(j, 0) * P(i, 1);
  }
  if (!(area2 > 0)) return 0.0;
  // Edge i: inward unit normal n_i (left of a → b); the kernel is
  // n_i · x ≥ c_i for all i, and the centre maximises t with n_i · x − t ≥ c_i.
  std::vector<Eigen::Vector2d> n;
  std::vector<double> c;
  for (int i = 0; i < m; ++i) {
    const Eigen::Vector2d a = P.row(i).transpose(), b = P.row((i + 1) % m).transpose();
    const Eigen::Vector2d e = b - a;
    const double len = e.norm();
    if (!(len > 0)) continue;
    n.emplace_back(-e.y() / len, e.x() / len);
    c.push_back(n.back().dot(a));
  }
  const int k = static_cast<int>(n.size());
  double scale = 0;
  for (int i = 0; i < m; ++i) scale = std::max(scale, P.row(i).cwiseAbs().maxCoeff());
  const double tol = 1e-12 * std::max(scale, 1.0);
  // The optimum of a bounded three-variable linear programme lies where three
  // constraints are tight: try every triple.
  double best = -std::numeric_limits<double>::infinity();
  for (int a = 0; a < k; ++a)
    for (int b = a + 1; b < k; ++b)
      for (int q = b + 1; q < k; ++q) {
        Eigen::Matrix3d A;
        Eigen::Vector3d rhs;
        const int idx[3] = {a, b, q};
        for (int r = 0; r < 3; ++r) {
          A.row(r) << n[idx[r]].x(), n[idx[r]].y(), -1.0;
          rhs[r] = c[idx[r]];
        }
        const Eigen::FullPivLU<Eigen::Matrix3d> lu(A);
        if (!lu.isInvertible()) continue;
        const Eigen::Vector3d s = lu.solve(rhs);
        if (!(s[2] > best)) continue;
        bool feasible = true;
        for (int i = 0; i < k && feasible; ++i) feasible = n[i].dot(s.head<2>()) - s[2] >= c[i] - tol;
        if (!feasible) continue;
        best = s[2];
        centre = s.head<2>();
      }
  return std::isfinite(best) ? best : 0.0;
}

namespace {

/// Unit normals of the triangles around v (degenerate ones zero) and
/// whether some direction lies on the outer side of all of them.
bool fan_is_folded(const TriMesh& m, const Topology& topo, int v) {
  const int b = topo.vertex_face_offsets[v], e = topo.vertex_face_offsets[v + 1];
  if (e == b) return false;
  RowMatX3d fn(e - b, 3);
  std::vector<int> faces(static_cast<size_t>(e - b));
  for (int i = b; i < e; ++i) {
    const int f = topo.vertex_faces[i];
    const Eigen::RowVector3d p0 = m.V.row(m.F(f, 0)), p1 = m.V.row(m.F(f, 1)), p2 = m.V.row(m.F(f, 2));
    Eigen::RowVector3d nrm = (p1 - p0).cross(p2 - p0);
    const double len = nrm.norm();
    fn.row(i - b) = len > 0 ? Eigen::RowVector3d(nrm / len) : Eigen::RowVector3d::Zero();
    faces[static_cast<size_t>(i - b)] = i - b;
  }
  const std::vector<int> offsets{0, e - b};
  Eigen::Vector3d d;
  return !fan_direction(fn, offsets, faces, 0, d);
}

/// The ring of v as a closed polygon (a boundary vertex's open ring closed
/// by the edge from its last neighbour back to its first).
RowMatX3d ring_polygon(const TriMesh& m, const Topology& topo, int v) {
  RowMatX3d ring(topo.valence(v), 3);
  int i = 0;
  for (const int* p = topo.ring_begin(v); p != topo.ring_end(v); ++p) ring.row(i++) = m.V.row(*p);
  return ring;
}

/// Kernel placement of v seen along `axis`: the new position, and the
/// clearance relative to the ring's mean edge length (≤ 0: no kernel).
double kernel_position(const TriMesh& m, const RowMatX3d& ring, int v, Eigen::Vector3d axis, Eigen::Vector3d& position) {
  if (!(axis.norm() > 0)) return 0.0;
  axis.normalize();
  Eigen::Vector3d u = axis.unitOrthogonal();
  const Eigen::Vector3d w = axis.cross(u);  // u × w = axis: counter-clockwise about the axis stays so
  const int k = static_cast<int>(ring.rows());
  Eigen::Matrix<double, Eigen::Dynamic, 2> P(k, 2);
  double perimeter = 0;
  for (int i = 0; i < k; ++i) {
    P(i, 0) = ring.row(i).dot(u);
    P(i, 1) = ring.row(i).dot(w);
    perimeter += (ring.row((i + 1) % k) - ring.row(i)).norm();
  }
  if (!(perimeter > 0)) return 0.0;
  Eigen::Vector2d c;
  const double clearance = kernel_centre(P, c);
  if (!(clearance > 0)) return 0.0;
  const double height = m.V.row(v).dot(axis);
  position = c.x() * u + c.y() * w + height * axis;
  return clearance / (perimeter / k);
}

}  // namespace

UnfoldResult unfold_surface(TriMesh& face, const UnfoldOptions& options) {
  UnfoldResult r;
  const int n = face.num_vertices();
  const Topology topo = build_topology(face);
  const RowMatX3d V0 = face.V;
  std::vector<char> folded(n, 0);
  const auto test = [&](int v) { folded[v] = fan_is_folded(face, topo, v) ? 1 : 0; };
  for (int v = 0; v < n; ++v) test(v);
  const auto count = [&] {
    int c = 0;
    for (char f : folded) c += f ? 1 : 0;
    return c;
  };
  r.folded_before = count();
  std::vector<char> moved(n, 0);
  // One Laplacian round, halfway to the ring mean, of the vertices marked
  // `active`; fans change only where a vertex or a ring neighbour moved.
  const auto smooth = [&](const std::vector<char>& active) {
    const RowMatX3d V = face.V;
    std::vector<char> retest(n, 0);
    for (int v = 0; v < n; ++v) {
      if (!active[v] || topo.valence(v) == 0) continue;
      // Boundary vertices too: a fold at the neck cut or an eye opening is
      // smoothed like any other (the boundary shrinks a little there).
      Eigen::RowVector3d mean = Eigen::RowVector3d::Zero();
      for (const int* p = topo.ring_begin(v); p != topo.ring_end(v); ++p) mean += V.row(*p);
      mean /= topo.valence(v);
      face.V.row(v) = 0.5 * V.row(v) + 0.5 * mean;
      moved[v] = 1;
      retest[v] = 1;
      for (const int* p = topo.ring_begin(v); p != topo.ring_end(v); ++p) retest[*p] = 1;
    }
    for (int v = 0; v < n; ++v)
      if (retest[v]) test(v);
  };

  // Phase 1: Laplacian smoothing of the folded fans and their rings.
  for (int it = 0; it < options.smoothing_rounds && count() > 0; ++it) {
    std::vector<char> active(n, 0);
    for (int v = 0; v < n; ++v)
      if (folded[v]) {
        active[v] = 1;
        for (const int* p = topo.ring_begin(v); p != topo.ring_end(v); ++p) active[*p] = 1;
      }
    smooth(active);
    r.iterations = it + 1;
  }
  r.folded_after_smoothing = count();

  // Phase 2: each folded vertex into the kernel of its ring.
  TriMesh start;
  start.V = V0;
  start.F = face.F;
  const RowMatX3d N0 = vertex_normals(start, NormalWeighting::Area);
  // The best kernel placement of v over the two axes (clearance ≤ 0: none).
  Eigen::Vector3d best_axis = Eigen::Vector3d::UnitZ();
  const auto best_placement = [&](int v, Eigen::Vector3d& position) {
    const RowMatX3d ring = ring_polygon(face, topo, v);
    Eigen::Vector3d area = Eigen::Vector3d::Zero();
    for (int i = 0; i < ring.rows(); ++i) area += ring.row(i).cross(ring.row((i + 1) % ring.rows())).transpose();
    double best = 0;
    position = face.V.row(v).transpose();
    std::vector<Eigen::Vector3d> axes{area, N0.row(v).transpose()};
    for (const int* q = topo.ring_begin(v); q != topo.ring_end(v); ++q) axes.emplace_back(N0.row(*q).transpose());
    for (const Eigen::Vector3d& axis : axes) {
      Eigen::Vector3d p = Eigen::Vector3d::Zero();
      const double clearance = kernel_position(face, ring, v, axis, p);
      if (clearance > best) {
        best = clearance;
        position = p;
        best_axis = axis.normalized();
      }
    }
    return best;
  };
  for (int round = 0; round < options.placement_rounds && count() > 0; ++round) {
    bool placed_any = false;
    for (int v = 0; v < n; ++v) {
      if (!folded[v] || topo.valence(v) < 3) continue;
      Eigen::Vector3d best_position;
      if (!(best_placement(v, best_position) >= options.min_clearance)) continue;
      // Keep the move only if it unfolds more than it folds around v. The
      // height along the axis stays, or, for a spike whose steep triangles
      // still fail the fan test, drops to the ring's mean height.
      std::vector<int> around{v};
      for (const int* p = topo.ring_begin(v); p != topo.ring_end(v); ++p) around.push_back(*p);
      const auto folded_around = [&] {
        int c = 0;
        for (int a : around) c += folded[a];
        return c;
      };
      const int before = folded_around();
      const Eigen::RowVector3d old = face.V.row(v);
      double ring_height = 0;
      for (const int* p = topo.ring_begin(v); p != topo.ring_end(v); ++p) ring_height += face.V.row(*p).dot(best_axis);
      ring_height /= topo.valence(v);
      const Eigen::Vector3d flattened = best_position + (ring_height - best_position.dot(best_axis)) * best_axis;
      int after = before;
      for (const Eigen::Vector3d& candidate : {best_position, flattened}) {
        face.V.row(v) = candidate.transpose();
        for (int a : around) test(a);
        after = folded_around();
        if (after < before) break;
      }
      if (after < before) {
        moved[v] = 1;
        placed_any = true;
        ++r.vertices_placed;
      } else {
        face.V.row(v) = old;
        for (int a : around) test(a);
      }
    }
    r.placement_rounds = round + 1;
    if (!placed_any && count() > 0) {
      // No kernel (or no gain) anywhere: untangle the rings a little, retry.
      std::vector<char> active(n, 0);
      for (int v = 0; v < n; ++v)
        if (folded[v])
          for (const int* p = topo.ring_begin(v); p != topo.ring_end(v); ++p) active[*p] = 1;
      smooth(active);
    }
  }
  r.folded_after = count();
  for (int v = 0; v < n; ++v) {
    Eigen::Vector3d p;
    if (folded[v] && (topo.valence(v) < 3 || !(best_placement(v, p) >= options.min_clearance)))
      ++r.folded_without_kernel;
  }
  for (int v = 0; v < n; ++v)
    if (moved[v]) {
      ++r.vertices_moved;
      r.max_move = std::max(r.max_move, (face.V.row(v) - V0.row(v)).norm());
    }
  if (r.vertices_moved) face.N.resize(0, 3);
  return r;
}

}  // namespace headforge::anatomy
