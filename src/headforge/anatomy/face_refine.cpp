#include "headforge/anatomy/face_refine.h"

#include <Eigen/IterativeLinearSolvers>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <string>

#include "headforge/core/errors.h"
#include "headforge/core/geometry.h"
#include "headforge/core/mesh_index.h"
#include "headforge/core/topology.h"

namespace headforge::anatomy {
namespace {

using SpMat = Eigen::SparseMatrix<double>;

// True when every corner of the closest point with weight lies in `flag`
// (the point is on a vertex or edge of that set, e.g. a boundary).
template <class Flags>
bool on_flagged(const RowMatX3i& F, int face, const Eigen::Vector3d& bary, const Flags& flag) {
  for (int k = 0; k < 3; ++k)
    if (bary[k] > 1e-9 && !flag[static_cast<size_t>(F(face, k))]) return false;
  return true;
}

Eigen::Vector3d triangle_normal(const RowMatX3d& V, const RowMatX3i& F, int f) {
  const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
  return (b - a).cross(c - a).normalized();
}

int nearest_corner(const Eigen::Vector3d& bary) {
  int k = 0;
  if (bary[1] > bary[k]) k = 1;
  if (bary[2] > bary[k]) k = 2;
  return k;
}

// Smooths the creases of `V` (see FaceRefineOptions::crease_cosine).
RowMatX3d smooth_creases(const RowMatX3d& V, const RowMatX3i& F, const Topology& topo, const FaceRefineOptions& o,
                         int& creases, int& smoothed) {
  creases = smoothed = 0;
  RowMatX3d out = V;
  if (o.crease_rings <= 0 || o.crease_smoothing <= 0) return out;
  const int n = static_cast<int>(V.rows());
  std::vector<Eigen::Vector3d> tn(static_cast<size_t>(F.rows()));
  for (int f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    const Eigen::Vector3d x = (b - a).cross(c - a);
    tn[static_cast<size_t>(f)] = x.norm() > 0 ? Eigen::Vector3d(x.normalized()) : Eigen::Vector3d::Zero();
  }
  std::vector<char> mark(static_cast<size_t>(n), 0);
  for (size_t e = 0; e < topo.edges.size(); ++e) {
    const auto& t = topo.edge_faces[e];
    if (t[1] < 0) continue;
    if (tn[static_cast<size_t>(t[0])].dot(tn[static_cast<size_t>(t[1])]) < o.crease_cosine) {
      ++creases;
      mark[static_cast<size_t>(topo.edges[e][0])] = mark[static_cast<size_t>(topo.edges[e][1])] = 1;
    }
  }
  grow_by_rings(topo, mark, o.crease_rings);
  const auto ring_of = [&](int v) {
    return std::make_pair(topo.ring.begin() + topo.ring_offsets[static_cast<size_t>(v)],
                          topo.ring.begin() + topo.ring_offsets[static_cast<size_t>(v) + 1]);
  };
  std::vector<int> free;
  for (int v = 0; v < n; ++v)
    if (mark[static_cast<size_t>(v)] && !topo.vertex_is_boundary[static_cast<size_t>(v)]) free.push_back(v);
  smoothed = static_cast<int>(free.size());
  RowMatX3d next = out;
  for (int it = 0; it < o.crease_smoothing; ++it) {
    for (int v : free) {
      const auto [begin, end] = ring_of(v);
      if (begin == end) continue;
      Eigen::RowVector3d c = Eigen::RowVector3d::Zero();
      for (auto it = begin; it != end; ++it) c += out.row(*it);
      next.row(v) = c / static_cast<double>(end - begin);
    }
    for (int v : free) out.row(v) = next.row(v);
  }
  return out;
}

}  // namespace

OuterSkinSurface outer_skin_surface(const TriMesh& skin, const std::vector<std::uint8_t>& outer) {
  if (static_cast<int>(outer.size()) != skin.num_vertices())
    throw InvalidInput("outer skin surface: " + std::to_string(outer.size()) + " flags for " +
                       std::to_string(skin.num_vertices()) + " skin vertices");
  OuterSkinSurface s;
  s.mesh.V = skin.V;
  int nf = 0;
  for (int f = 0; f < skin.num_faces(); ++f)
    if (outer[skin.F(f, 0)] && outer[skin.F(f, 1)] && outer[skin.F(f, 2)]) ++nf;
  if (nf == 0) throw InvalidInput("outer skin surface: no skin triangle has three outer corners");
  s.mesh.F.resize(nf, 3);
  for (int f = 0, i = 0; f < skin.num_faces(); ++f)
    if (outer[skin.F(f, 0)] && outer[skin.F(f, 1)] && outer[skin.F(f, 2)]) s.mesh.F.row(i++) = skin.F.row(f);
  const Topology topo = build_topology(skin);
  s.on_cut = topo.vertex_is_boundary;
  const RowMatX3d N = vertex_normals(skin);
  for (int v = 0; v < skin.num_vertices(); ++v)
    if (outer[static_cast<size_t>(v)]) s.vertices.push_back(v);
  s.normals.resize(static_cast<Eigen::Index>(s.vertices.size()), 3);
  for (size_t i = 0; i < s.vertices.size(); ++i) s.normals.row(static_cast<Eigen::Index>(i)) = N.row(s.vertices[i]);
  s.index = std::make_shared<const MeshIndex>(s.mesh);
  return s;
}

FaceSkinDistance face_skin_distance(const TriMesh& face, const OuterSkinSurface& skin, const FaceRegions& regions,
                                    int threads) {
  if (face.num_vertices() == 0 || face.num_faces() == 0) throw InvalidInput("face to skin distance: empty face mesh");
  for (const auto& [name, flags] : regions)
    if (static_cast<int>(flags.size()) != face.num_vertices())
      throw InvalidInput("face to skin distance: region " + name + " has the wrong size");
  FaceSkinDistance d;
  const double inf = std::numeric_limits<double>::infinity();
  if (!skin.index) throw InvalidInput("face to skin distance: the outer skin has no index");
  const MeshIndex& skin_index = *skin.index;
  const MeshIndex face_index(face);
  const Topology topo = build_topology(face);

  const int nr = static_cast<int>(regions.size());
  std::vector<double> rf(nr, 0.0), rs(nr, 0.0);
  std::vector<int> cf(nr, 0), cs(nr, 0);

  auto finish = [](align::DirectedDistance& dd, double sum, double sq, double mx, int n) {
    dd.count = n;
    dd.sum = sum;
    dd.mean = n ? sum / n : 0.0;
    dd.rms = n ? std::sqrt(sq / n) : 0.0;
    dd.max = mx;
  };

  {
    const ClosestPoints c = skin_index.closest_points(face.V, inf, threads);
    double sum = 0, sq = 0, mx = 0;
    int n = 0;
    for (int v = 0; v < face.num_vertices(); ++v) {
      if (c.face[v] < 0 || on_flagged(skin.mesh.F, c.face[v], c.bary.row(v).transpose(), skin.on_cut)) {
        ++d.face_excluded;
        continue;
      }
      const double x = c.distance[v];
      sum += x;
      sq += x * x;
      mx = std::max(mx, x);
      ++n;
      for (int r = 0; r < nr; ++r)
        if (regions[r].second[static_cast<size_t>(v)]) {
          rf[r] += x;
          ++cf[r];
        }
    }
    finish(d.face_to_skin, sum, sq, mx, n);
  }
  {
    const int ns = static_cast<int>(skin.vertices.size());
    RowMatX3d P(ns, 3);
    for (int i = 0; i < ns; ++i) P.row(i) = skin.mesh.V.row(skin.vertices[static_cast<size_t>(i)]);
    const ClosestPoints c = face_index.closest_points(P, inf, threads);
    d.skin_to_face_per_vertex = Eigen::VectorXd::Constant(ns, std::nan(""));
    double sum = 0, sq = 0, mx = 0;
    int n = 0, b1 = 0, b2 = 0, b5 = 0;
    for (int i = 0; i < ns; ++i) {
      if (c.face[i] < 0 || on_flagged(face.F, c.face[i], c.bary.row(i).transpose(), topo.vertex_is_boundary)) {
        ++d.skin_excluded;
        continue;
      }
      const double x = c.distance[i];
      d.skin_to_face_per_vertex[i] = x;
      sum += x;
      sq += x * x;
      mx = std::max(mx, x);
      ++n;
      b1 += x > 1.0;
      b2 += x > 2.0;
      b5 += x > 5.0;
      const int corner = face.F(c.face[i], nearest_corner(c.bary.row(i).transpose()));
      for (int r = 0; r < nr; ++r)
        if (regions[r].second[static_cast<size_t>(corner)]) {
          rs[r] += x;
          ++cs[r];
        }
    }
    finish(d.skin_to_face, sum, sq, mx, n);
    if (n) {
      d.skin_beyond_1mm = static_cast<double>(b1) / n;
      d.skin_beyond_2mm = static_cast<double>(b2) / n;
      d.skin_beyond_5mm = static_cast<double>(b5) / n;
    }
  }
  const int total = d.face_to_skin.count + d.skin_to_face.count;
  d.isd = total ? (d.face_to_skin.sum + d.skin_to_face.sum) / total : 0.0;
  for (int r = 0; r < nr; ++r) {
    FaceSkinRegionDistance g;
    g.name = regions[r].first;
    g.face_vertices = cf[r];
    g.skin_vertices = cs[r];
    g.face_to_skin_mean = cf[r] ? rf[r] / cf[r] : 0.0;
    g.skin_to_face_mean = cs[r] ? rs[r] / cs[r] : 0.0;
    g.isd = cf[r] + cs[r] ? (rf[r] + rs[r]) / (cf[r] + cs[r]) : 0.0;
    d.regions.push_back(g);
  }
  return d;
}

FaceRefineResult refine_face_to_skin(const TriMesh& face, const OuterSkinSurface& skin,
                                     const FaceRefineOptions& o) {
  const int n = face.num_vertices();
  if (n == 0 || face.num_faces() == 0) throw InvalidInput("face refinement: empty face mesh");
  if (o.rounds < 0 || !(o.stiffness_start > 0) || !(o.stiffness_end > 0) || !(o.max_distance > 0) ||
      o.max_skin_samples < 1)
    throw InvalidInput("face refinement: invalid options");
  const auto t0 = std::chrono::steady_clock::now();
  FaceRefineResult r;
  r.V = face.V;
  if (o.rounds == 0) return r;

  const Topology topo = build_topology(face);
  r.V = smooth_creases(face.V, face.F, topo, o, r.creases, r.crease_vertices);
  // Graph Laplacian K = D − A of the edges: Σ_edges |d_i − d_j|² = tr(Dᵀ K D).
  SpMat LtL(n, n);
  {
    std::vector<Eigen::Triplet<double>> t;
    t.reserve(topo.edges.size() * 4);
    for (const auto& e : topo.edges) {
      t.emplace_back(e[0], e[0], 1.0);
      t.emplace_back(e[1], e[1], 1.0);
      t.emplace_back(e[0], e[1], -1.0);
      t.emplace_back(e[1], e[0], -1.0);
    }
    LtL.setFromTriplets(t.begin(), t.end());
  }
  const RowMatX3d LtLV0 = LtL * r.V;

  // The skin samples: an even subsample of the outer vertices.
  const int nsk = static_cast<int>(skin.vertices.size());
  const int ns = std::min(nsk, o.max_skin_samples);
  RowMatX3d S(ns, 3), SN(ns, 3);
  for (int i = 0; i < ns; ++i) {
    const int j = static_cast<int>(static_cast<long long>(i) * nsk / ns);
    S.row(i) = skin.mesh.V.row(skin.vertices[static_cast<size_t>(j)]);
    SN.row(i) = skin.normals.row(j);
  }
  if (!skin.index) throw InvalidInput("face refinement: the outer skin has no index");
  const MeshIndex& skin_index = *skin.index;
  const RowMatX3d& SV = skin_index.vertices();
  const RowMatX3i& SF = skin_index.faces();
  const double eps = 1e-3;

  // Conjugate gradients per coordinate, warm-started from the previous
  // round's positions (the system changes little from round to round).
  Eigen::ConjugateGradient<SpMat, Eigen::Lower | Eigen::Upper> solver;
  solver.setTolerance(o.solver_tolerance);
  solver.setMaxIterations(o.solver_max_iterations);
  for (int round = 0; round < o.rounds; ++round) {
    const double alpha = o.rounds == 1 ? o.stiffness_end
                                       : o.stiffness_start * std::pow(o.stiffness_end / o.stiffness_start,
                                                                      static_cast<double>(round) / (o.rounds - 1));
    const auto tm = std::chrono::steady_clock::now();
    TriMesh cur;
    cur.V = r.V;
    cur.F = face.F;
    const RowMatX3d VN = vertex_normals(cur);
    FaceRefineRound info;
    info.stiffness = alpha;

    // Face vertices → skin.
    const ClosestPoints cf = skin_index.closest_points(cur.V, o.max_distance, o.threads);
    std::vector<char> face_ok(static_cast<size_t>(n), 0);
    double fsum = 0;
    for (int v = 0; v < n; ++v) {
      if (cf.face[v] < 0) continue;
      if (on_flagged(SF, cf.face[v], cf.bary.row(v).transpose(), skin.on_cut)) continue;
      if (!(triangle_normal(SV, SF, cf.face[v]).dot(VN.row(v).transpose()) >= o.min_normal_cosine)) continue;
      face_ok[static_cast<size_t>(v)] = 1;
      ++info.face_matches;
      fsum += cf.distance[v];
    }
    // Skin samples → face.
    const MeshIndex face_index(cur);
    const ClosestPoints cs = face_index.closest_points(S, o.max_distance, o.threads);
    std::vector<char> skin_ok(static_cast<size_t>(ns), 0);
    double ssum = 0;
    for (int i = 0; i < ns; ++i) {
      if (cs.face[i] < 0) continue;
      if (on_flagged(face.F, cs.face[i], cs.bary.row(i).transpose(), topo.vertex_is_boundary)) continue;
      if (!(triangle_normal(cur.V, face.F, cs.face[i]).dot(SN.row(i).transpose()) >= o.min_normal_cosine)) continue;
      skin_ok[static_cast<size_t>(i)] = 1;
      ++info.skin_matches;
      ssum += cs.distance[i];
    }
    info.face_to_skin_mean = info.face_matches ? fsum / info.face_matches : 0.0;
    info.skin_to_face_mean = info.skin_matches ? ssum / info.skin_matches : 0.0;
    r.rounds.push_back(info);
    if (info.face_matches + info.skin_matches == 0) break;
    const auto ts = std::chrono::steady_clock::now();
    r.match_seconds += std::chrono::duration<double>(ts - tm).count();
    const double w = info.skin_matches ? static_cast<double>(std::max(info.face_matches, 1)) / info.skin_matches : 0.0;

    std::vector<Eigen::Triplet<double>> t;
    t.reserve(static_cast<size_t>(n) + static_cast<size_t>(info.skin_matches) * 9);
    RowMatX3d rhs = alpha * LtLV0 + eps * r.V;
    for (int v = 0; v < n; ++v) {
      double diag = eps;
      if (face_ok[static_cast<size_t>(v)]) {
        diag += 1.0;
        rhs.row(v) += cf.point.row(v);
      }
      t.emplace_back(v, v, diag);
    }
    for (int i = 0; i < ns; ++i) {
      if (!skin_ok[static_cast<size_t>(i)]) continue;
      const int f = cs.face[i];
      for (int a = 0; a < 3; ++a) {
        const double ba = cs.bary(i, a);
        rhs.row(face.F(f, a)) += w * ba * S.row(i);
        for (int b = 0; b < 3; ++b) t.emplace_back(face.F(f, a), face.F(f, b), w * ba * cs.bary(i, b));
      }
    }
    SpMat A(n, n);
    A.setFromTriplets(t.begin(), t.end());
    A += alpha * LtL;
    solver.compute(A);
    for (int c = 0; c < 3; ++c) {
      const Eigen::VectorXd b = rhs.col(c);
      const Eigen::VectorXd x0 = r.V.col(c);
      const Eigen::VectorXd x = solver.solveWithGuess(b, x0);
      r.solver_iterations += static_cast<int>(solver.iterations());
      r.V.col(c) = x;
    }
    r.solve_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - ts).count();
  }
  double sum = 0;
  for (int v = 0; v < n; ++v) {
    const double m = (r.V.row(v) - face.V.row(v)).norm();
    sum += m;
    r.max_move = std::max(r.max_move, m);
  }
  r.mean_move = sum / n;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace headforge::anatomy
