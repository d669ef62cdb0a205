#include "headforge/fit/global_fit.h"

#include <Eigen/IterativeLinearSolvers>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>

#include "headforge/core/errors.h"
#include "headforge/core/geometry.h"
#include "headforge/core/mesh_index.h"
#include "headforge/core/point_index.h"
#include "headforge/core/topology.h"

namespace headforge::fit {

namespace {

using Clock = std::chrono::steady_clock;
using SpMat = Eigen::SparseMatrix<double>;
using Triplet = Eigen::Triplet<double>;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

double median_of(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const size_t m = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + m, v.end());
  return v[m];
}

FitDistances summarise(const Eigen::VectorXd& d) {
  FitDistances s;
  s.points = static_cast<int>(d.size());
  if (d.size() == 0) return s;
  s.mean = d.mean();
  s.max = d.maxCoeff();
  s.rms = std::sqrt(d.squaredNorm() / d.size());
  return s;
}

// Index of entry (row, col) in the compressed column-major storage of A.
int entry_index(const SpMat& A, int row, int col) {
  const int* inner = A.innerIndexPtr();
  const int begin = A.outerIndexPtr()[col], end = A.outerIndexPtr()[col + 1];
  const int* it = std::lower_bound(inner + begin, inner + end, row);
  if (it == inner + end || *it != row) return -1;
  return static_cast<int>(it - inner);
}

void validate(const TriMesh& mesh, const PointCloud& scan, const GlobalFitOptions& o) {
  if (mesh.num_faces() == 0) throw InvalidInput("global fitting needs a mesh with faces");
  validate_mesh(mesh, "the mesh to fit");
  if (scan.size() == 0) throw InvalidInput("global fitting needs scan points");
  if (!(o.smoothness >= 0.0 && o.smoothness_initial >= 0.0 && o.binding >= 0.0 && o.constraint >= 0.0 &&
        o.membrane >= 0.0 && o.membrane_initial >= 0.0 && o.stiff_membrane >= 0.0))
    throw InvalidInput("the global fitting weights must be non-negative");
  if (!(o.huber_scale > 0.0 && o.outlier_min > 0.0 && o.outlier_factor > 0.0))
    throw InvalidInput("the robust scales of global fitting must be positive");
  const int nv = mesh.num_vertices();
  for (const auto& e : o.binding_edges)
    if (e[0] < 0 || e[1] < 0 || e[0] >= nv || e[1] >= nv || e[0] == e[1])
      throw InvalidInput("a binding edge refers to a vertex out of range (or joins a vertex to itself)");
  for (int v : o.constrained_vertices)
    if (v < 0 || v >= nv) throw InvalidInput("a constrained vertex index is out of range");
  for (int v : o.stiff_vertices)
    if (v < 0 || v >= nv) throw InvalidInput("a stiff vertex index is out of range");
  if (!(o.stiff_landmark_factor >= 0.0 && o.stiff_decay >= 0.0))
    throw InvalidInput("the stiff start's landmark factor and its decay must be non-negative");
  for (int v : o.opening_vertices)
    if (v < 0 || v >= nv) throw InvalidInput("an opening vertex index is out of range");
  if (!(o.behind_opening >= 0.0)) throw InvalidInput("the limit behind the openings must be non-negative");
  if (!(o.point_to_plane >= 0.0 && o.point_to_plane <= 1.0))
    throw InvalidInput("the point-to-plane share must lie in [0, 1]");
  if (o.tangential_release_steps < 0 || !(o.tangential_hold >= 0.0 && o.tangential_hold <= 1.0))
    throw InvalidInput("the tangential release needs a non-negative step count and a held share in [0, 1]");
  if (o.reference_shape.rows() > 0 && (o.reference_shape.rows() != nv || !o.reference_shape.allFinite()))
    throw InvalidInput("the reference shape must give a finite position for every vertex");
  if (!(o.mesh_to_scan >= 0.0 && o.landmark_weight >= 0.0 && o.mesh_to_scan_tangential > 0.0))
    throw InvalidInput("the mesh-to-scan and landmark weights must be non-negative");
  if (o.mesh_to_scan_neighbours < 1) throw InvalidInput("the mesh-to-scan term needs at least one neighbour");
  for (const SurfaceTarget& l : o.landmarks)
    if (l.face < 0 || l.face >= mesh.num_faces() || !l.bary.allFinite() || !l.target.allFinite() ||
        !(l.weight >= 0.0) || !(l.anchor >= 0.0) || !l.along.allFinite() ||
        !(l.along.squaredNorm() == 0.0 || l.along.norm() > 1e-12))
      throw InvalidInput("a landmark constraint names a face out of range, has non-finite coordinates or a "
                         "direction too short to normalise");
}

}  // namespace

FitDistances point_to_surface_distances(const TriMesh& mesh, const RowMatX3d& points,
                                        const std::vector<ClipPlane>& planes) {
  if (mesh.num_faces() == 0) throw InvalidInput("distances to a surface need a mesh with faces");
  std::vector<int> keep;
  keep.reserve(static_cast<size_t>(points.rows()));
  for (int i = 0; i < points.rows(); ++i)
    if (points.row(i).allFinite() && kept_by_planes(planes, points.row(i).transpose())) keep.push_back(i);
  RowMatX3d q(static_cast<int>(keep.size()), 3);
  for (size_t i = 0; i < keep.size(); ++i) q.row(static_cast<int>(i)) = points.row(keep[i]);
  if (q.rows() == 0) return {};
  const MeshIndex index(mesh);
  return summarise(index.closest_points(q).distance);
}

GlobalFitResult fit_global(const TriMesh& mesh, const PointCloud& scan, const GlobalFitOptions& o) {
  const auto t_start = Clock::now();
  validate(mesh, scan, o);
  const int nv = mesh.num_vertices();
  const Topology topo = build_topology(mesh);

  // ---- the points: finite, inside the planes, evenly subsampled ----
  std::vector<int> candidates;
  candidates.reserve(static_cast<size_t>(scan.size()));
  for (int i = 0; i < scan.size(); ++i)
    if (scan.P.row(i).allFinite() && kept_by_planes(o.scan_clip_planes, scan.P.row(i).transpose()))
      candidates.push_back(i);
  if (candidates.empty()) throw InvalidInput("no scan point lies inside the clipping planes");
  const size_t stride =
      std::max<size_t>(1, (candidates.size() + std::max(1, o.max_points) - 1) / std::max(1, o.max_points));
  RowMatX3d P((candidates.size() + stride - 1) / stride, 3);
  for (int i = 0; i < P.rows(); ++i) P.row(i) = scan.P.row(candidates[static_cast<size_t>(i) * stride]);
  // Unit scan normals of the subsample, when the scan has usable ones.
  RowMatX3d PN;
  if (o.use_scan_normals && scan.has_normals()) {
    PN.resize(P.rows(), 3);
    for (int i = 0; i < P.rows(); ++i) {
      const Eigen::RowVector3d n = scan.N.row(candidates[static_cast<size_t>(i) * stride]);
      const double len = n.norm();
      PN.row(i) = (std::isfinite(len) && len > 0.0) ? Eigen::RowVector3d(n / len) : Eigen::RowVector3d::Zero();
    }
  }
  const double cos_max = std::cos(o.max_normal_angle_degrees * M_PI / 180.0);
  const int np = static_cast<int>(P.rows());
  const double diag = bounding_box(P).diagonal();

  // ---- constant parts of the system, all on one sparsity pattern ----
  // Pattern: the umbrella's LᵀL (two-rings), every triangle's corner pairs
  // (the data term), the binding pairs and the diagonal.
  std::vector<Triplet> Lt;  // L (umbrella), row v
  for (int v = 0; v < nv; ++v) {
    const int val = topo.valence(v);
    if (val == 0) continue;
    Lt.emplace_back(v, v, 1.0);
    for (const int* u = topo.ring_begin(v); u != topo.ring_end(v); ++u) Lt.emplace_back(v, *u, -1.0 / val);
  }
  SpMat L(nv, nv);
  L.setFromTriplets(Lt.begin(), Lt.end());
  const SpMat LtL_raw = SpMat(L.transpose() * L);
  std::vector<Triplet> pattern;
  pattern.reserve(static_cast<size_t>(LtL_raw.nonZeros() + 9 * mesh.num_faces() + 4 * o.binding_edges.size() + nv));
  for (int k = 0; k < LtL_raw.outerSize(); ++k)
    for (SpMat::InnerIterator it(LtL_raw, k); it; ++it) pattern.emplace_back(it.row(), it.col(), 0.0);
  for (int f = 0; f < mesh.num_faces(); ++f)
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) pattern.emplace_back(mesh.F(f, a), mesh.F(f, b), 0.0);
  for (const auto& e : o.binding_edges) {
    pattern.emplace_back(e[0], e[1], 0.0);
    pattern.emplace_back(e[1], e[0], 0.0);
  }
  for (int v = 0; v < nv; ++v) pattern.emplace_back(v, v, 0.0);
  auto on_pattern = [&](const std::vector<Triplet>& extra) {
    std::vector<Triplet> t = pattern;
    t.insert(t.end(), extra.begin(), extra.end());
    SpMat M(nv, nv);
    M.setFromTriplets(t.begin(), t.end());
    M.makeCompressed();
    return M;
  };
  std::vector<Triplet> ltl_t;
  for (int k = 0; k < LtL_raw.outerSize(); ++k)
    for (SpMat::InnerIterator it(LtL_raw, k); it; ++it) ltl_t.emplace_back(it.row(), it.col(), it.value());
  const SpMat LtL = on_pattern(ltl_t);
  // The membrane: the graph Laplacian K of the mesh edges (every edge is a
  // triangle's corner pair, so K lies on the pattern).
  std::vector<Triplet> k_t;
  for (const auto& e : topo.edges) {
    k_t.emplace_back(e[0], e[0], 1.0);
    k_t.emplace_back(e[1], e[1], 1.0);
    k_t.emplace_back(e[0], e[1], -1.0);
    k_t.emplace_back(e[1], e[0], -1.0);
  }
  const SpMat K = on_pattern(k_t);
  const bool use_membrane = o.membrane > 0.0 || o.membrane_initial > 0.0;
  // The stiff edges: those with an end among stiff_vertices.
  std::vector<std::array<int, 2>> stiff_edges;
  if (o.stiff_membrane > 0.0 && !o.stiff_vertices.empty()) {
    std::vector<char> stiff(static_cast<size_t>(nv), 0);
    for (int v : o.stiff_vertices) stiff[v] = 1;
    for (const auto& e : topo.edges)
      if (stiff[e[0]] || stiff[e[1]]) stiff_edges.push_back(e);
  }
  // Binding, constraints and a tiny Tikhonov term ε|v − v_current|² that
  // keeps the matrix definite for vertices no term reaches.
  constexpr double kEps = 1e-8;
  std::vector<Triplet> rest_t;
  for (const auto& e : o.binding_edges) {
    rest_t.emplace_back(e[0], e[0], o.binding);
    rest_t.emplace_back(e[1], e[1], o.binding);
    rest_t.emplace_back(e[0], e[1], -o.binding);
    rest_t.emplace_back(e[1], e[0], -o.binding);
  }
  for (const auto& e : stiff_edges) {
    rest_t.emplace_back(e[0], e[0], o.stiff_membrane);
    rest_t.emplace_back(e[1], e[1], o.stiff_membrane);
    rest_t.emplace_back(e[0], e[1], -o.stiff_membrane);
    rest_t.emplace_back(e[1], e[0], -o.stiff_membrane);
  }
  Eigen::VectorXd constrained = Eigen::VectorXd::Zero(nv);
  for (int v : o.constrained_vertices) constrained[v] = 1.0;
  for (int v = 0; v < nv; ++v) rest_t.emplace_back(v, v, kEps + o.constraint * constrained[v]);
  const SpMat Rest = on_pattern(rest_t);
  SpMat A = on_pattern({});
  const Eigen::Index nnz = A.nonZeros();
  // Storage index of every triangle's corner pair.
  std::vector<std::array<int, 9>> slot(static_cast<size_t>(mesh.num_faces()));
  for (int f = 0; f < mesh.num_faces(); ++f)
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) slot[f][3 * a + b] = entry_index(A, mesh.F(f, a), mesh.F(f, b));
  std::vector<int> diag_slot(static_cast<size_t>(nv));
  for (int v = 0; v < nv; ++v) diag_slot[v] = entry_index(A, v, v);
  // A boundary edge k of face f (from corner k to k+1) has the opposite
  // corner (k+2)%3; a projection with that barycentric ≈ 0 lies on it.
  std::vector<std::array<char, 3>> boundary_edge(static_cast<size_t>(mesh.num_faces()));
  for (int f = 0; f < mesh.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) boundary_edge[f][k] = topo.is_boundary_edge(topo.face_edges(f, k)) ? 1 : 0;

  // Faces touching an opening's vertices (behind_opening).
  std::vector<char> near_opening;
  if (o.behind_opening > 0.0 && !o.opening_vertices.empty()) {
    std::vector<char> at(static_cast<size_t>(nv), 0);
    for (int v : o.opening_vertices) at[v] = 1;
    near_opening.assign(static_cast<size_t>(mesh.num_faces()), 0);
    for (int f = 0; f < mesh.num_faces(); ++f)
      near_opening[f] = at[mesh.F(f, 0)] || at[mesh.F(f, 1)] || at[mesh.F(f, 2)];
  }

  // The shape the smoothness, membrane and binding terms keep (the start
  // positions unless a reference shape is given); constraints hold the start.
  const RowMatX3d V0 = o.reference_shape.rows() == nv ? o.reference_shape : mesh.V;
  // The mesh → scan term: a k-d tree over the points, the vertices it may
  // match (not constrained, kept by the planes).
  const bool symmetric = o.mesh_to_scan > 0.0;
  std::optional<PointIndex> point_index;
  if (symmetric) point_index.emplace(P);
  std::vector<std::vector<int>> vertex_ring(static_cast<size_t>(nv));
  for (int v = 0; v < nv; ++v) vertex_ring[v].assign(topo.ring_begin(v), topo.ring_end(v));
  const bool displacement = o.smoothness_term == SmoothnessTerm::UmbrellaOfDisplacement;
  const RowMatX3d LtLV0 = displacement ? RowMatX3d(LtL * V0) : RowMatX3d::Zero(nv, 3);
  const RowMatX3d KV0 = use_membrane ? RowMatX3d(K * V0) : RowMatX3d::Zero(nv, 3);

  GlobalFitResult result;
  result.V = mesh.V;
  MeshIndex::Options mio;
  mio.dynamic = true;
  MeshIndex index(result.V, mesh.F, mio);
  Eigen::SimplicialLDLT<SpMat> ldlt;
  bool analysed = false;
  double previous_energy = -1.0;
  double lambda = std::max(o.smoothness, o.smoothness_initial);
  double kappa = std::max(o.membrane, o.membrane_initial);
  const double kappa_start = kappa;
  // The share of the stiff start left at membrane weight k (see the options).
  auto stiff_share = [&](double k) {
    if (!(k > o.membrane) || !(kappa_start > o.membrane)) return 0.0;
    return std::pow((k - o.membrane) / (kappa_start - o.membrane), o.stiff_decay);
  };
  const double tau = o.huber_scale * diag;
  Eigen::VectorXd w(np);
  for (int iter = 0; iter < std::max(1, o.max_iterations); ++iter) {
    const auto t_iter = Clock::now();
    GlobalFitIteration it;
    it.smoothness = lambda;
    it.membrane = kappa;
    const double share = stiff_share(kappa);
    const ClosestPoints cp = index.closest_points(P);
    TriMesh current_mesh;
    current_mesh.V = result.V;
    current_mesh.F = mesh.F;
    const RowMatX3d FN = face_normals(current_mesh);
    it.before = summarise(cp.distance);
    if (iter == 0) result.initial = it.before;
    it.cutoff = std::max(o.outlier_min * diag,
                         o.outlier_factor * median_of(std::vector<double>(cp.distance.data(), cp.distance.data() + np)));
    double wsum = 0.0;
    for (int p = 0; p < np; ++p) {
      const double d = cp.distance[p];
      const int f = cp.face[p];
      double wp = 0.0;
      if (f >= 0 && d <= it.cutoff) {
        wp = d > tau ? tau / d : 1.0;
        for (int k = 0; k < 3; ++k)
          if (boundary_edge[f][k] && cp.bary(p, (k + 2) % 3) < 1e-9) wp = 0.0;
      }
      if (wp > 0.0 && PN.rows() > 0 && PN.row(p).squaredNorm() > 0.0 && PN.row(p).dot(FN.row(f)) < cos_max) wp = 0.0;
      if (wp > 0.0 && !near_opening.empty() && near_opening[f] &&
          (P.row(p) - cp.point.row(p)).dot(FN.row(f)) < -o.behind_opening * tau) {
        wp = 0.0;
        ++it.behind_openings;
      }
      w[p] = wp;
      wsum += wp;
      it.weighted_points += wp > 0.0;
    }
    if (wsum <= 0.0) throw ProcessingError("no scan point is close enough to the surface to fit it");
    const double s = nv / wsum;
    // Assemble A = s BᵀWB + λ LᵀL + Rest on the fixed pattern.
    double* a = A.valuePtr();
    const double* l = LtL.valuePtr();
    const double* r = Rest.valuePtr();
    const double* km = K.valuePtr();
    for (Eigen::Index k = 0; k < nnz; ++k) a[k] = lambda * l[k] + kappa * km[k] + r[k];
    RowMatX3d rhs = lambda * LtLV0 + kappa * KV0;
    for (const auto& e : stiff_edges) {
      const Eigen::RowVector3d d0 = V0.row(e[0]) - V0.row(e[1]);
      rhs.row(e[0]) += o.stiff_membrane * d0;
      rhs.row(e[1]) -= o.stiff_membrane * d0;
    }
    if (o.binding_term == BindingTerm::EdgeVector)
      for (const auto& e : o.binding_edges) {
        const Eigen::RowVector3d d0 = V0.row(e[0]) - V0.row(e[1]);
        rhs.row(e[0]) += o.binding * d0;
        rhs.row(e[1]) -= o.binding * d0;
      }
    for (int v = 0; v < nv; ++v) {
      rhs.row(v) += kEps * result.V.row(v);
      if (constrained[v] > 0.0) rhs.row(v) += o.constraint * mesh.V.row(v);
    }
    // Point targets: (1 − β) p + β p̂ (p̂ the point moved onto the normal
    // line of its projection).
    const double beta = o.point_to_plane;
    RowMatX3d T(np, 3);
    for (int p = 0; p < np; ++p) {
      if (w[p] <= 0.0) continue;
      const Eigen::RowVector3d q = cp.point.row(p);
      const Eigen::RowVector3d n = FN.row(cp.face[p]);
      const Eigen::RowVector3d d = P.row(p) - q;
      T.row(p) = q + (1.0 - beta) * d + beta * n.dot(d) * n;
    }
    // The points' share of the right-hand side for targets T.
    auto point_rhs = [&](const RowMatX3d& targets) {
      RowMatX3d out = RowMatX3d::Zero(nv, 3);
      for (int p = 0; p < np; ++p) {
        if (w[p] <= 0.0) continue;
        const int f = cp.face[p];
        const double ws = s * w[p];
        for (int i = 0; i < 3; ++i) out.row(mesh.F(f, i)) += ws * cp.bary(p, i) * targets.row(p);
      }
      return out;
    };
    for (int p = 0; p < np; ++p) {
      if (w[p] <= 0.0) continue;
      const int f = cp.face[p];
      const double ws = s * w[p];
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) a[slot[f][3 * i + j]] += ws * cp.bary(p, i) * cp.bary(p, j);
    }
    // Mesh → scan: each vertex towards the mean of its nearest usable points.
    RowMatX3d vt;
    Eigen::VectorXd vw;
    double s_sym = 0.0;
    if (symmetric) {
      vt = RowMatX3d::Zero(nv, 3);
      vw = Eigen::VectorXd::Zero(nv);
      const RowMatX3d VN = vertex_normals(current_mesh);
      const int k = o.mesh_to_scan_neighbours;
      const KnnResult knn = point_index->knn(result.V, k);
      double vwsum = 0.0;
      for (int v = 0; v < nv; ++v) {
        if (constrained[v] > 0.0 || vertex_ring[v].empty()) continue;
        if (!kept_by_planes(o.scan_clip_planes, result.V.row(v).transpose())) continue;
        const Eigen::RowVector3d nv_ = VN.row(v);
        if (nv_.squaredNorm() == 0.0) continue;
        double edge = 0.0;
        for (int u : vertex_ring[v]) edge += (result.V.row(u) - result.V.row(v)).norm();
        edge /= static_cast<double>(vertex_ring[v].size());
        Eigen::RowVector3d sum = Eigen::RowVector3d::Zero();
        int count = 0;
        for (Eigen::Index j = 0; j < knn.indices.cols(); ++j) {
          const int q = knn.indices(v, j);
          if (w[q] <= 0.0 || std::sqrt(knn.sq_distances(v, j)) > it.cutoff) continue;
          if (FN.row(cp.face[q]).dot(nv_) < cos_max) continue;
          sum += P.row(q);
          ++count;
        }
        if (count == 0) continue;
        const Eigen::RowVector3d t = sum / count;
        const Eigen::RowVector3d d = t - result.V.row(v);
        const double dn = nv_.dot(d);
        if ((d - dn * nv_).norm() > o.mesh_to_scan_tangential * edge) continue;
        const double dist = d.norm();
        const double wv = dist > tau ? tau / dist : 1.0;
        vw[v] = wv;
        vwsum += wv;
        vt.row(v) = result.V.row(v) + (1.0 - beta) * d + beta * dn * nv_;
        ++it.matched_vertices;
      }
      if (vwsum > 0.0) {
        s_sym = o.mesh_to_scan * nv / vwsum;
        for (int v = 0; v < nv; ++v) {
          if (vw[v] <= 0.0) continue;
          a[diag_slot[v]] += s_sym * vw[v];
          rhs.row(v) += s_sym * vw[v] * vt.row(v);
        }
      }
    }
    // Landmark constraints.
    // A landmark's weight relative to ω (its own, times the stiff start's factor).
    auto landmark_scale = [&](const SurfaceTarget& l) {
      return l.weight * (1.0 + (o.stiff_landmark_factor - 1.0) * l.anchor * share);
    };
    for (const SurfaceTarget& l : o.landmarks) {
      const int f = l.face;
      const double wl = o.landmark_weight * landmark_scale(l);
      for (int i = 0; i < 3; ++i) {
        if (l.along.squaredNorm() == 0.0) rhs.row(mesh.F(f, i)) += wl * l.bary[i] * l.target.transpose();
        for (int j = 0; j < 3; ++j) a[slot[f][3 * i + j]] += wl * l.bary[i] * l.bary[j];
      }
    }
    // The landmarks held along one direction: each pulled to its position
    // on `V` moved along the direction onto its target's plane.
    auto along_rhs = [&](const RowMatX3d& V) {
      RowMatX3d out = RowMatX3d::Zero(nv, 3);
      for (const SurfaceTarget& l : o.landmarks) {
        if (l.along.squaredNorm() == 0.0) continue;
        const Eigen::Vector3d u = l.along.normalized();
        Eigen::Vector3d q = Eigen::Vector3d::Zero();
        for (int i = 0; i < 3; ++i) q += l.bary[i] * V.row(mesh.F(l.face, i)).transpose();
        const Eigen::Vector3d t = q + u * u.dot(l.target - q);
        const double wl = o.landmark_weight * landmark_scale(l);
        for (int i = 0; i < 3; ++i) out.row(mesh.F(l.face, i)) += wl * l.bary[i] * t.transpose();
      }
      return out;
    };
    RowMatX3d X(nv, 3);
    Eigen::ConjugateGradient<SpMat, Eigen::Lower | Eigen::Upper> cg;
    if (o.solver == LinearSolver::Cholesky) {
      if (!analysed) {
        ldlt.analyzePattern(A);
        analysed = true;
      }
      ldlt.factorize(A);
      if (ldlt.info() != Eigen::Success) throw ProcessingError("the global fitting system could not be factorised");
    } else {
      cg.setTolerance(o.cg_tolerance);
      cg.setMaxIterations(o.cg_max_iterations);
      cg.compute(A);
    }
    auto solve = [&](const RowMatX3d& b, const RowMatX3d& guess) {
      for (int c = 0; c < 3; ++c)
        X.col(c) = o.solver == LinearSolver::Cholesky
                       ? Eigen::VectorXd(ldlt.solve(Eigen::VectorXd(b.col(c))))
                       : Eigen::VectorXd(cg.solveWithGuess(Eigen::VectorXd(b.col(c)), Eigen::VectorXd(guess.col(c))));
    };
    solve(rhs + point_rhs(T) + along_rhs(result.V), result.V);
    // Tangential release: each point's target moves to its foot at the
    // solution (same triangle and barycentrics) plus its normal offset, so
    // the data holds the surface along the normals only (the fixed point is
    // the point-to-plane minimiser); the factorisation is reused.
    const RowMatX3d T_held = o.tangential_release_steps > 0 && o.tangential_hold > 0.0 ? T : RowMatX3d();
    for (int r = 0; r < o.tangential_release_steps; ++r) {
      for (int p = 0; p < np; ++p) {
        if (w[p] <= 0.0) continue;
        const int f = cp.face[p];
        const Eigen::RowVector3d q = cp.bary(p, 0) * X.row(mesh.F(f, 0)) + cp.bary(p, 1) * X.row(mesh.F(f, 1)) +
                                     cp.bary(p, 2) * X.row(mesh.F(f, 2));
        const Eigen::RowVector3d n = FN.row(f);
        T.row(p) = q + n.dot(P.row(p) - q) * n;
        if (T_held.rows() > 0) T.row(p) = o.tangential_hold * T_held.row(p) + (1.0 - o.tangential_hold) * T.row(p);
      }
      const RowMatX3d guess = X;
      solve(rhs + point_rhs(T) + along_rhs(guess), guess);
    }
    if (!X.allFinite()) throw ProcessingError("the global fitting solve produced non-finite positions");
    result.V = X;
    // Energy at the fixed projections.
    for (int p = 0; p < np; ++p) {
      if (w[p] <= 0.0) continue;
      const int f = cp.face[p];
      const Eigen::RowVector3d q = cp.bary(p, 0) * X.row(mesh.F(f, 0)) + cp.bary(p, 1) * X.row(mesh.F(f, 1)) +
                                   cp.bary(p, 2) * X.row(mesh.F(f, 2));
      it.e_dist += s * w[p] * (q - T.row(p)).squaredNorm();
    }
    if (symmetric)
      for (int v = 0; v < nv; ++v)
        if (vw[v] > 0.0) it.e_mesh_to_scan += s_sym * vw[v] * (X.row(v) - vt.row(v)).squaredNorm();
    for (const SurfaceTarget& l : o.landmarks) {
      Eigen::Vector3d q = Eigen::Vector3d::Zero();
      for (int i = 0; i < 3; ++i) q += l.bary[i] * X.row(mesh.F(l.face, i)).transpose();
      const double d2 = l.along.squaredNorm() == 0.0 ? (q - l.target).squaredNorm()
                                                      : std::pow(l.along.normalized().dot(q - l.target), 2);
      it.e_landmark += landmark_scale(l) * d2;
    }
    it.e_smooth = displacement ? (L * (X - V0)).squaredNorm() : (L * X).squaredNorm();
    if (use_membrane)
      for (const auto& e : topo.edges)
        it.e_membrane += (X.row(e[0]) - X.row(e[1]) - V0.row(e[0]) + V0.row(e[1])).squaredNorm();
    const bool edge_vector = o.binding_term == BindingTerm::EdgeVector;
    for (const auto& e : o.binding_edges)
      it.e_binding += (X.row(e[0]) - X.row(e[1]) - (edge_vector ? RowMatX3d(V0.row(e[0]) - V0.row(e[1]))
                                                               : RowMatX3d::Zero(1, 3)))
                          .squaredNorm();
    for (int v : o.constrained_vertices) it.e_constraint += (X.row(v) - mesh.V.row(v)).squaredNorm();
    double e_stiff = 0.0;
    for (const auto& e : stiff_edges) e_stiff += (X.row(e[0]) - X.row(e[1]) - V0.row(e[0]) + V0.row(e[1])).squaredNorm();
    it.energy = it.e_dist + lambda * it.e_smooth + kappa * it.e_membrane + o.stiff_membrane * e_stiff + o.binding * it.e_binding + o.constraint * it.e_constraint +
                it.e_mesh_to_scan + o.landmark_weight * it.e_landmark;
    index.update_positions(result.V);
    it.seconds = seconds_since(t_iter);
    result.iterations.push_back(it);
    report_progress(o.reporter, "global fitting", static_cast<double>(iter + 1) / o.max_iterations);
    const bool lambda_final = lambda <= o.smoothness && kappa <= o.membrane;
    if (lambda_final && iter + 1 >= o.min_iterations && previous_energy > 0.0 &&
        std::abs(previous_energy - it.energy) <= o.tolerance * previous_energy) {
      result.converged = true;
      break;
    }
    previous_energy = lambda_final ? it.energy : -1.0;
    lambda = std::max(o.smoothness, 0.5 * lambda);
    kappa *= 0.5;
    if (kappa < std::max(o.membrane, o.membrane_initial / 64.0)) kappa = o.membrane;
  }
  result.final = summarise(index.closest_points(P).distance);
  result.seconds = seconds_since(t_start);
  return result;
}

}  // namespace headforge::fit
