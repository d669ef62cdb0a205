#include "headforge/subdiv/butterfly.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <numeric>
#include <string>
#include <utility>

#include "headforge/core/errors.h"
#include "headforge/subdiv/large_buffers.h"

namespace headforge::subdiv {

namespace {

// ---------------------------------------------------------------------------
// Connectivity as plain arrays. Both the precomputed levels (LevelTopology)
// and the one-shot subdivision (butterfly_subdivide) read and refine the same
// arrays through these functions, so the rules and the numbering exist once.
// ---------------------------------------------------------------------------

/// Read-only view of one level: F row-major (from(h) = F[h]), twin, the edge
/// of every half-edge, one half-edge per edge, crease flags (null: none),
/// valences and cut counts.
struct Conn {
  const int* F;
  const int* twin;
  const int* hedge;
  const int* edge_he;
  const char* crease;
  const int* valence;
  const int* cut;

  static int next(int h) { return LevelTopology::next(h); }
  static int prev(int h) { return LevelTopology::prev(h); }
  int from(int h) const { return F[h]; }
  int to(int h) const { return F[next(h)]; }
  bool crease_edge(int e) const { return crease != nullptr && crease[e] != 0; }
  int sheet_twin(int h) const { return crease_edge(hedge[h]) ? -1 : twin[h]; }
};

Conn view(const LevelTopology& t) {
  return {t.F.data(),          t.twin.data(),
          t.halfedge_edge.data(), t.edge_halfedge.data(),
          t.edge_crease.empty() ? nullptr : t.edge_crease.data(),
          t.valence.data(),    t.cut_count.data()};
}

/// ZSS 1996 weights s_j (j = 0..K-1) of the K-stencil; the centre weight is 3/4.
void k_weights(int K, double* s) {
  if (K == 3) {
    s[0] = 5.0 / 12.0;
    s[1] = s[2] = -1.0 / 12.0;
  } else if (K == 4) {
    s[0] = 3.0 / 8.0;
    s[1] = s[3] = 0.0;
    s[2] = -1.0 / 8.0;
  } else if (K >= 5) {
    const double pi = 3.14159265358979323846;
    for (int j = 0; j < K; ++j) s[j] = (0.25 + std::cos(2.0 * pi * j / K) + 0.5 * std::cos(4.0 * pi * j / K)) / K;
  }
}

/// K-stencil weights for K = 3..max_valence in one flat table.
class KWeights {
 public:
  explicit KWeights(int max_valence) : offsets_(static_cast<size_t>(std::max(max_valence, 2)) + 2, 0) {
    for (int K = 0; K + 1 < static_cast<int>(offsets_.size()); ++K) offsets_[K + 1] = offsets_[K] + (K >= 3 ? K : 0);
    table_.resize(static_cast<size_t>(offsets_.back()));
    for (int K = 3; K + 1 < static_cast<int>(offsets_.size()); ++K) k_weights(K, table_.data() + offsets_[K]);
  }
  /// Weights s_0..s_{K-1}; K must be in 3..max_valence.
  const double* get(int K) const { return table_.data() + offsets_[K]; }

 private:
  std::vector<int> offsets_;
  std::vector<double> table_;
};

int max_valence(const int* valence, int nv) {
  int m = 0;
  for (int v = 0; v < nv; ++v) m = std::max(m, valence[v]);
  return m;
}

// For a cut half-edge h (a0 -> a1): the next vertex of the cut curve beyond
// a1 / before a0, or -1 where the curve does not continue uniquely.
int curve_after(const Conn& t, int h) {
  // Rotate clockwise around a1 = to(h), away from h, until the next cut edge.
  const int a1 = t.to(h);
  if (t.cut[a1] != 2) return -1;
  int g = Conn::next(h);
  for (int guard = 0; guard <= t.valence[a1]; ++guard) {
    const int tg = t.sheet_twin(g);
    if (tg < 0) return t.to(g);
    g = Conn::next(tg);
  }
  return -1;
}

int curve_before(const Conn& t, int h) {
  // Rotate counter-clockwise around a0 = from(h), away from h.
  const int a0 = t.from(h);
  if (t.cut[a0] != 2) return -1;
  int g = Conn::prev(h);
  for (int guard = 0; guard <= t.valence[a0]; ++guard) {
    const int tg = t.sheet_twin(g);
    if (tg < 0) return t.from(g);
    g = Conn::prev(tg);
  }
  return -1;
}

/// K-stencil of the interior vertex a = from(g0), ring starting at to(g0).
template <class Add>
inline void k_terms(const Conn& t, const KWeights& kw, int g0, double scale, Add& add) {
  const int a = t.from(g0);
  const int K = t.valence[a];
  if (K < 3) {  // a two-face pillow: no K-stencil, use the midpoint
    add(a, 0.5 * scale);
    add(t.to(g0), 0.5 * scale);
    return;
  }
  add(a, 0.75 * scale);
  const double* s = kw.get(K);
  int g = g0;
  for (int j = 0; j < K; ++j) {
    add(t.to(g), scale * s[j]);
    g = t.twin[Conn::prev(g)];  // next outgoing half-edge counter-clockwise
  }
}

/// A butterfly wing: the vertex across the edge of half-edge q (whose ends are
/// p and r; o is the third vertex of q's face), or the parallelogram
/// completion p + r − o when q's edge is cut.
template <class Add>
inline void wing(const Conn& t, int q, int o, double weight, Add& add) {
  const int tq = t.sheet_twin(q);
  if (tq >= 0) {
    add(t.to(Conn::next(tq)), weight);
  } else {
    add(t.from(q), weight);
    add(t.to(q), weight);
    add(o, -weight);
  }
}

/// The terms (vertex, weight) of the new vertex on edge e, in a fixed order
/// (a vertex may appear more than once). The rules of the file comment of
/// butterfly.h. With kSkipKStencils, edges with an interior extraordinary
/// end emit nothing and return false (their K-stencils are evaluated per
/// vertex by the one-shot path).
template <bool kSkipKStencils = false, class Add>
inline bool edge_terms(const Conn& t, const KWeights& kw, double w, int e, Add& add) {
  const int h = t.edge_he[e];
  const int a0 = t.from(h), a1 = t.to(h);
  const int th = t.sheet_twin(h);
  if (th < 0) {
    // Cut edge: four-point rule along the boundary / crease curve.
    add(a0, 9.0 / 16.0);
    add(a1, 9.0 / 16.0);
    const int y1 = curve_after(t, h);
    if (y1 >= 0) {
      add(y1, -1.0 / 16.0);
    } else {  // y1 = 2 a1 − a0
      add(a1, -2.0 / 16.0);
      add(a0, 1.0 / 16.0);
    }
    const int y0 = curve_before(t, h);
    if (y0 >= 0) {
      add(y0, -1.0 / 16.0);
    } else {  // y0 = 2 a0 − a1
      add(a0, -2.0 / 16.0);
      add(a1, 1.0 / 16.0);
    }
    return true;
  }

  const bool cut0 = t.cut[a0] > 0, cut1 = t.cut[a1] > 0;
  const bool irr0 = !cut0 && t.valence[a0] != 6;
  const bool irr1 = !cut1 && t.valence[a1] != 6;
  if (irr0 || irr1) {
    if constexpr (kSkipKStencils) return false;
    const double scale = (irr0 && irr1) ? 0.5 : 1.0;
    if (irr0) k_terms(t, kw, h, scale, add);
    if (irr1) k_terms(t, kw, th, scale, add);
    return true;
  }

  // 10-point butterfly (8-point for w = 0), wings completed across cuts.
  const int b0 = t.to(Conn::next(h));
  const int b1 = t.to(Conn::next(th));
  add(a0, 0.5 - w);
  add(a1, 0.5 - w);
  add(b0, 0.125 + 2.0 * w);
  add(b1, 0.125 + 2.0 * w);
  const double cw = -1.0 / 16.0 - w;
  wing(t, Conn::next(h), a0, cw, add);   // across (a1, b0)
  wing(t, Conn::prev(h), a1, cw, add);   // across (b0, a0)
  wing(t, Conn::next(th), a1, cw, add);  // across (a0, b1)
  wing(t, Conn::prev(th), a0, cw, add);  // across (b1, a1)
  if (w != 0.0) {
    // d points: the neighbour opposite the edge in a regular one-ring.
    if (!cut1 && t.valence[a1] == 6) {
      int g = th;
      for (int j = 0; j < 3; ++j) g = t.twin[Conn::prev(g)];
      add(t.to(g), w);
    } else {
      add(a1, 2.0 * w);
      add(a0, -w);
    }
    if (!cut0 && t.valence[a0] == 6) {
      int g = h;
      for (int j = 0; j < 3; ++j) g = t.twin[Conn::prev(g)];
      add(t.to(g), w);
    } else {
      add(a0, 2.0 * w);
      add(a1, -w);
    }
  }
  return true;
}

/// Upper bound of the number of distinct vertices of edge e's stencil.
int stencil_bound(const Conn& t, int e, double w) {
  const int h = t.edge_he[e];
  if (t.sheet_twin(h) < 0) return 4;
  const int a0 = t.from(h), a1 = t.to(h);
  const bool irr0 = t.cut[a0] == 0 && t.valence[a0] != 6;
  const bool irr1 = t.cut[a1] == 0 && t.valence[a1] != 6;
  if (irr0 || irr1) return (irr0 ? t.valence[a0] + 1 : 0) + (irr1 ? t.valence[a1] + 1 : 0) + 2;
  return w != 0.0 ? 10 : 8;
}

/// (vertex, weight) pairs of one stencil, merging repeated vertices; the
/// storage is reused from edge to edge.
class Entries {
 public:
  Entries() : v_(32), w_(32) {}
  void clear() { n_ = 0; }
  size_t size() const { return n_; }
  int vertex(size_t i) const { return v_[i]; }
  double weight(size_t i) const { return w_[i]; }
  void operator()(int v, double w) {
    for (size_t i = 0; i < n_; ++i)
      if (v_[i] == v) {
        w_[i] += w;
        return;
      }
    if (n_ == v_.size()) {
      v_.resize(2 * n_);
      w_.resize(2 * n_);
    }
    v_[n_] = v;
    w_[n_] = w;
    ++n_;
  }

 private:
  std::vector<int> v_;
  std::vector<double> w_;
  size_t n_ = 0;
};

// ---------------------------------------------------------------------------
// Level-0 connectivity from a face list, in O(#F) with no sorting beyond the
// few neighbours of one vertex: outgoing half-edges per vertex (CSR), twins
// by looking up the reverse half-edge among the far end's outgoing ones, then
// edges numbered by (lower, higher) endpoint, which is the numbering of
// core/topology.h (level-0 edge e is the same edge there).
// ---------------------------------------------------------------------------

void check_faces(const int* F, int nf, int nv) {
  if (nv < 0) throw InvalidInput("negative vertex count");
  for (int f = 0; f < nf; ++f) {
    const int a = F[3 * f], b = F[3 * f + 1], c = F[3 * f + 2];
    for (int v : {a, b, c})
      if (v < 0 || v >= nv)
        throw InvalidInput("face " + std::to_string(f) + " refers to vertex " + std::to_string(v) + " of " +
                           std::to_string(nv));
    if (a == b || b == c || c == a)
      throw InvalidInput("face " + std::to_string(f) + " repeats a vertex; subdivision needs proper triangles");
  }
}

/// Outgoing half-edges of every vertex, ascending: entries off[v] ..
/// off[v+1]-1 hold the half-edge he (v -> to) and the half-edge `in`
/// (third -> v) of the same face.
struct VertexOut {
  struct Entry {
    int he, to, in, third;
  };
  std::unique_ptr<int[]> off;
  std::unique_ptr<Entry[]> e;
  int out_begin(int v) const { return off[v]; }
  int out_end(int v) const { return off[v + 1]; }
};

VertexOut outgoing(const int* F, int nf, int nv) {
  VertexOut o;
  const size_t nh = 3 * static_cast<size_t>(nf);
  o.off.reset(new int[static_cast<size_t>(nv) + 1]());
  o.e.reset(new VertexOut::Entry[nh]);
  for (size_t h = 0; h < nh; ++h) ++o.off[F[h] + 1];
  for (int v = 0; v < nv; ++v) o.off[v + 1] += o.off[v];
  std::unique_ptr<int[]> fill(new int[static_cast<size_t>(nv)]);
  std::copy_n(o.off.get(), nv, fill.get());
  for (int f = 0; f < nf; ++f) {
    const int* c = F + 3 * static_cast<size_t>(f);
    for (int k = 0; k < 3; ++k) {
      const int k1 = k == 2 ? 0 : k + 1, k2 = k == 0 ? 2 : k - 1;
      o.e[fill[c[k]]++] = {3 * f + k, c[k1], 3 * f + k2, c[k2]};
    }
  }
  return o;
}

/// Where the edges of the new level-0 connectivity go: one half-edge per
/// edge, whether it runs from the edge's first (lower) end, and optionally the
/// endpoint pairs.
struct EdgeArrays {
  int* edge_he;
  char* forward;
  std::array<int, 2>* edges;  // or null
};

[[noreturn]] void throw_repeated_edge(const VertexOut& o, int a, int b) {
  // a -> b is used by two triangles; with b -> a as well the edge has three.
  bool reverse = false;
  for (int q = o.out_begin(b); q < o.out_end(b); ++q) reverse |= o.e[q].to == a;
  const std::string edge = "(" + std::to_string(std::min(a, b)) + ", " + std::to_string(std::max(a, b)) + ")";
  if (reverse) throw InvalidInput("subdivision needs an edge-manifold mesh: edge " + edge + " is shared by more than two triangles");
  throw InvalidInput("subdivision needs consistently oriented triangles: edge " + edge + " is used twice in one direction");
}

/// Level-0 connectivity in one pass over the vertices in ascending order.
/// At vertex v, its outgoing and incoming half-edges are indexed by their
/// other end, so twins are found and the fan is walked in O(1) per step; the
/// edges to higher neighbours are numbered by (lower, higher) end, which is
/// the numbering of core/topology.h, each with its lowest half-edge. Also
/// the valence, cut count (boundary edges) and, when not null, one outgoing
/// half-edge (the boundary one on the border) of every vertex. Edge arrays
/// need room for 3#F edges. Returns #E. Throws InvalidInput for edges with
/// more than two triangles, inconsistent orientation and vertices whose
/// triangles do not form one fan.
int link_level0(const int* F, int nv, const VertexOut& o, int* twin, int* hedge, const EdgeArrays& ea, int* valence,
                int* cut, int* vertex_he) {
  int ne = 0;
  // During v's turn: the entry of v's outgoing / incoming half-edge by
  // neighbour, else -1.
  std::unique_ptr<int[]> out_of(new int[static_cast<size_t>(nv)]), in_of(new int[static_cast<size_t>(nv)]);
  std::fill_n(out_of.get(), nv, -1);
  std::fill_n(in_of.get(), nv, -1);
  struct Near {
    int n, a, b;  // higher neighbour, the edge's half-edges (b = -1 on the boundary)
  };
  int max_degree = 0;
  for (int v = 0; v < nv; ++v) max_degree = std::max(max_degree, o.out_end(v) - o.out_begin(v));
  std::vector<Near> near(2 * static_cast<size_t>(max_degree));
  for (int v = 0; v < nv; ++v) {
    const int ob = o.out_begin(v), oe = o.out_end(v);
    for (int k = ob; k < oe; ++k) {
      if (out_of[o.e[k].to] >= 0) throw_repeated_edge(o, v, o.e[k].to);
      out_of[o.e[k].to] = k;
    }
    int count = 0;
    for (int k = ob; k < oe; ++k) {
      const int c = o.e[k].third;  // o.e[k].in runs c -> v
      if (in_of[c] >= 0) throw_repeated_edge(o, c, v);
      in_of[c] = k;
      const int q = out_of[c];
      const int g = q >= 0 ? o.e[q].he : -1;
      twin[o.e[k].in] = g;
      if (g >= 0) twin[g] = o.e[k].in;
      if (c > v) near[count++] = {c, o.e[k].in, g};
    }
    int start = ob, border = 0;
    for (int k = ob; k < oe; ++k)
      if (in_of[o.e[k].to] < 0) {  // boundary half-edge out of v
        twin[o.e[k].he] = -1;
        start = k;
        ++border;
        if (o.e[k].to > v) near[count++] = {o.e[k].to, o.e[k].he, -1};
      }
    // The fan: walk counter-clockwise from the boundary half-edge (or any);
    // after v -> b the next outgoing half-edge leads to the face's third vertex.
    const int deg = oe - ob;
    bool manifold = border <= 1;
    if (deg > 0 && manifold) {
      int k = start, visited = 0;
      do {
        ++visited;
        k = out_of[o.e[k].third];
      } while (k >= 0 && k != start && visited <= deg);
      manifold = visited == deg && (border == 1 ? k < 0 : k == start);
    }
    if (!manifold)
      throw InvalidInput("subdivision needs a vertex-manifold mesh: the triangles at vertex " + std::to_string(v) +
                         " form more than one fan");
    valence[v] = deg + border;
    cut[v] = 2 * border;
    if (vertex_he) vertex_he[v] = deg > 0 ? o.e[start].he : -1;
    for (int k = ob; k < oe; ++k) {
      out_of[o.e[k].to] = -1;
      in_of[o.e[k].third] = -1;
    }
    for (int i = 1; i < count; ++i)  // insertion sort: a handful of entries
      for (int j = i; j > 0 && near[j - 1].n > near[j].n; --j) std::swap(near[j - 1], near[j]);
    for (int i = 0; i < count; ++i) {
      const Near& x = near[i];
      const int rep = x.b >= 0 ? std::min(x.a, x.b) : x.a;
      hedge[x.a] = ne;
      if (x.b >= 0) hedge[x.b] = ne;
      ea.edge_he[ne] = rep;
      ea.forward[ne] = F[rep] == v;
      if (ea.edges) ea.edges[ne] = {v, x.n};
      ++ne;
    }
  }
  return ne;
}

/// Marks the crease edges (vertex pairs that must be edges) and counts them
/// in the cut counts of their ends.
void mark_creases(const std::vector<std::array<int, 2>>& creases, int nv, const int* F, const VertexOut& o,
                  const int* twin, const int* hedge, char* crease, int* cut) {
  for (const auto& c : creases) {
    int h = -1;
    if (c[0] >= 0 && c[1] >= 0 && c[0] < nv && c[1] < nv) {
      for (int k = o.out_begin(c[0]); k < o.out_end(c[0]) && h < 0; ++k)
        if (o.e[k].to == c[1]) h = o.e[k].he;
      for (int k = o.out_begin(c[1]); k < o.out_end(c[1]) && h < 0; ++k)
        if (o.e[k].to == c[0]) h = o.e[k].he;
    }
    if (h < 0)
      throw InvalidInput("crease (" + std::to_string(c[0]) + ", " + std::to_string(c[1]) + ") is not an edge of the mesh");
    const int e = hedge[h];
    if (crease[e]) continue;
    crease[e] = 1;
    if (twin[h] >= 0) {  // boundary edges are counted already
      ++cut[F[h]];
      ++cut[F[LevelTopology::next(h)]];
    }
  }
}

// ---------------------------------------------------------------------------
// Refinement (1-to-4 split). Face 4f + k (k < 3) is the corner triangle at
// F(f,k), 4f + 3 the middle one; edge e splits into 2e (at its first end)
// and 2e + 1, the interior edges of face f are 2#E + 3f + k; the new vertex
// of edge e is #V + e.
// ---------------------------------------------------------------------------

/// Faces of the next level into Fout (12#F ints).
void refine_faces(const int* F, const int* hedge, int nf, int nv, int* Fout) {
#pragma omp parallel for schedule(static) if (nf > 20000)
  for (int f = 0; f < nf; ++f) {
    int v[3], m[3];
    for (int k = 0; k < 3; ++k) {
      v[k] = F[3 * f + k];
      m[k] = nv + hedge[3 * f + k];
    }
    int* c = Fout + 12 * static_cast<size_t>(f);
    for (int k = 0; k < 3; ++k) {
      c[3 * k] = v[k];
      c[3 * k + 1] = m[k];
      c[3 * k + 2] = m[(k + 2) % 3];
      c[9 + k] = m[k];
    }
  }
}

/// Mutable arrays of one level, with room for the next one.
struct ConnArrays {
  int* F;         // 3#F   -> 12#F
  int* twin;      // 3#F   -> 12#F
  int* hedge;     // 3#F   -> 12#F
  int* edge_he;   // #E    -> 2#E + 3#F
  char* forward;  // #E    -> 2#E + 3#F: edge_he[e] runs from the edge's first end
  char* crease;   // #E    -> 2#E + 3#F, or null
  int* valence;   // #V    -> #V + #E
  int* cut;       // #V    -> #V + #E
};

/// Replaces level (nv, nf, ne) by the next level in the same arrays. Every
/// entry of the next level is derived from entries of its parent face or
/// edge at a lower or equal index, so faces and edges are processed from the
/// last to the first.
void refine_in_place(const ConnArrays& a, int nv, int nf, int ne) {
  // New vertices: valence 6 inside, 4 on the border; two cut edges on cuts.
  for (int e = 0; e < ne; ++e) {
    const int h = a.edge_he[e];
    a.valence[nv + e] = a.twin[h] < 0 ? 4 : 6;
    a.cut[nv + e] = (a.twin[h] < 0 || (a.crease && a.crease[e])) ? 2 : 0;
  }
  for (int f = nf - 1; f >= 0; --f) {
    int v[3], m[3], e[3], tw[3];
    bool first_end[3];  // v[k] is the first end of edge e[k]
    for (int k = 0; k < 3; ++k) {
      const int h = 3 * f + k;
      v[k] = a.F[h];
      e[k] = a.hedge[h];
      tw[k] = a.twin[h];
      m[k] = nv + e[k];
      first_end[k] = (a.edge_he[e[k]] == h) == (a.forward[e[k]] != 0);
    }
    const int mid = 4 * f + 3;
    for (int k = 0; k < 3; ++k) {
      const int c = 4 * f + k, k1 = (k + 1) % 3, k2 = (k + 2) % 3;
      a.F[3 * c] = v[k];
      a.F[3 * c + 1] = m[k];
      a.F[3 * c + 2] = m[k2];
      a.F[3 * mid + k] = m[k];
      // Interior edge m_k — m_{k+2}: corner half-edge 1 and middle half-edge k+2.
      const int ie = 2 * ne + 3 * f + k;
      a.twin[3 * c + 1] = 3 * mid + k2;
      a.twin[3 * mid + k2] = 3 * c + 1;
      a.hedge[3 * c + 1] = ie;
      a.hedge[3 * mid + k2] = ie;
      a.edge_he[ie] = 3 * c + 1;
      a.forward[ie] = 1;
      if (a.crease) a.crease[ie] = 0;
      // Halves of the old half-edge v_k -> v_{k+1}.
      const int first = 3 * c, second = 3 * (4 * f + k1) + 2;
      a.hedge[first] = first_end[k] ? 2 * e[k] : 2 * e[k] + 1;
      a.hedge[second] = first_end[k] ? 2 * e[k] + 1 : 2 * e[k];
      if (tw[k] < 0) {
        a.twin[first] = -1;
        a.twin[second] = -1;
      } else {
        const int g = tw[k] / 3, l = tw[k] % 3;
        a.twin[first] = 3 * (4 * g + (l + 1) % 3) + 2;
        a.twin[second] = 3 * (4 * g + l);
      }
    }
  }
  for (int e = ne - 1; e >= 0; --e) {
    const int h = a.edge_he[e], f = h / 3, k = h % 3;
    const char fw = a.forward[e];
    const char cr = a.crease ? a.crease[e] : 0;
    const int first = 3 * (4 * f + k), second = 3 * (4 * f + (k + 1) % 3) + 2;
    // Both halves keep the parent's direction relative to their first end.
    a.edge_he[a.hedge[first]] = first;
    a.edge_he[a.hedge[second]] = second;
    a.forward[2 * e] = fw;
    a.forward[2 * e + 1] = fw;
    if (a.crease) {
      a.crease[2 * e] = cr;
      a.crease[2 * e + 1] = cr;
    }
  }
}

}  // namespace

int curve_vertex_after(const LevelTopology& t, int h) { return curve_after(view(t), h); }
int curve_vertex_before(const LevelTopology& t, int h) { return curve_before(view(t), h); }

std::vector<std::pair<int, double>> edge_stencil(const LevelTopology& t, int e, double tension) {
  if (e < 0 || e >= t.num_edges()) throw InvalidInput("edge_stencil: edge " + std::to_string(e) + " out of range");
  const int h = t.edge_halfedge[e];
  const KWeights kw(std::max(t.valence[t.from(h)], t.valence[t.to(h)]));
  Entries s;
  edge_terms(view(t), kw, tension, e, s);
  std::vector<std::pair<int, double>> out(s.size());
  for (size_t i = 0; i < s.size(); ++i) out[i] = {s.vertex(i), s.weight(i)};
  return out;
}

LevelTopology build_level_topology(const RowMatX3i& F, int nv, const std::vector<std::array<int, 2>>& creases) {
  const int nf = static_cast<int>(F.rows());
  check_faces(F.data(), nf, nv);
  const VertexOut o = outgoing(F.data(), nf, nv);
  LevelTopology t;
  t.num_vertices = nv;
  t.F = F;
  const size_t nh = 3 * static_cast<size_t>(nf);
  t.twin.resize(nh);
  t.halfedge_edge.resize(nh);
  t.edge_halfedge.resize(nh);
  t.edges.resize(nh);
  std::vector<char> forward(nh);
  t.valence.resize(nv);
  t.cut_count.resize(nv);
  t.vertex_halfedge.resize(nv);
  const int ne = link_level0(t.F.data(), nv, o, t.twin.data(), t.halfedge_edge.data(),
                             {t.edge_halfedge.data(), forward.data(), t.edges.data()}, t.valence.data(),
                             t.cut_count.data(), t.vertex_halfedge.data());
  t.edge_halfedge.resize(ne);
  t.edges.resize(ne);
  t.edge_crease.assign(ne, 0);
  mark_creases(creases, nv, t.F.data(), o, t.twin.data(), t.halfedge_edge.data(), t.edge_crease.data(),
               t.cut_count.data());
  return t;
}

LevelTopology refine_topology(const LevelTopology& t, bool faces_only) {
  const int nv = t.num_vertices, nf = t.num_faces(), ne = t.num_edges();
  using detail::resize_large;
  LevelTopology r;
  r.num_vertices = nv + ne;
  resize_large(r.F, 4 * static_cast<Eigen::Index>(nf), 3);
  if (faces_only) {
    refine_faces(t.F.data(), t.halfedge_edge.data(), nf, nv, r.F.data());
    return r;
  }
  const size_t nh = 3 * static_cast<size_t>(nf);
  const size_t ne2 = 2 * static_cast<size_t>(ne) + nh;
  resize_large(r.twin, 4 * nh);
  resize_large(r.halfedge_edge, 4 * nh);
  resize_large(r.edge_halfedge, ne2);
  resize_large(r.edge_crease, ne2);
  resize_large(r.valence, static_cast<size_t>(nv + ne));
  resize_large(r.cut_count, static_cast<size_t>(nv + ne));
  std::copy_n(t.F.data(), nh, r.F.data());
  std::copy_n(t.twin.data(), nh, r.twin.data());
  std::copy_n(t.halfedge_edge.data(), nh, r.halfedge_edge.data());
  std::copy_n(t.edge_halfedge.data(), ne, r.edge_halfedge.data());
  std::copy_n(t.edge_crease.data(), ne, r.edge_crease.data());
  std::copy_n(t.valence.data(), nv, r.valence.data());
  std::copy_n(t.cut_count.data(), nv, r.cut_count.data());
  std::vector<char> forward(ne2);
  for (int e = 0; e < ne; ++e) forward[e] = t.from(t.edge_halfedge[e]) == t.edges[e][0];
  refine_in_place({r.F.data(), r.twin.data(), r.halfedge_edge.data(), r.edge_halfedge.data(), forward.data(),
                   r.edge_crease.data(), r.valence.data(), r.cut_count.data()},
                  nv, nf, ne);
  resize_large(r.edges, ne2);
  for (size_t e = 0; e < ne2; ++e) {
    const int h = r.edge_halfedge[e], a = r.from(h), b = r.to(h);
    r.edges[e] = forward[e] ? std::array<int, 2>{a, b} : std::array<int, 2>{b, a};
  }
  resize_large(r.vertex_halfedge, static_cast<size_t>(nv + ne));
  for (int v = 0; v < nv; ++v) {
    const int h = t.vertex_halfedge[v];
    r.vertex_halfedge[v] = h < 0 ? -1 : 3 * (4 * (h / 3) + h % 3);
  }
  for (int e = 0; e < ne; ++e) {
    const int h = t.edge_halfedge[e];
    r.vertex_halfedge[nv + e] = 3 * (4 * (h / 3) + (h % 3 + 1) % 3) + 2;
  }
  return r;
}

SparseRows butterfly_stencils(const LevelTopology& t, double tension) {
  if (!std::isfinite(tension)) throw InvalidInput("butterfly tension must be finite");
  const int ne = t.num_edges();
  const Conn c = view(t);
  const KWeights kw(max_valence(t.valence.data(), t.num_vertices));

  // Room for each stencil from a cheap upper bound, one pass computing the
  // stencils into their slots, then an in-place compaction (entries only
  // move towards the front), so the stencils are computed once and the
  // arrays allocated once.
  SparseRows out;
  std::vector<int> bound;
  detail::resize_large(bound, static_cast<size_t>(ne) + 1);
  bound[0] = 0;
  for (int e = 0; e < ne; ++e) bound[e + 1] = stencil_bound(c, e, tension);
  std::partial_sum(bound.begin(), bound.end(), bound.begin());
  detail::resize_large(out.cols, static_cast<size_t>(bound[ne]));
  detail::resize_large(out.weights, static_cast<size_t>(bound[ne]));
  detail::resize_large(out.offsets, static_cast<size_t>(ne) + 1);
  out.offsets[0] = 0;
#pragma omp parallel if (ne > 20000)
  {
    Entries s;
#pragma omp for schedule(static)
    for (int e = 0; e < ne; ++e) {
      s.clear();
      edge_terms(c, kw, tension, e, s);
      const int o = bound[e];
      for (size_t i = 0; i < s.size(); ++i) {
        out.cols[o + i] = s.vertex(i);
        out.weights[o + i] = s.weight(i);
      }
      out.offsets[e + 1] = static_cast<int>(s.size());
    }
  }
  int pos = 0;
  for (int e = 0; e < ne; ++e) {
    const int n = out.offsets[e + 1];
    if (pos != bound[e]) {
      std::copy_n(out.cols.begin() + bound[e], n, out.cols.begin() + pos);
      std::copy_n(out.weights.begin() + bound[e], n, out.weights.begin() + pos);
    }
    pos += n;
    out.offsets[e + 1] = pos;
  }
  out.cols.resize(pos);
  out.weights.resize(pos);
  return out;
}

void apply_stencils(const SparseRows& s, const RowMatX3d& V, RowMatX3d& out) {
  const Eigen::Index nv = V.rows();
  const int rows = s.rows();
  if (out.rows() != nv + rows) detail::resize_large(out, nv + rows, 3);
  out.topRows(nv) = V;
  const double* in = V.data();
  double* o = out.data() + 3 * nv;
#pragma omp parallel for schedule(static) if (rows > 20000)
  for (int r = 0; r < rows; ++r) stencil_row(s, r, in, o + 3 * static_cast<size_t>(r));
}

ButterflySubdivider::ButterflySubdivider(const RowMatX3i& F, int num_vertices, int levels,
                                         const ButterflyOptions& options)
    : tension_(options.tension) {
  if (levels < 0) throw InvalidInput("subdivision levels must be ≥ 0, got " + std::to_string(levels));
  if (!std::isfinite(options.tension)) throw InvalidInput("butterfly tension must be finite");
  levels_.resize(levels + 1);
  levels_[0].topology = build_level_topology(F, num_vertices, options.creases);
  for (int i = 0; i < levels; ++i) {
    levels_[i].stencils = butterfly_stencils(levels_[i].topology, tension_);
    levels_[i + 1].topology = refine_topology(levels_[i].topology, options.finest_faces_only && i + 1 == levels);
  }
}

std::array<int, 2> ButterflySubdivider::parent_edge(int i, int v) const {
  if (i < 1 || i > levels()) throw InvalidInput("parent_edge: level " + std::to_string(i) + " out of range");
  const LevelTopology& t = topology(i - 1);
  const int e = v - t.num_vertices;
  if (e < 0 || e >= t.num_edges()) throw InvalidInput("parent_edge: vertex " + std::to_string(v) + " is not new at level " + std::to_string(i));
  return t.edges[e];
}

void ButterflySubdivider::step(int i, const RowMatX3d& V, RowMatX3d& out) const {
  if (i < 0 || i >= levels()) throw InvalidInput("subdivision step " + std::to_string(i) + " out of range");
  if (V.rows() != num_vertices(i))
    throw InvalidInput("subdivision step " + std::to_string(i) + " expects " + std::to_string(num_vertices(i)) +
                       " positions, got " + std::to_string(V.rows()));
  apply_stencils(levels_[i].stencils, V, out);
}

Eigen::MatrixXd ButterflySubdivider::step(int i, const Eigen::MatrixXd& values) const {
  if (i < 0 || i >= levels()) throw InvalidInput("subdivision step " + std::to_string(i) + " out of range");
  const int nv = num_vertices(i);
  if (values.rows() != nv)
    throw InvalidInput("subdivision step " + std::to_string(i) + " expects " + std::to_string(nv) + " rows, got " +
                       std::to_string(values.rows()));
  const SparseRows& s = levels_[i].stencils;
  Eigen::MatrixXd out(nv + s.rows(), values.cols());
  out.topRows(nv) = values;
  for (Eigen::Index c = 0; c < values.cols(); ++c) {
    const double* in = values.col(c).data();
    double* o = out.col(c).data() + nv;
#pragma omp parallel for schedule(static) if (s.rows() > 20000)
    for (int r = 0; r < s.rows(); ++r) {
      double x = 0.0;
      for (int k = s.offsets[r]; k < s.offsets[r + 1]; ++k) x += s.weights[k] * in[s.cols[k]];
      o[r] = x;
    }
  }
  return out;
}

RowMatX3d ButterflySubdivider::subdivide(const RowMatX3d& V0, int to) const {
  if (to < 0) to = levels();
  if (to > levels()) throw InvalidInput("subdivision level " + std::to_string(to) + " was not prepared");
  if (V0.rows() != num_vertices(0))
    throw InvalidInput("expected " + std::to_string(num_vertices(0)) + " control positions, got " +
                       std::to_string(V0.rows()));
  RowMatX3d a = V0, b;
  for (int i = 0; i < to; ++i) {
    apply_stencils(levels_[i].stencils, a, b);
    std::swap(a, b);
  }
  return a;
}

TriMesh ButterflySubdivider::subdivide_mesh(const RowMatX3d& V0, int to) const {
  if (to < 0) to = levels();
  TriMesh m;
  m.V = subdivide(V0, to);
  m.F = faces(to);
  return m;
}

Eigen::SparseMatrix<double, Eigen::RowMajor> ButterflySubdivider::step_operator(int i) const {
  if (i < 0 || i >= levels()) throw InvalidInput("subdivision step " + std::to_string(i) + " out of range");
  const int nv = num_vertices(i);
  const SparseRows& s = levels_[i].stencils;
  std::vector<Eigen::Triplet<double>> trip;
  trip.reserve(nv + s.nnz());
  for (int v = 0; v < nv; ++v) trip.emplace_back(v, v, 1.0);
  for (int r = 0; r < s.rows(); ++r)
    for (int k = s.offsets[r]; k < s.offsets[r + 1]; ++k) trip.emplace_back(nv + r, s.cols[k], s.weights[k]);
  Eigen::SparseMatrix<double, Eigen::RowMajor> S(nv + s.rows(), nv);
  S.setFromTriplets(trip.begin(), trip.end());
  return S;
}

namespace {

// ---------------------------------------------------------------------------
// One-shot subdivision: no stencil rows and no per-level objects. The
// connectivity arrays are allocated once with room for the last level that
// is refined and refined in place; new values are evaluated straight from the
// rules into the output, which holds every level (level i+1 appends its new
// vertices to level i).
// ---------------------------------------------------------------------------

int checked_size(std::int64_t n) {
  if (n > std::numeric_limits<int>::max())
    throw InvalidInput("subdivision: the requested level would have more than 2^31 elements");
  return static_cast<int>(n);
}

class OneShot {
 public:
  struct Size {
    int nv, nf, ne;
  };
  /// An interior vertex of valence ≠ 6 and one outgoing half-edge of it on
  /// the current level.
  struct Extraordinary {
    int vertex, halfedge;
  };

  /// Level-0 connectivity; for two or more levels moved into one block with
  /// room for level `levels` - 1, the finest that is refined. Throws as
  /// build_level_topology.
  OneShot(const RowMatX3i& F0, int nv0, int levels, const std::vector<std::array<int, 2>>& creases) {
    if (levels < 0) throw InvalidInput("subdivision levels must be ≥ 0, got " + std::to_string(levels));
    const int nf0 = static_cast<int>(F0.rows());
    check_faces(F0.data(), nf0, nv0);
    // Level 0 in arrays of its own size (edges: room for the 3#F_0 of the worst case).
    const size_t nh0 = 3 * static_cast<size_t>(nf0);
    twin0_.reset(new int[nh0]);
    hedge0_.reset(new int[nh0]);
    edge_he0_.reset(new int[nh0]);
    forward0_.reset(new char[nh0]);
    valence0_.reset(new int[static_cast<size_t>(nv0)]);
    cut0_.reset(new int[static_cast<size_t>(nv0)]);
    std::unique_ptr<int[]> vertex_he(new int[static_cast<size_t>(nv0)]);
    const VertexOut o = outgoing(F0.data(), nf0, nv0);
    const int ne0 = link_level0(F0.data(), nv0, o, twin0_.get(), hedge0_.get(), {edge_he0_.get(), forward0_.get(), nullptr},
                                valence0_.get(), cut0_.get(), vertex_he.get());
    if (!creases.empty()) {
      crease0_.reset(new char[static_cast<size_t>(ne0)]());
      mark_creases(creases, nv0, F0.data(), o, twin0_.get(), hedge0_.get(), crease0_.get(), cut0_.get());
    }
    max_valence_ = subdiv::max_valence(valence0_.get(), nv0);
    // Interior extraordinary vertices are level-0 vertices (new vertices
    // have valence 6, or 4 on a cut) and stay so on every level.
    for (int v = 0; v < nv0; ++v)
      if (cut0_[v] == 0 && valence0_[v] != 6 && valence0_[v] > 0) extraordinary_.push_back({v, vertex_he[v]});

    sizes_.push_back({nv0, nf0, ne0});
    for (int i = 0; i < levels; ++i) {
      const Size& s = sizes_.back();
      sizes_.push_back({checked_size(static_cast<std::int64_t>(s.nv) + s.ne),
                        checked_size(4 * static_cast<std::int64_t>(s.nf)),
                        checked_size(2 * static_cast<std::int64_t>(s.ne) + 3 * static_cast<std::int64_t>(s.nf))});
    }
    F_ = F0.data();
    a_ = {nullptr, twin0_.get(), hedge0_.get(), edge_he0_.get(), forward0_.get(), crease0_.get(), valence0_.get(),
          cut0_.get()};
    if (levels < 2) return;
    const Size& top = sizes_[levels - 1];
    const size_t nh = 3 * static_cast<size_t>(top.nf), ne = top.ne, nv = top.nv;
    auto round = [](size_t bytes) { return (bytes + 63) / 64 * 64; };
    const size_t ints_h = round(nh * sizeof(int)), ints_e = round(ne * sizeof(int)), ints_v = round(nv * sizeof(int));
    const size_t chars_e = round(ne);
    block_ = detail::HugeBlock(3 * ints_h + ints_e + 2 * ints_v + (crease0_ ? 2 : 1) * chars_e);
    char* p = block_.data();
    auto take = [&p](size_t bytes) {
      char* q = p;
      p += bytes;
      return q;
    };
    ConnArrays b{};
    b.F = reinterpret_cast<int*>(take(ints_h));
    b.twin = reinterpret_cast<int*>(take(ints_h));
    b.hedge = reinterpret_cast<int*>(take(ints_h));
    b.edge_he = reinterpret_cast<int*>(take(ints_e));
    b.valence = reinterpret_cast<int*>(take(ints_v));
    b.cut = reinterpret_cast<int*>(take(ints_v));
    b.forward = take(chars_e);
    b.crease = crease0_ ? take(chars_e) : nullptr;
    std::copy_n(F0.data(), nh0, b.F);
    std::copy_n(twin0_.get(), nh0, b.twin);
    std::copy_n(hedge0_.get(), nh0, b.hedge);
    std::copy_n(edge_he0_.get(), ne0, b.edge_he);
    std::copy_n(forward0_.get(), ne0, b.forward);
    if (b.crease) std::copy_n(crease0_.get(), ne0, b.crease);
    std::copy_n(valence0_.get(), nv0, b.valence);
    std::copy_n(cut0_.get(), nv0, b.cut);
    a_ = b;
    F_ = b.F;
  }

  int levels() const { return static_cast<int>(sizes_.size()) - 1; }
  const Size& size(int i) const { return sizes_[i]; }
  int max_valence() const { return max_valence_; }

  /// For every level i < levels: eval(conn, nv_i, ne_i, extraordinary)
  /// computes the new vertices of level i+1; then the connectivity moves to
  /// level i+1 (the last step writes only the faces, into Fout: #F_L × 3).
  template <class Eval>
  void run(Eval&& eval, int* Fout) {
    const int L = levels();
    for (int i = 0; i < L; ++i) {
      const Size& s = sizes_[i];
      const Conn c{F_, a_.twin, a_.hedge, a_.edge_he, a_.crease, a_.valence, a_.cut};
      eval(c, s.nv, s.ne, extraordinary_);
      if (i + 1 < L) {
        refine_in_place(a_, s.nv, s.nf, s.ne);
        for (Extraordinary& x : extraordinary_)  // the corner child's half-edge out of the vertex
          x.halfedge = 3 * (4 * (x.halfedge / 3) + x.halfedge % 3);
      } else {
        refine_faces(F_, a_.hedge, s.nf, s.nv, Fout);
      }
    }
    if (L == 0) std::copy_n(F_, 3 * static_cast<size_t>(sizes_[0].nf), Fout);
  }

 private:
  std::vector<Size> sizes_;
  std::vector<Extraordinary> extraordinary_;
  std::unique_ptr<int[]> twin0_, hedge0_, edge_he0_, valence0_, cut0_;
  std::unique_ptr<char[]> forward0_, crease0_;
  detail::HugeBlock block_;
  const int* F_ = nullptr;  // faces of the current level (the input's on level 0 when not refined)
  ConnArrays a_{};          // the current level's arrays; F is writable once in block_
  int max_valence_ = 0;
};

/// Accumulates Σ w · X.row(v) over a rule's terms (row-major, C columns).
template <int C>
struct RowSum {
  const double* X;
  double s[C] = {};
  void operator()(int v, double w) {
    const double* p = X + static_cast<size_t>(C) * static_cast<size_t>(v);
    for (int c = 0; c < C; ++c) s[c] += w * p[c];
  }
};

struct DynamicRowSum {
  const double* X;
  int cols;
  double* s;
  void operator()(int v, double w) {
    const double* p = X + static_cast<size_t>(cols) * static_cast<size_t>(v);
    for (int c = 0; c < cols; ++c) s[c] += w * p[c];
  }
};

/// Values (row-major, `cols` per vertex; C > 0: C fixed columns) and faces
/// of level `levels`: `values` must hold #V_L rows with the level-0 values in
/// the first #V_0.
///
/// Per level, edges whose rule involves no interior extraordinary end (the
/// butterfly and the four-point rule) are evaluated from edge_terms; the
/// K-stencils are evaluated vertex by vertex: the one-ring of an
/// extraordinary vertex is gathered once and serves its K edges (the same
/// weights as k_terms, added with the scale 1/2 where both ends are
/// extraordinary), instead of walking the ring once per edge.
template <int C>
void evaluate_one_shot(OneShot& shot, double tension, double* values, int cols, int* Fout) {
  const int nc = C > 0 ? C : cols;
  const KWeights kw(shot.max_valence());
  std::vector<double> ring(static_cast<size_t>(std::max(shot.max_valence(), 1)) * nc), sum(nc);
  std::vector<int> ring_edge(static_cast<size_t>(std::max(shot.max_valence(), 1)));
  shot.run(
      [&](const Conn& c, int nv, int ne, const std::vector<OneShot::Extraordinary>& extraordinary) {
        auto extraordinary_end = [&](int v) { return c.cut[v] == 0 && c.valence[v] != 6; };
#pragma omp parallel for schedule(static) if (ne > 20000)
        for (int e = 0; e < ne; ++e) {
          // Edges with an extraordinary end start at 0: the K-stencils below.
          double* out = values + static_cast<size_t>(nc) * (static_cast<size_t>(nv) + e);
          if constexpr (C > 0) {
            RowSum<C> acc{values};
            edge_terms<true>(c, kw, tension, e, acc);
            for (int k = 0; k < C; ++k) out[k] = acc.s[k];
          } else {
            std::fill_n(out, nc, 0.0);
            DynamicRowSum acc{values, nc, out};
            edge_terms<true>(c, kw, tension, e, acc);
          }
        }
        for (const OneShot::Extraordinary& x : extraordinary) {
          const int a = x.vertex, K = c.valence[a];
          const double* pa = values + static_cast<size_t>(nc) * a;
          int g = x.halfedge;
          for (int j = 0; j < K; ++j) {
            std::copy_n(values + static_cast<size_t>(nc) * c.to(g), nc, ring.data() + static_cast<size_t>(nc) * j);
            ring_edge[j] = c.hedge[g];
            g = c.twin[Conn::prev(g)];  // next outgoing half-edge counter-clockwise
          }
          const double* s = K >= 3 ? kw.get(K) : nullptr;
          for (int j0 = 0; j0 < K; ++j0) {
            // The edge to ring vertex j0: 3/4 a + Σ_j s_{j − j0} p_j (K ≥ 3),
            // or the midpoint for a two-face pillow (K < 3).
            for (int k = 0; k < nc; ++k) sum[k] = (K >= 3 ? 0.75 : 0.5) * pa[k];
            if (K >= 3) {
              for (int j = 0; j < K; ++j) {
                const double w = s[(j - j0 + K) % K];
                const double* p = ring.data() + static_cast<size_t>(nc) * j;
                for (int k = 0; k < nc; ++k) sum[k] += w * p[k];
              }
            } else {
              const double* p = ring.data() + static_cast<size_t>(nc) * j0;
              for (int k = 0; k < nc; ++k) sum[k] += 0.5 * p[k];
            }
            const int e = ring_edge[j0];
            const int h = c.edge_he[e];
            const int other = c.from(h) == a ? c.to(h) : c.from(h);
            const double scale = extraordinary_end(other) ? 0.5 : 1.0;
            double* out = values + static_cast<size_t>(nc) * (static_cast<size_t>(nv) + e);
            for (int k = 0; k < nc; ++k) out[k] += scale * sum[k];
          }
        }
      },
      Fout);
}

void check_tension(double w) {
  if (!std::isfinite(w)) throw InvalidInput("butterfly tension must be finite");
}

/// One-shot subdivision of per-vertex values (#V × cols, any columns) over
/// faces F; returns the level-`levels` values and faces.
std::pair<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>, RowMatX3i> subdivide_values(
    const RowMatX3i& F, const Eigen::Ref<const Eigen::MatrixXd>& values, int levels, double tension,
    const std::vector<std::array<int, 2>>& creases) {
  check_tension(tension);
  OneShot shot(F, static_cast<int>(values.rows()), levels, creases);
  const OneShot::Size& fine = shot.size(levels);
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> X;
  detail::resize_large(X, fine.nv, values.cols());
  X.topRows(values.rows()) = values;
  RowMatX3i Fout;
  detail::resize_large(Fout, fine.nf, 3);
  evaluate_one_shot<0>(shot, tension, X.data(), static_cast<int>(X.cols()), Fout.data());
  return {std::move(X), std::move(Fout)};
}

}  // namespace

TriMesh butterfly_subdivide(const TriMesh& mesh, int levels, const ButterflyOptions& options) {
  check_tension(options.tension);
  OneShot shot(mesh.F, mesh.num_vertices(), levels, options.creases);
  const OneShot::Size& fine = shot.size(levels);
  TriMesh out;
  detail::resize_large(out.V, fine.nv, 3);
  detail::resize_large(out.F, fine.nf, 3);
  std::copy_n(mesh.V.data(), mesh.V.size(), out.V.data());
  evaluate_one_shot<3>(shot, options.tension, out.V.data(), 3, out.F.data());
  return out;
}

SubdividedMesh butterfly_subdivide_with_attributes(const TriMesh& mesh, int levels, const ButterflyOptions& options) {
  SubdividedMesh out;
  const int nv = mesh.num_vertices();
  // Colours and per-vertex scalars go through the same rules as the
  // positions, as extra columns of one array.
  std::vector<std::string> scalar_names;
  for (const auto& kv : mesh.vertex_scalars)
    if (kv.second.size() == nv) scalar_names.push_back(kv.first);
  if (!mesh.has_colors() && scalar_names.empty()) {
    out.mesh = butterfly_subdivide(mesh, levels, options);
  } else {
    const int cols = 3 + (mesh.has_colors() ? 3 : 0) + static_cast<int>(scalar_names.size());
    Eigen::MatrixXd X(nv, cols);
    X.leftCols(3) = mesh.V;
    int c = 3;
    if (mesh.has_colors()) {
      X.middleCols(3, 3) = mesh.C;
      c = 6;
    }
    for (const auto& name : scalar_names) X.col(c++) = mesh.vertex_scalars.at(name);
    auto r = subdivide_values(mesh.F, X, levels, options.tension, options.creases);
    out.mesh.V = r.first.leftCols(3);
    out.mesh.F = std::move(r.second);
    c = 3;
    if (mesh.has_colors()) {
      out.mesh.C = r.first.middleCols(3, 3).cwiseMax(0.0).cwiseMin(1.0);
      c = 6;
    }
    for (const auto& name : scalar_names) out.mesh.vertex_scalars[name] = r.first.col(c++);
  }
  out.mesh.texture_file = mesh.texture_file;
  if (mesh.has_texcoords()) {
    try {
      auto r = subdivide_values(mesh.FUV, mesh.UV, levels, options.tension, {});
      out.mesh.UV = r.first;
      out.mesh.FUV = std::move(r.second);
    } catch (const InvalidInput&) {
      out.texcoords_kept = false;
    }
  }
  return out;
}

}  // namespace headforge::subdiv
