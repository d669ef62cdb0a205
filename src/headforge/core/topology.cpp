#include "headforge/core/topology.h"

#include <algorithm>
#include <numeric>
#include <string>

#include "headforge/core/errors.h"

namespace headforge {

namespace {

struct HalfEdge {
  int lo, hi;    // sorted endpoints
  int face, k;   // face and local edge index
  bool forward;  // true if the face traverses lo -> hi
};

int find_root(std::vector<int>& parent, int x) {
  while (parent[x] != x) {
    parent[x] = parent[parent[x]];
    x = parent[x];
  }
  return x;
}

}  // namespace

int Topology::find_edge(int a, int b) const {
  if (a < 0 || b < 0 || a >= num_vertices || b >= num_vertices) return -1;
  for (int i = vertex_face_offsets[a]; i < vertex_face_offsets[a + 1]; ++i) {
    const int f = vertex_faces[i];
    for (int k = 0; k < 3; ++k) {
      const auto& e = edges[face_edges(f, k)];
      if ((e[0] == a && e[1] == b) || (e[0] == b && e[1] == a)) return face_edges(f, k);
    }
  }
  return -1;
}

Topology build_topology(const RowMatX3i& F, int nv) {
  Topology t;
  t.num_vertices = nv;
  t.num_faces = static_cast<int>(F.rows());
  if (nv < 0) throw InvalidInput("negative vertex count");
  const int nf = t.num_faces;
  for (int f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k)
      if (F(f, k) < 0 || F(f, k) >= nv)
        throw InvalidInput("face " + std::to_string(f) + " refers to vertex " + std::to_string(F(f, k)) +
                           " of " + std::to_string(nv));

  // ---- edges from sorted half-edges ----
  std::vector<HalfEdge> he;
  he.reserve(3 * static_cast<size_t>(std::max(nf, 0)));
  for (int f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = F(f, k), b = F(f, (k + 1) % 3);
      he.push_back({std::min(a, b), std::max(a, b), f, k, a < b});
    }
  std::sort(he.begin(), he.end(), [](const HalfEdge& x, const HalfEdge& y) {
    return x.lo != y.lo ? x.lo < y.lo : (x.hi != y.hi ? x.hi < y.hi : x.face < y.face);
  });
  t.face_edges.resize(nf, 3);
  for (size_t i = 0; i < he.size();) {
    size_t j = i;
    while (j < he.size() && he[j].lo == he[i].lo && he[j].hi == he[i].hi) ++j;
    const int e = static_cast<int>(t.edges.size());
    t.edges.push_back({he[i].lo, he[i].hi});
    const int count = static_cast<int>(j - i);
    t.edge_face_count.push_back(count);
    t.edge_faces.push_back({he[i].face, count > 1 ? he[i + 1].face : -1});
    if (count > 2) t.nonmanifold_edges.push_back(e);
    if (count == 2 && he[i].forward == he[i + 1].forward) ++t.inconsistently_oriented_edges;
    for (size_t q = i; q < j; ++q) t.face_edges(he[q].face, he[q].k) = e;
    i = j;
  }

  // ---- vertex -> faces ----
  t.vertex_face_offsets.assign(nv + 1, 0);
  for (int f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) ++t.vertex_face_offsets[F(f, k) + 1];
  std::partial_sum(t.vertex_face_offsets.begin(), t.vertex_face_offsets.end(), t.vertex_face_offsets.begin());
  t.vertex_faces.resize(t.vertex_face_offsets[nv]);
  {
    std::vector<int> fill(t.vertex_face_offsets.begin(), t.vertex_face_offsets.end() - 1);
    for (int f = 0; f < nf; ++f)
      for (int k = 0; k < 3; ++k) t.vertex_faces[fill[F(f, k)]++] = f;
  }

  // ---- ordered one-rings and vertex manifoldness ----
  t.vertex_is_boundary.assign(nv, 0);
  t.vertex_is_manifold.assign(nv, 1);
  for (size_t e = 0; e < t.edges.size(); ++e)
    if (t.edge_face_count[e] == 1) {
      t.vertex_is_boundary[t.edges[e][0]] = 1;
      t.vertex_is_boundary[t.edges[e][1]] = 1;
    }
  for (int e : t.nonmanifold_edges) {
    t.vertex_is_manifold[t.edges[e][0]] = 0;
    t.vertex_is_manifold[t.edges[e][1]] = 0;
  }
  t.ring_offsets.assign(nv + 1, 0);
  std::vector<std::vector<int>> rings(nv);
  std::vector<int> next_of, prev_of;  // per incident face: the vertices after/before v
  for (int v = 0; v < nv; ++v) {
    const int b = t.vertex_face_offsets[v], en = t.vertex_face_offsets[v + 1];
    const int deg = en - b;
    if (deg == 0) continue;
    next_of.resize(deg);
    prev_of.resize(deg);
    for (int i = 0; i < deg; ++i) {
      const int f = t.vertex_faces[b + i];
      int k = 0;
      while (F(f, k) != v) ++k;
      next_of[i] = F(f, (k + 1) % 3);
      prev_of[i] = F(f, (k + 2) % 3);
    }
    // For a ccw face (v, a, b), a precedes b counter-clockwise around v, and
    // the next face counter-clockwise is the one whose a equals this b. Walk
    // the fan that way; an open fan starts at the face without predecessor.
    std::vector<char> used(deg, 0);
    int start = 0;
    if (t.vertex_is_boundary[v]) {
      for (int i = 0; i < deg; ++i) {
        bool has_pred = false;
        for (int j = 0; j < deg && !has_pred; ++j) has_pred = (j != i && prev_of[j] == next_of[i]);
        if (!has_pred) {
          start = i;
          break;
        }
      }
    }
    std::vector<int>& r = rings[v];
    int cur = start, visited = 0, last = start;
    while (cur >= 0 && !used[cur]) {
      used[cur] = 1;
      ++visited;
      last = cur;
      r.push_back(next_of[cur]);
      int nxt = -1;
      for (int j = 0; j < deg; ++j)
        if (!used[j] && next_of[j] == prev_of[cur]) {
          nxt = j;
          break;
        }
      cur = nxt;
    }
    const bool closed_fan = prev_of[last] == next_of[start];
    if (visited != deg || closed_fan == static_cast<bool>(t.vertex_is_boundary[v])) {
      // several fans (or an inconsistent fan): a non-manifold vertex; list
      // every distinct neighbour once
      t.vertex_is_manifold[v] = 0;
      r.clear();
      for (int i = 0; i < deg; ++i) {
        r.push_back(next_of[i]);
        r.push_back(prev_of[i]);
      }
      std::sort(r.begin(), r.end());
      r.erase(std::unique(r.begin(), r.end()), r.end());
    } else if (!closed_fan) {
      r.push_back(prev_of[last]);
    }
  }
  for (int v = 0; v < nv; ++v) t.ring_offsets[v + 1] = t.ring_offsets[v] + static_cast<int>(rings[v].size());
  t.ring.reserve(t.ring_offsets[nv]);
  for (int v = 0; v < nv; ++v) t.ring.insert(t.ring.end(), rings[v].begin(), rings[v].end());
  for (int v = 0; v < nv; ++v)
    if (!t.vertex_is_manifold[v]) t.nonmanifold_vertices.push_back(v);

  // ---- boundary loops: follow boundary half-edges a -> b (face orientation) ----
  {
    std::vector<std::vector<int>> out(nv);  // boundary successors
    for (size_t e = 0; e < t.edges.size(); ++e) {
      if (t.edge_face_count[e] != 1) continue;
      const int f = t.edge_faces[e][0];
      int k = 0;
      while (t.face_edges(f, k) != static_cast<int>(e)) ++k;
      // the boundary half-edge is the missing twin: it runs opposite to the
      // face's traversal (surface on its right)
      out[F(f, (k + 1) % 3)].push_back(F(f, k));
    }
    std::vector<size_t> used(nv, 0);
    for (int v = 0; v < nv; ++v) {
      while (used[v] < out[v].size()) {
        std::vector<int> loop;
        int cur = v;
        while (used[cur] < out[cur].size()) {
          loop.push_back(cur);
          const int nxt = out[cur][used[cur]++];
          cur = nxt;
          if (cur == v) break;
        }
        if (!loop.empty()) t.boundary_loops.push_back(std::move(loop));
      }
    }
  }

  // ---- connected components (faces sharing a vertex) ----
  {
    std::vector<int> parent(nv);
    std::iota(parent.begin(), parent.end(), 0);
    for (int f = 0; f < nf; ++f)
      for (int k = 1; k < 3; ++k) {
        const int a = find_root(parent, F(f, 0)), b = find_root(parent, F(f, k));
        if (a != b) parent[a] = b;
      }
    std::vector<int> label(nv, -1);
    t.face_component.resize(nf);
    for (int f = 0; f < nf; ++f) {
      const int r = find_root(parent, F(f, 0));
      if (label[r] < 0) label[r] = t.num_components++;
      t.face_component[f] = label[r];
    }
  }
  return t;
}

void grow_by_rings(const Topology& topo, std::vector<char>& mark, int rings) {
  const int n = static_cast<int>(mark.size());
  for (int r = 0; r < rings; ++r) {
    std::vector<char> grown = mark;
    for (int v = 0; v < n; ++v)
      if (mark[static_cast<size_t>(v)])
        for (const int* q = topo.ring_begin(v); q != topo.ring_end(v); ++q) grown[static_cast<size_t>(*q)] = 1;
    mark.swap(grown);
  }
}

}  // namespace headforge
