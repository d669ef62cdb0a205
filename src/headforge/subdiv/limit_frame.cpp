#include "headforge/subdiv/limit_frame.h"

#include <Eigen/Dense>
#include <omp.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <string>
#include <utility>

#include "headforge/core/errors.h"
#include "headforge/subdiv/large_buffers.h"

namespace headforge::subdiv {

namespace {

constexpr double kPi = 3.14159265358979323846;

int hex_distance(int q, int r) { return (std::abs(q) + std::abs(r) + std::abs(q + r)) / 2; }

struct MaskEntries {
  std::vector<int> cols;
  std::vector<double> w1, w2;
  void clear() {
    cols.clear();
    w1.clear();
    w2.clear();
  }
  void add(int v, double a, double b) {
    for (size_t i = 0; i < cols.size(); ++i)
      if (cols[i] == v) {
        w1[i] += a;
        w2[i] += b;
        return;
      }
    cols.push_back(v);
    w1.push_back(a);
    w2.push_back(b);
  }
};

/// Outgoing half-edges around an interior vertex, counter-clockwise.
void closed_fan(const LevelTopology& t, int v, std::vector<int>& out) {
  out.clear();
  int g = t.vertex_halfedge[v];
  for (int guard = 0; guard <= t.valence[v]; ++guard) {
    out.push_back(g);
    g = t.twin[LevelTopology::prev(g)];
    if (g == t.vertex_halfedge[v] || g < 0) break;
  }
}

MaskKind build_mask(const LevelTopology& t, const RegularMask& reg, double tension, int v, std::vector<int>& fan,
                    MaskEntries& m) {
  m.clear();
  const int h0 = t.vertex_halfedge[v];
  if (h0 < 0) return MaskKind::Isolated;

  if (t.twin[h0] < 0) {
    // Boundary: open fan p_0 .. p_k counter-clockwise, h0 = v -> p_0 on the boundary.
    std::vector<int> p;
    int g = h0, last = h0;
    for (int guard = 0; guard <= t.valence[v] + 1; ++guard) {
      p.push_back(t.to(g));
      last = g;
      const int pg = LevelTopology::prev(g);
      if (t.twin[pg] < 0) {
        p.push_back(t.from(pg));
        break;
      }
      g = t.twin[pg];
    }
    const int k = static_cast<int>(p.size()) - 1;
    const int p0 = p.front(), pk = p.back();
    if (t.cut_count[v] == 2) {
      const int hin = LevelTopology::prev(last);  // p_k -> v
      const int a = curve_vertex_after(t, h0), b = curve_vertex_before(t, hin);
      m.add(p0, 8.0 / 12.0, 0.0);
      m.add(pk, -8.0 / 12.0, 0.0);
      if (a >= 0) {
        m.add(a, -1.0 / 12.0, 0.0);
      } else {  // ghost 2 p0 − v
        m.add(p0, -2.0 / 12.0, 0.0);
        m.add(v, 1.0 / 12.0, 0.0);
      }
      if (b >= 0) {
        m.add(b, 1.0 / 12.0, 0.0);
      } else {  // ghost 2 pk − v
        m.add(pk, 2.0 / 12.0, 0.0);
        m.add(v, -1.0 / 12.0, 0.0);
      }
    } else {
      m.add(p0, 1.0, 0.0);
      m.add(pk, -1.0, 0.0);
    }
    if (k >= 2) {
      double total = 0.0;
      for (int j = 1; j < k; ++j) {
        const double s = std::sin(kPi * j / k);
        m.add(p[j], 0.0, s);
        total += s;
      }
      m.add(v, 0.0, -total);
    } else {
      m.add(p0, 0.0, 0.5);
      m.add(pk, 0.0, 0.5);
      m.add(v, 0.0, -1.0);
    }
    return MaskKind::Boundary;
  }

  closed_fan(t, v, fan);
  const int K = static_cast<int>(fan.size());
  auto fourier = [&](MaskKind kind) {
    for (int j = 0; j < K; ++j) m.add(t.to(fan[j]), std::cos(2.0 * kPi * j / K), std::sin(2.0 * kPi * j / K));
    return kind;
  };
  if (t.cut_count[v] > 0) return fourier(MaskKind::OneRing);  // crease vertex: both sides blended

  bool neighbours_regular = true, neighbours_plain = true;  // plain: not irregular-interior
  for (int g : fan) {
    const int p = t.to(g);
    const bool cut = t.cut_count[p] > 0;
    neighbours_regular &= !cut && t.valence[p] == 6;
    neighbours_plain &= cut || t.valence[p] == 6;
  }
  if (K == 6 && neighbours_regular) {
    // cos and sin of θ_j = jπ/3 and φ_j = θ_j + π/6.
    static const std::array<std::array<double, 4>, 6> trig = [] {
      std::array<std::array<double, 4>, 6> a{};
      for (int j = 0; j < 6; ++j) {
        const double th = kPi * j / 3.0, ph = th + kPi / 6.0;
        a[j] = {std::cos(th), std::sin(th), std::cos(ph), std::sin(ph)};
      }
      return a;
    }();
    for (int j = 0; j < 6; ++j) {
      const auto& c = trig[static_cast<size_t>(j)];
      const int g = fan[j];
      m.add(t.to(g), reg.ring * c[0], reg.ring * c[1]);
      int f = t.twin[g];  // p_j -> v
      for (int s = 0; s < 3; ++s) f = t.twin[LevelTopology::prev(f)];
      m.add(t.to(f), reg.far * c[0], reg.far * c[1]);
      const int across = t.to(LevelTopology::next(t.twin[LevelTopology::next(g)]));
      m.add(across, reg.across * c[2], reg.across * c[3]);
    }
    return MaskKind::Regular;
  }
  if (K < 3) return fourier(MaskKind::OneRing);
  if (K != 6 && neighbours_plain) return fourier(MaskKind::Extraordinary);
  // Fourier modes of the next level's one-ring: the stencils of the incident
  // edges. Exact for an extraordinary vertex (from the next level on its
  // ring map is the circulant one), one step closer to the limit otherwise.
  for (int j = 0; j < K; ++j) {
    const double c = std::cos(2.0 * kPi * j / K), s = std::sin(2.0 * kPi * j / K);
    for (const auto& e : edge_stencil(t, t.halfedge_edge[fan[j]], tension)) m.add(e.first, c * e.second, s * e.second);
  }
  return K != 6 ? MaskKind::Extraordinary : MaskKind::OneRing;
}

}  // namespace

RegularMask regular_tangent_mask(double w) {
  if (!std::isfinite(w)) throw InvalidInput("butterfly tension must be finite");
  // Regular triangular lattice in axial coordinates (q, r), position
  // q e1 + r e2 with e1 = (1, 0), e2 = (1/2, √3/2); the four-ring around the
  // origin is closed under one butterfly step.
  const int R = 4;
  std::map<std::pair<int, int>, int> index;
  std::vector<std::pair<int, int>> pts;
  for (int q = -R; q <= R; ++q)
    for (int r = -R; r <= R; ++r)
      if (hex_distance(q, r) <= R) {
        index[{q, r}] = static_cast<int>(pts.size());
        pts.push_back({q, r});
      }
  const int n = static_cast<int>(pts.size());
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(n, n);
  const int dir[6][2] = {{1, 0}, {0, 1}, {-1, 1}, {-1, 0}, {0, -1}, {1, -1}};
  auto add = [&](int row, int q, int r, double weight) {
    auto it = index.find({q, r});
    if (it == index.end()) throw ProcessingError("regular tangent mask: lattice neighbourhood is not closed");
    S(row, it->second) += weight;
  };
  for (int i = 0; i < n; ++i) {
    const int I = pts[i].first, J = pts[i].second;  // fine-lattice coordinates
    if (I % 2 == 0 && J % 2 == 0) {
      add(i, I / 2, J / 2, 1.0);
      continue;
    }
    int uq, ur;
    if (J % 2 == 0) {
      uq = 1, ur = 0;
    } else if (I % 2 == 0) {
      uq = 0, ur = 1;
    } else {
      uq = 1, ur = -1;
    }
    const int a0q = (I - uq) / 2, a0r = (J - ur) / 2, a1q = a0q + uq, a1r = a0r + ur;
    int k = 0;
    while (dir[k][0] != uq || dir[k][1] != ur) ++k;
    const int b0q = a0q + dir[(k + 1) % 6][0], b0r = a0r + dir[(k + 1) % 6][1];
    const int b1q = a0q + dir[(k + 5) % 6][0], b1r = a0r + dir[(k + 5) % 6][1];
    add(i, a0q, a0r, 0.5 - w);
    add(i, a1q, a1r, 0.5 - w);
    add(i, b0q, b0r, 0.125 + 2.0 * w);
    add(i, b1q, b1r, 0.125 + 2.0 * w);
    const double c = -1.0 / 16.0 - w;
    add(i, a1q + b0q - a0q, a1r + b0r - a0r, c);
    add(i, a0q + b0q - a1q, a0r + b0r - a1r, c);
    add(i, a1q + b1q - a0q, a1r + b1r - a0r, c);
    add(i, a0q + b1q - a1q, a0r + b1r - a1r, c);
    if (w != 0.0) {
      add(i, a0q - uq, a0r - ur, w);
      add(i, a1q + uq, a1r + ur, w);
    }
  }
  const Eigen::MatrixXd A = S.transpose() - 0.5 * Eigen::MatrixXd::Identity(n, n);
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeFullV);
  const Eigen::VectorXd sv = svd.singularValues();
  if (!(sv(n - 1) < 1e-10 && sv(n - 2) < 1e-10 && sv(n - 3) > 1e-6))
    throw InvalidInput("butterfly tension " + std::to_string(w) +
                       " gives no two-dimensional tangent eigenspace (eigenvalue 1/2); use a smaller |tension|");
  const Eigen::MatrixXd L = svd.matrixV().rightCols(2);
  Eigen::MatrixXd P(n, 2);
  for (int i = 0; i < n; ++i) {
    P(i, 0) = pts[i].first + 0.5 * pts[i].second;
    P(i, 1) = std::sqrt(3.0) / 2.0 * pts[i].second;
  }
  const Eigen::Matrix2d M = L.transpose() * P;
  const Eigen::MatrixXd Ln = L * M.inverse().transpose();
  RegularMask out;
  out.ring = Ln(index.at({1, 0}), 0);
  out.far = Ln(index.at({2, 0}), 0);
  out.across = Ln(index.at({1, 1}), 0) / std::cos(kPi / 6.0);
  // The mask must be the rotationally equivariant cos/sin pattern over the
  // two-ring and vanish elsewhere.
  double err = 0.0;
  for (int i = 0; i < n; ++i) {
    const double x = P(i, 0), y = P(i, 1), th = std::atan2(y, x);
    const int d = hex_distance(pts[i].first, pts[i].second);
    double coef = 0.0;
    if (d == 1) coef = out.ring;
    if (d == 2) coef = (pts[i].first % 2 == 0 && pts[i].second % 2 == 0) ? out.far : out.across;
    err = std::max(err, std::abs(Ln(i, 0) - coef * std::cos(th)) + std::abs(Ln(i, 1) - coef * std::sin(th)));
  }
  if (err > 1e-8) throw ProcessingError("regular tangent mask is not of the expected two-ring form");
  return out;
}

TangentMasks limit_tangent_masks(const LevelTopology& t, const RegularMask& regular, double tension, int first,
                                 int last) {
  if (last < 0) last = t.num_vertices;
  if (first < 0 || first > last || last > t.num_vertices) throw InvalidInput("tangent masks: vertex range out of bounds");
  const int rows = last - first;
  TangentMasks out;
  out.first_row = first;
  out.kind.resize(rows);
  out.offsets.assign(rows + 1, 0);
  // Each thread builds the masks of one contiguous block of rows into flat
  // buffers of its own (row sizes into offsets[r + 1]); then the offsets are
  // summed and every thread copies its block into place. The buffers are
  // large at level 3 (tens of MB) and prefaulted with huge pages
  // (large_buffers.h): first-touch page faults cost more than the masks.
  const int threads = rows > 20000 ? std::max(1, omp_get_max_threads()) : 1;
  std::vector<MaskEntries> block(static_cast<size_t>(threads));
#pragma omp parallel num_threads(threads)
  {
    const int id = omp_get_thread_num(), nt = omp_get_num_threads();
    const int r0 = static_cast<int>(static_cast<long long>(rows) * id / nt);
    const int r1 = static_cast<int>(static_cast<long long>(rows) * (id + 1) / nt);
    std::vector<int> fan;
    MaskEntries m;
    MaskEntries& mine = block[static_cast<size_t>(id)];
    const size_t expected = static_cast<size_t>(r1 - r0) * 18 + 64;  // a regular mask has 18 entries
    mine.cols.reserve(expected);
    mine.w1.reserve(expected);
    mine.w2.reserve(expected);
    detail::advise_huge_pages(mine.cols.data(), expected * sizeof(int));
    detail::advise_huge_pages(mine.w1.data(), expected * sizeof(double));
    detail::advise_huge_pages(mine.w2.data(), expected * sizeof(double));
    for (int r = r0; r < r1; ++r) {
      out.kind[r] = build_mask(t, regular, tension, first + r, fan, m);
      out.offsets[r + 1] = static_cast<int>(m.cols.size());
      mine.cols.insert(mine.cols.end(), m.cols.begin(), m.cols.end());
      mine.w1.insert(mine.w1.end(), m.w1.begin(), m.w1.end());
      mine.w2.insert(mine.w2.end(), m.w2.begin(), m.w2.end());
    }
#pragma omp barrier
#pragma omp single
    {
      for (int r = 0; r < rows; ++r) out.offsets[r + 1] += out.offsets[r];
      const size_t total = static_cast<size_t>(out.offsets[rows]);
      detail::resize_large(out.cols, total);
      detail::resize_large(out.w1, total);
      detail::resize_large(out.w2, total);
    }
    const size_t at = static_cast<size_t>(out.offsets[r0]);
    std::copy(mine.cols.begin(), mine.cols.end(), out.cols.begin() + static_cast<std::ptrdiff_t>(at));
    std::copy(mine.w1.begin(), mine.w1.end(), out.w1.begin() + static_cast<std::ptrdiff_t>(at));
    std::copy(mine.w2.begin(), mine.w2.end(), out.w2.begin() + static_cast<std::ptrdiff_t>(at));
  }
  return out;
}

LimitFrames limit_frames(const TriMesh& mesh, const LimitFrameOptions& options) {
  const LevelTopology t = build_level_topology(mesh.F, mesh.num_vertices(), options.creases);
  const TangentMasks masks = limit_tangent_masks(t, regular_tangent_mask(options.tension), options.tension);
  const int nv = mesh.num_vertices();
  LimitFrames f;
  f.t1.setZero(nv, 3);
  f.t2.setZero(nv, 3);
  f.n.setZero(nv, 3);
  f.kind = masks.kind;
  for (int v = 0; v < nv; ++v) {
    if (masks.kind[v] == MaskKind::Isolated) continue;
    Eigen::Vector3d a, b;
    mask_tangents(masks, v, mesh.V.data(), a, b);
    const Eigen::Vector3d n = mask_normal(masks, v, mesh.V.data());
    if (n.squaredNorm() == 0.0) {
      ++f.degenerate;
      continue;
    }
    const Eigen::Vector3d t1 = (a - a.dot(n) * n).normalized();
    f.n.row(v) = n.transpose();
    f.t1.row(v) = t1.transpose();
    f.t2.row(v) = n.cross(t1).transpose();
  }
  return f;
}

}  // namespace headforge::subdiv
