#pragma once
// Meshes and reference helpers shared by the subdivision tests: spheres,
// a closed head-sized mesh with irregular valences 3..8, open variants, a
// self-intersection check, and OpenMesh's ModifiedButterflyT run on our own
// double arrays (never through files: its OFF reader rounds to float).
// OpenMesh's property containers trip GCC 12's -Wmaybe-uninitialized when
// inlined (value-initialised Vec3d in PropertyT::push_back): silence it for
// the translation units that use OpenMesh.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <OpenMesh/Tools/Subdivider/Uniform/ModifiedButterFlyT.hh>

#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <set>
#include <unordered_map>
#include <vector>

#include "headforge/core/geometry.h"
#include "headforge/core/topology.h"
#include "headforge/subdiv/butterfly.h"
#include "helpers.h"

namespace headforge::test {

struct OmTraits : public OpenMesh::DefaultTraits {
  typedef OpenMesh::Vec3d Point;
  typedef OpenMesh::Vec3d Normal;
};
using OmMesh = OpenMesh::TriMesh_ArrayKernelT<OmTraits>;

inline OmMesh to_openmesh(const TriMesh& m) {
  OmMesh om;
  std::vector<OmMesh::VertexHandle> vh(m.num_vertices());
  for (int v = 0; v < m.num_vertices(); ++v) vh[v] = om.add_vertex(OmMesh::Point(m.V(v, 0), m.V(v, 1), m.V(v, 2)));
  for (int f = 0; f < m.num_faces(); ++f) om.add_face(vh[m.F(f, 0)], vh[m.F(f, 1)], vh[m.F(f, 2)]);
  return om;
}

inline std::uint64_t edge_key(int a, int b) {
  if (a > b) std::swap(a, b);
  return (static_cast<std::uint64_t>(a) << 32) | static_cast<std::uint32_t>(b);
}

/// OpenMesh's Modified Butterfly on `m`, one level at a time, with its
/// vertices put in headforge's order at every level (OpenMesh numbers new
/// vertices by its own edge order; each new vertex is matched through the
/// two old vertices it is adjacent to, i.e. its parent edge). Returns the
/// positions of levels 1..levels in headforge's numbering.
inline std::vector<RowMatX3d> openmesh_butterfly_levels(const TriMesh& m, const subdiv::ButterflySubdivider& ours,
                                                        int levels) {
  OmMesh om = to_openmesh(m);
  std::vector<int> perm(m.num_vertices());  // OpenMesh index -> our index
  for (int v = 0; v < m.num_vertices(); ++v) perm[v] = v;
  std::vector<RowMatX3d> out;
  for (int i = 0; i < levels; ++i) {
    const subdiv::LevelTopology& t = ours.topology(i);
    std::unordered_map<std::uint64_t, int> edge_of;
    edge_of.reserve(2 * t.num_edges());
    for (int e = 0; e < t.num_edges(); ++e) edge_of[edge_key(t.edges[e][0], t.edges[e][1])] = e;
    const int nv_old = static_cast<int>(om.n_vertices());
    OpenMesh::Subdivider::Uniform::ModifiedButterflyT<OmMesh, double> sub;
    sub.attach(om);
    sub(1);
    sub.detach();
    const int nv_new = static_cast<int>(om.n_vertices());
    std::vector<int> next_perm(nv_new, -1);
    for (int v = 0; v < nv_old; ++v) next_perm[v] = perm[v];
    for (int v = nv_old; v < nv_new; ++v) {
      std::vector<int> olds;
      for (auto vv : om.vv_range(OmMesh::VertexHandle(v)))
        if (vv.idx() < nv_old) olds.push_back(vv.idx());
      if (olds.size() != 2) continue;  // leaves -1: the comparison fails loudly
      auto it = edge_of.find(edge_key(perm[olds[0]], perm[olds[1]]));
      if (it != edge_of.end()) next_perm[v] = t.num_vertices + it->second;
    }
    perm = next_perm;
    RowMatX3d V(nv_new, 3);
    V.setConstant(std::nan(""));
    for (int v = 0; v < nv_new; ++v) {
      if (perm[v] < 0 || perm[v] >= nv_new) continue;
      const auto p = om.point(OmMesh::VertexHandle(v));
      V.row(perm[v]) << p[0], p[1], p[2];
    }
    out.push_back(V);
  }
  return out;
}

/// Unit sphere from the icosahedron by `levels` midpoint splits projected to
/// the sphere (valences 5 and 6).
inline TriMesh icosphere(int levels) {
  TriMesh m = icosahedron();
  subdiv::LevelTopology t = subdiv::build_level_topology(m.F, m.num_vertices());
  for (int i = 0; i < levels; ++i) {
    RowMatX3d V(t.num_vertices + t.num_edges(), 3);
    V.topRows(t.num_vertices) = m.V;
    for (int e = 0; e < t.num_edges(); ++e)
      V.row(t.num_vertices + e) = (0.5 * (m.V.row(t.edges[e][0]) + m.V.row(t.edges[e][1]))).normalized();
    t = subdiv::refine_topology(t);
    m.V = V;
    m.F = t.F;
  }
  return m;
}

inline TriMesh octahedron() {
  TriMesh m;
  m.V.resize(6, 3);
  m.V << 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1;
  m.F.resize(8, 3);
  m.F << 0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4, 2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5;
  return m;
}

/// Flips interior edge (a, b) if the result stays a simple mesh; returns success.
inline bool flip_edge(TriMesh& m, const Topology& topo, int e) {
  if (topo.edge_face_count[e] != 2) return false;
  const int a = topo.edges[e][0], b = topo.edges[e][1];
  int f1 = topo.edge_faces[e][0], f2 = topo.edge_faces[e][1];
  auto third = [&](int f) {
    for (int k = 0; k < 3; ++k)
      if (m.F(f, k) != a && m.F(f, k) != b) return m.F(f, k);
    return -1;
  };
  // Orient: f1 holds a -> b.
  auto has_ab = [&](int f) {
    for (int k = 0; k < 3; ++k)
      if (m.F(f, k) == a && m.F(f, (k + 1) % 3) == b) return true;
    return false;
  };
  if (!has_ab(f1)) std::swap(f1, f2);
  const int c = third(f1), d = third(f2);
  if (c == d || topo.find_edge(c, d) >= 0) return false;
  if (topo.valence(a) <= 3 || topo.valence(b) <= 3) return false;
  // f1 = (a, b, c), f2 = (b, a, d); quad a, d, b, c counter-clockwise.
  m.F.row(f1) << a, d, c;
  m.F.row(f2) << d, b, c;
  return true;
}

/// A closed, head-sized (unit-scale) mesh with interior valences 3, 4, 5, 6,
/// 7 and 8: an icosphere with seeded random edge flips, stretched into an
/// egg with bumps.
inline TriMesh irregular_closed_mesh(unsigned seed = 7, int flips = 60) {
  TriMesh m = icosphere(2);
  std::mt19937 rng(seed);
  int done = 0;
  for (int attempt = 0; attempt < 20 * flips && done < flips; ++attempt) {
    const Topology topo = build_topology(m);
    std::uniform_int_distribution<int> pick(0, static_cast<int>(topo.edges.size()) - 1);
    if (flip_edge(m, topo, pick(rng))) ++done;
  }
  // Relax on the sphere (umbrella smoothing, reprojected) so that the flipped
  // connectivity gets well-shaped triangles again.
  for (int it = 0; it < 100; ++it) {
    const Topology topo = build_topology(m);
    RowMatX3d V2 = m.V;
    for (int v = 0; v < m.num_vertices(); ++v) {
      Eigen::RowVector3d c = Eigen::RowVector3d::Zero();
      for (const int* p = topo.ring_begin(v); p != topo.ring_end(v); ++p) c += m.V.row(*p);
      V2.row(v) = c.normalized();
    }
    m.V = V2;
  }
  std::uniform_real_distribution<double> noise(-0.01, 0.01);
  for (int v = 0; v < m.num_vertices(); ++v) {
    Eigen::Vector3d p = m.V.row(v).transpose();
    p = p.cwiseProduct(Eigen::Vector3d(0.8, 1.0, 0.9));
    p *= 1.0 + 0.1 * std::sin(3.0 * p.x()) * std::cos(2.0 * p.y()) + noise(rng);
    m.V.row(v) = p.transpose();
  }
  return m;
}

/// The mesh without the faces whose centroid has z > cut (an open surface).
inline TriMesh cut_open(const TriMesh& m, double cut) {
  std::vector<int> keep;
  for (int f = 0; f < m.num_faces(); ++f) {
    const double z = (m.V(m.F(f, 0), 2) + m.V(m.F(f, 1), 2) + m.V(m.F(f, 2), 2)) / 3.0;
    if (z <= cut) keep.push_back(f);
  }
  std::vector<int> remap(m.num_vertices(), -1);
  TriMesh out;
  out.F.resize(static_cast<int>(keep.size()), 3);
  int nv = 0;
  for (size_t i = 0; i < keep.size(); ++i)
    for (int k = 0; k < 3; ++k) {
      int& r = remap[m.F(keep[i], k)];
      if (r < 0) r = nv++;
      out.F(static_cast<int>(i), k) = r;
    }
  out.V.resize(nv, 3);
  for (int v = 0; v < m.num_vertices(); ++v)
    if (remap[v] >= 0) out.V.row(remap[v]) = m.V.row(v);
  return out;
}

inline std::set<int> valences_present(const TriMesh& m) {
  const Topology t = build_topology(m);
  std::set<int> s;
  for (int v = 0; v < m.num_vertices(); ++v) s.insert(t.valence(v));
  return s;
}

// ---- self-intersection check (separating-axis test, uniform grid) ----

inline bool triangles_intersect(const std::array<Eigen::Vector3d, 3>& A, const std::array<Eigen::Vector3d, 3>& B) {
  auto separated = [&](const Eigen::Vector3d& axis) {
    if (axis.squaredNorm() < 1e-30) return false;
    double amin = 1e300, amax = -1e300, bmin = 1e300, bmax = -1e300;
    for (int i = 0; i < 3; ++i) {
      const double a = axis.dot(A[i]), b = axis.dot(B[i]);
      amin = std::min(amin, a), amax = std::max(amax, a);
      bmin = std::min(bmin, b), bmax = std::max(bmax, b);
    }
    const double tol = 1e-12 * axis.norm();
    return amax < bmin + tol || bmax < amin + tol;
  };
  const Eigen::Vector3d na = (A[1] - A[0]).cross(A[2] - A[0]), nb = (B[1] - B[0]).cross(B[2] - B[0]);
  if (separated(na) || separated(nb)) return false;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      if (separated((A[(i + 1) % 3] - A[i]).cross(B[(j + 1) % 3] - B[j]))) return false;
  return true;
}

/// Number of pairs of triangles that share no vertex and intersect.
/// Per child face of level i+1 (face 4f+k is a child of face f), the cosine
/// between its unit normal and its parent's.
inline Eigen::VectorXd child_parent_normal_cosines(const subdiv::ButterflySubdivider& s, int i,
                                                   const RowMatX3d& coarse_V, const RowMatX3d& fine_V) {
  TriMesh coarse{}, fine{};
  coarse.V = coarse_V;
  coarse.F = s.faces(i);
  fine.V = fine_V;
  fine.F = s.faces(i + 1);
  const RowMatX3d nc = face_normals(coarse), nf = face_normals(fine);
  Eigen::VectorXd cosines(fine.num_faces());
  for (int f = 0; f < fine.num_faces(); ++f) cosines[f] = nf.row(f).dot(nc.row(f / 4));
  return cosines;
}

/// Child faces of level i+1 whose normal points against their parent's: 0
/// means subdivision step i flipped nothing.
inline int count_flipped_children(const subdiv::ButterflySubdivider& s, int i, const RowMatX3d& coarse_V,
                                  const RowMatX3d& fine_V) {
  return static_cast<int>((child_parent_normal_cosines(s, i, coarse_V, fine_V).array() <= 0.0).count());
}

inline int count_self_intersections(const TriMesh& m) {
  const int nf = m.num_faces();
  Aabb box = bounding_box(m.V);
  const double cell = std::max(1e-12, box.diagonal() / std::cbrt(std::max(1, nf)) * 1.5);
  std::unordered_map<std::uint64_t, std::vector<int>> grid;
  auto cell_of = [&](double x, double lo) { return static_cast<long>(std::floor((x - lo) / cell)); };
  std::vector<std::array<long, 6>> range(nf);
  for (int f = 0; f < nf; ++f) {
    Eigen::Vector3d lo = m.V.row(m.F(f, 0)), hi = lo;
    for (int k = 1; k < 3; ++k) {
      lo = lo.cwiseMin(m.V.row(m.F(f, k)).transpose());
      hi = hi.cwiseMax(m.V.row(m.F(f, k)).transpose());
    }
    for (int d = 0; d < 3; ++d) {
      range[f][d] = cell_of(lo[d], box.min[d]);
      range[f][3 + d] = cell_of(hi[d], box.min[d]);
    }
    for (long x = range[f][0]; x <= range[f][3]; ++x)
      for (long y = range[f][1]; y <= range[f][4]; ++y)
        for (long z = range[f][2]; z <= range[f][5]; ++z)
          grid[(static_cast<std::uint64_t>(x) * 73856093u) ^ (static_cast<std::uint64_t>(y) * 19349663u) ^
               (static_cast<std::uint64_t>(z) * 83492791u)]
              .push_back(f);
  }
  std::set<std::pair<int, int>> hits;
  for (const auto& kv : grid) {
    const auto& fs = kv.second;
    for (size_t i = 0; i < fs.size(); ++i)
      for (size_t j = i + 1; j < fs.size(); ++j) {
        const int f = std::min(fs[i], fs[j]), g = std::max(fs[i], fs[j]);
        bool share = false;
        for (int a = 0; a < 3; ++a)
          for (int b = 0; b < 3; ++b) share |= m.F(f, a) == m.F(g, b);
        if (share || hits.count({f, g})) continue;
        std::array<Eigen::Vector3d, 3> A, B;
        for (int k = 0; k < 3; ++k) {
          A[k] = m.V.row(m.F(f, k)).transpose();
          B[k] = m.V.row(m.F(g, k)).transpose();
        }
        if (triangles_intersect(A, B)) hits.insert({f, g});
      }
  }
  return static_cast<int>(hits.size());
}

}  // namespace headforge::test
