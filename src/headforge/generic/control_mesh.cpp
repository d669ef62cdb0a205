#include "headforge/generic/control_mesh.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <set>
#include <string>

#include "headforge/core/errors.h"
#include "headforge/core/mesh_index.h"
#include "headforge/core/point_index.h"
#include "headforge/core/topology.h"
#include "headforge/generic/zone_remesh.h"


namespace headforge::generic {

namespace {

constexpr int kIctFacePartEnd = 9409;  ///< ICT face part 0..9408 (head and neck follow)
constexpr double kPi = 3.14159265358979323846;

enum Zone : int { kScalp = 0, kFace = 1, kFeature = 2, kEar = 3 };

/// The four boundary loops of the ICT skin.
struct SkinLoops {
  std::vector<int> neck, mouth, left_eye, right_eye;
};

Eigen::Vector3d loop_centroid(const RowMatX3d& V, const std::vector<int>& loop) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (int v : loop) c += V.row(v).transpose();
  return c / static_cast<double>(loop.size());
}

SkinLoops classify_skin_loops(const TriMesh& skin, const Topology& topo) {
  if (topo.boundary_loops.size() != 4)
    throw InvalidInput("ICT skin has " + std::to_string(topo.boundary_loops.size()) +
                       " boundary loops, expected 4 (eyes, mouth, neck)");
  std::vector<Eigen::Vector3d> c;
  for (const auto& loop : topo.boundary_loops) c.push_back(loop_centroid(skin.V, loop));
  SkinLoops out;
  int neck = 0;
  for (int i = 1; i < 4; ++i)
    if (c[static_cast<size_t>(i)].y() < c[static_cast<size_t>(neck)].y()) neck = i;
  out.neck = topo.boundary_loops[static_cast<size_t>(neck)];
  for (int i = 0; i < 4; ++i) {
    if (i == neck) continue;
    const auto& loop = topo.boundary_loops[static_cast<size_t>(i)];
    const double x = c[static_cast<size_t>(i)].x();
    if (x > 10.0) out.left_eye = loop;
    else if (x < -10.0) out.right_eye = loop;
    else out.mouth = loop;
  }
  if (out.left_eye.empty() || out.right_eye.empty() || out.mouth.empty())
    throw InvalidInput("ICT skin openings not recognised (expected a left eye, a right eye and a mouth)");
  return out;
}

/// Layers of vertices around the mouth opening (graph distance from it),
/// each as the half chain from the upper midline vertex over the left side
/// (x > 0) to the lower midline vertex.
struct MouthLayers {
  std::vector<int> layer_of;                  ///< per skin vertex, or INT_MAX
  std::vector<std::vector<int>> half_chains;  ///< layer k: c_0 (upper midline) .. c_L (lower midline)
};

MouthLayers mouth_layers(const TriMesh& skin, const Topology& topo, const std::vector<int>& mouth, int count) {
  MouthLayers out;
  out.layer_of.assign(static_cast<size_t>(skin.num_vertices()), std::numeric_limits<int>::max());
  std::vector<int> front = mouth;
  for (int v : front) out.layer_of[static_cast<size_t>(v)] = 0;
  const size_t n = mouth.size();
  for (int k = 0; k < count; ++k) {
    // Order the layer as a cycle through its in-layer neighbours.
    std::vector<int> midline;
    for (int v : front)
      if (skin.V(v, 0) == 0.0) midline.push_back(v);
    if (front.size() != n || midline.size() != 2)
      throw InvalidInput("ICT mouth ring " + std::to_string(k) + " is not a ring of " + std::to_string(n) +
                         " vertices crossing the midline twice");
    const int upper = skin.V(midline[0], 1) > skin.V(midline[1], 1) ? midline[0] : midline[1];
    const int lower = upper == midline[0] ? midline[1] : midline[0];
    auto in_layer_neighbours = [&](int v) {
      std::vector<int> r;
      for (const int* w = topo.ring_begin(v); w != topo.ring_end(v); ++w)
        if (out.layer_of[static_cast<size_t>(*w)] == k) r.push_back(*w);
      return r;
    };
    std::vector<int> chain{upper};
    int prev = -1, cur = upper;
    while (cur != lower) {
      const std::vector<int> nb = in_layer_neighbours(cur);
      if (nb.size() != 2) throw InvalidInput("ICT mouth ring " + std::to_string(k) + " is not a simple ring");
      int next;
      if (prev < 0) next = skin.V(nb[0], 0) > 0.0 ? nb[0] : nb[1];
      else next = nb[0] == prev ? nb[1] : nb[0];
      if (prev < 0 && skin.V(next, 0) <= 0.0) throw InvalidInput("ICT mouth ring has no left side");
      prev = cur;
      cur = next;
      chain.push_back(cur);
      if (chain.size() > n) throw InvalidInput("ICT mouth ring " + std::to_string(k) + " does not close");
    }
    if (chain.size() != n / 2 + 1)
      throw InvalidInput("ICT mouth ring " + std::to_string(k) + " is not symmetric about the midline");
    out.half_chains.push_back(chain);
    // Next layer.
    std::vector<int> next_front;
    for (int v : front)
      for (const int* w = topo.ring_begin(v); w != topo.ring_end(v); ++w)
        if (out.layer_of[static_cast<size_t>(*w)] == std::numeric_limits<int>::max()) {
          out.layer_of[static_cast<size_t>(*w)] = k + 1;
          next_front.push_back(*w);
        }
    front = next_front;
  }
  return out;
}

double max_pair_distance(const RowMatX3d& V, const std::vector<int>& chain) {
  const size_t L = chain.size() - 1;
  double d = 0.0;
  for (size_t t = 0; 2 * t < L; ++t) d = std::max(d, (V.row(chain[t]) - V.row(chain[L - t])).norm());
  return d;
}

constexpr int kMaxZipRing = 10;

int choose_zip_ring(const TriMesh& skin, const MouthLayers& layers, int requested) {
  int K = requested;
  if (K < 0) {
    double best = std::numeric_limits<double>::infinity();
    for (int k = 1; k <= kMaxZipRing; ++k) {
      const double dist = max_pair_distance(skin.V, layers.half_chains[static_cast<size_t>(k)]);
      if (dist < best) best = dist, K = k;
    }
  }
  if (K < 1 || K > kMaxZipRing) throw InvalidInput("mouth_zip_ring must be in 1.." + std::to_string(kMaxZipRing));
  return K;
}

/// Closest distance from p to a polyline given as point pairs.
double distance_to_segments(const Eigen::Vector3d& p, const std::vector<std::array<Eigen::Vector3d, 2>>& segs) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& s : segs) {
    const Eigen::Vector3d d = s[1] - s[0];
    const double len2 = d.squaredNorm();
    const double t = len2 > 0 ? std::clamp((p - s[0]).dot(d) / len2, 0.0, 1.0) : 0.0;
    best = std::min(best, (s[0] + t * d - p).norm());
  }
  return best;
}

/// The dense, closed half surface (x >= 0) before remeshing.
struct DenseHalf {
  std::vector<Eigen::Vector3d> P;
  std::vector<std::array<int, 3>> T;
  std::vector<int> zone;   ///< per face
  std::vector<char> cap;   ///< per face: in the eye cap
  std::vector<int> lip_chain;  ///< c_0 (midline) .. mouth corner
  std::vector<int> eye_rim;    ///< the left eye loop (closed)
  std::vector<int> inner_lip;  ///< removed ICT vertices (both sides)
  int zip_ring = -1;
};

TriMesh to_trimesh(const std::vector<Eigen::Vector3d>& P, const std::vector<std::array<int, 3>>& T) {
  TriMesh m;
  m.V.resize(static_cast<Eigen::Index>(P.size()), 3);
  for (size_t i = 0; i < P.size(); ++i) m.V.row(static_cast<Eigen::Index>(i)) = P[i].transpose();
  m.F.resize(static_cast<Eigen::Index>(T.size()), 3);
  for (size_t f = 0; f < T.size(); ++f)
    for (int k = 0; k < 3; ++k) m.F(static_cast<Eigen::Index>(f), k) = T[f][static_cast<size_t>(k)];
  return m;
}


Eigen::Vector3d closest_on_segments(const Eigen::Vector3d& p, const std::vector<std::array<Eigen::Vector3d, 2>>& segs) {
  double best = std::numeric_limits<double>::infinity();
  Eigen::Vector3d out = p;
  for (const auto& s : segs) {
    const Eigen::Vector3d d = s[1] - s[0];
    const double len2 = d.squaredNorm();
    const double t = len2 > 0 ? std::clamp((p - s[0]).dot(d) / len2, 0.0, 1.0) : 0.0;
    const Eigen::Vector3d q = s[0] + t * d;
    if ((q - p).norm() < best) best = (q - p).norm(), out = q;
  }
  return out;
}

/// The curves of a (remeshed) half: its boundary split at the neck corners
/// fixed[2], fixed[3] into the midline (upper chain) and the neck, the lip
/// line from fixed[0] (midline) to fixed[1] (mouth corner) along constrained
/// edges, and the eye rim (constrained edges along rim_segs).
struct HalfChains {
  std::vector<int> midline, neck, lip, rim;
};

HalfChains find_chains(const TriMesh& h, const std::vector<std::array<int, 2>>& constrained,
                       const std::vector<int>& fixed, const std::vector<std::array<Eigen::Vector3d, 2>>& lip_segs,
                       const std::vector<std::array<Eigen::Vector3d, 2>>& rim_segs) {
  HalfChains out;
  const Topology ht = build_topology(h);
  if (ht.boundary_loops.size() != 1 || !ht.nonmanifold_edges.empty() || !ht.nonmanifold_vertices.empty())
    throw ProcessingError("the half surface is not a disc (" + std::to_string(ht.boundary_loops.size()) +
                          " boundary loops)");
  const std::vector<int>& loop = ht.boundary_loops[0];
  const long n = static_cast<long>(loop.size());
  const long i0 = std::find(loop.begin(), loop.end(), fixed[2]) - loop.begin();
  const long i1 = std::find(loop.begin(), loop.end(), fixed[3]) - loop.begin();
  if (i0 == n || i1 == n) throw ProcessingError("the neck corners left the boundary");
  auto chain_between = [&](long a, long b) {
    std::vector<int> c;
    for (long i = a;; i = (i + 1) % n) {
      c.push_back(loop[static_cast<size_t>(i)]);
      if (i == b) break;
    }
    return c;
  };
  const std::vector<int> a = chain_between(i0, i1), b = chain_between(i1, i0);
  auto mean_y = [&](const std::vector<int>& c) {
    double s = 0;
    for (int v : c) s += h.V(v, 1);
    return s / static_cast<double>(c.size());
  };
  const bool a_is_neck = mean_y(a) < mean_y(b);
  out.neck = a_is_neck ? a : b;
  out.midline = a_is_neck ? b : a;
  if (constrained.empty()) return out;

  std::map<int, std::vector<int>> adj;
  for (const auto& e : constrained) {
    const int id = ht.find_edge(e[0], e[1]);
    if (id < 0 || ht.is_boundary_edge(id)) continue;
    adj[e[0]].push_back(e[1]);
    adj[e[1]].push_back(e[0]);
  }
  // Lip line: walk to the neighbour nearest the dense lip line.
  out.lip.push_back(fixed[0]);
  for (int prev = -1, cur = fixed[0]; cur != fixed[1];) {
    int next = -1;
    double best = 3.0;  // mm; other constrained curves are farther
    for (int w : adj[cur]) {
      if (w == prev || std::find(out.lip.begin(), out.lip.end(), w) != out.lip.end()) continue;
      const double dist = distance_to_segments(h.V.row(w).transpose(), lip_segs);
      if (dist < best) best = dist, next = w;
    }
    if (next < 0) throw ProcessingError("the lip line is not a path of constrained edges");
    prev = cur;
    cur = next;
    out.lip.push_back(cur);
  }
  // Eye rim: the closed loop of constrained edges along the dense rim.
  std::vector<int> near;
  for (const auto& [v, ws] : adj)
    if (distance_to_segments(h.V.row(v).transpose(), rim_segs) < 3.0) near.push_back(v);
  if (near.empty()) throw ProcessingError("the eye rim was lost in remeshing");
  out.rim.push_back(near.front());
  for (int prev = -1, cur = near.front();;) {
    int next = -1;
    double best = 3.0;
    for (int w : adj[cur]) {
      if (w == prev) continue;
      const double dist = distance_to_segments(h.V.row(w).transpose(), rim_segs);
      if (dist < best) best = dist, next = w;
    }
    if (next < 0) throw ProcessingError("the eye rim is not a loop of constrained edges");
    if (next == out.rim.front()) break;
    if (out.rim.size() > near.size()) throw ProcessingError("the eye rim does not close");
    prev = cur;
    cur = next;
    out.rim.push_back(cur);
  }
  return out;
}


double min_angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d p[3] = {a, b, c};
  double amin = 180.0;
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d u = p[(k + 1) % 3] - p[k], w = p[(k + 2) % 3] - p[k];
    amin = std::min(amin, std::atan2(u.cross(w).norm(), u.dot(w)) * 180.0 / kPi);
  }
  return amin;
}

/// Flips interior edges of the half so that no vertex of the welded mesh
/// exceeds `max_valence` (a midline vertex of half valence d has 2d - 2
/// neighbours once mirrored). An edge is flipped only if neither new triangle
/// has a smaller angle than min(15 degrees, the old smallest angle) and the
/// two new triangles do not fold. Constrained edges (lip line, eye rim) and
/// edges that would join two midline vertices are never made or flipped.
/// Returns the number of flips.
int limit_valence(TriMesh& h, const std::vector<char>& is_mid, const std::vector<std::array<int, 2>>& constrained,
                  int max_valence) {
  auto key = [](int a, int b) { return std::make_pair(std::min(a, b), std::max(a, b)); };
  std::set<std::pair<int, int>> fixed_edges;
  for (const auto& e : constrained) fixed_edges.insert(key(e[0], e[1]));
  auto full_valence = [&](int v, int half_valence) {
    return is_mid[static_cast<size_t>(v)] ? 2 * half_valence - 2 : half_valence;
  };
  int flips = 0;
  for (int round = 0; round < 200; ++round) {
    const Topology t = build_topology(h);
    int best_f0 = -1, best_f1 = -1;
    std::array<int, 3> new0{}, new1{};
    double best_quality = -1.0;
    for (int v = 0; v < h.num_vertices() && best_f0 < 0; ++v) {
      if (full_valence(v, t.valence(v)) <= max_valence) continue;
      for (const int* pw = t.ring_begin(v); pw != t.ring_end(v); ++pw) {
        const int w = *pw;
        const int e = t.find_edge(v, w);
        if (e < 0 || t.edge_face_count[static_cast<size_t>(e)] != 2 || fixed_edges.count(key(v, w))) continue;
        int f0 = t.edge_faces[static_cast<size_t>(e)][0], f1 = t.edge_faces[static_cast<size_t>(e)][1];
        // f0 holds v -> w.
        auto has_directed = [&](int f, int from, int to) {
          for (int k = 0; k < 3; ++k)
            if (h.F(f, k) == from && h.F(f, (k + 1) % 3) == to) return true;
          return false;
        };
        if (!has_directed(f0, v, w)) std::swap(f0, f1);
        auto third = [&](int f) {
          for (int k = 0; k < 3; ++k)
            if (h.F(f, k) != v && h.F(f, k) != w) return h.F(f, k);
          return -1;
        };
        const int a = third(f0), b = third(f1);
        if (a < 0 || b < 0 || a == b || t.find_edge(a, b) >= 0) continue;
        if (is_mid[static_cast<size_t>(a)] && is_mid[static_cast<size_t>(b)]) continue;
        if (full_valence(a, t.valence(a) + 1) > max_valence || full_valence(b, t.valence(b) + 1) > max_valence) continue;
        if (t.valence(w) - 1 < 3 || t.valence(v) - 1 < 3) continue;
        const Eigen::Vector3d pv = h.V.row(v), pw3 = h.V.row(w), pa = h.V.row(a), pb = h.V.row(b);
        const double old_min = std::min(min_angle_deg(pv, pw3, pa), min_angle_deg(pw3, pv, pb));
        const double new_min = std::min(min_angle_deg(pa, pv, pb), min_angle_deg(pb, pw3, pa));
        if (new_min < std::min(15.0, old_min)) continue;
        const Eigen::Vector3d n_old = ((pw3 - pv).cross(pa - pv) + (pv - pw3).cross(pb - pw3)).normalized();
        const Eigen::Vector3d n0 = (pv - pa).cross(pb - pa).normalized(), n1 = (pw3 - pb).cross(pa - pb).normalized();
        if (n0.dot(n_old) < 0.5 || n1.dot(n_old) < 0.5 || n0.dot(n1) < 0.5) continue;
        if (new_min > best_quality) {
          best_quality = new_min;
          best_f0 = f0;
          best_f1 = f1;
          new0 = {a, v, b};
          new1 = {b, w, a};
        }
      }
    }
    if (best_f0 < 0) break;
    h.F.row(best_f0) << new0[0], new0[1], new0[2];
    h.F.row(best_f1) << new1[0], new1[1], new1[2];
    ++flips;
  }
  return flips;
}

}  // namespace

std::vector<char> ict_ear_vertices(const IctHead& ict) {
  // The ears stand out of the side of the head: the ICT head is at most
  // about 70 mm wide (half) at ear height, the ear reaches x = 90 mm between
  // y = -20 and 36 mm and z = -17 and 9 mm. The box below takes the ear with
  // its root and a margin of scalp around it.
  std::vector<char> ear(static_cast<size_t>(ict.skin.num_vertices()), 0);
  for (int v = 0; v < ict.skin.num_vertices(); ++v) {
    const double x = std::abs(ict.skin.V(v, 0)), y = ict.skin.V(v, 1), z = ict.skin.V(v, 2);
    ear[static_cast<size_t>(v)] = x > 64.0 && y > -28.0 && y < 38.0 && z > -38.0 && z < 16.0;
  }
  return ear;
}

namespace {

DenseHalf build_dense_half(const IctHead& ict, const ControlMeshOptions& options, double y_cut) {
  const TriMesh& skin = ict.skin;
  const Topology topo = build_topology(skin);
  if (!topo.nonmanifold_edges.empty() || !topo.nonmanifold_vertices.empty())
    throw InvalidInput("ICT skin is not manifold");
  const SkinLoops loops = classify_skin_loops(skin, topo);

  DenseHalf d;
  d.P.reserve(static_cast<size_t>(skin.num_vertices()) + 2000);
  for (int v = 0; v < skin.num_vertices(); ++v) d.P.push_back(skin.V.row(v).transpose());

  // 1. Half surface.
  for (int f = 0; f < skin.num_faces(); ++f) {
    const std::array<int, 3> t{skin.F(f, 0), skin.F(f, 1), skin.F(f, 2)};
    if (skin.V(t[0], 0) >= 0.0 && skin.V(t[1], 0) >= 0.0 && skin.V(t[2], 0) >= 0.0) d.T.push_back(t);
  }

  // 2. Mouth: zip at the ring where the lips touch.
  const MouthLayers layers = mouth_layers(skin, topo, loops.mouth, kMaxZipRing + 1);
  const int K = choose_zip_ring(skin, layers, options.mouth_zip_ring);
  d.zip_ring = K;
  for (int v = 0; v < skin.num_vertices(); ++v)
    if (layers.layer_of[static_cast<size_t>(v)] < K) d.inner_lip.push_back(v);
  {
    std::vector<std::array<int, 3>> kept;
    for (const auto& t : d.T) {
      int lo = std::numeric_limits<int>::max(), hi = 0;
      for (int v : t) {
        lo = std::min(lo, layers.layer_of[static_cast<size_t>(v)]);
        hi = std::max(hi, layers.layer_of[static_cast<size_t>(v)]);
      }
      if (!(hi <= K && lo < K)) kept.push_back(t);
    }
    d.T.swap(kept);
  }
  const std::vector<int>& chain = layers.half_chains[static_cast<size_t>(K)];
  const size_t L = chain.size() - 1;
  std::vector<int> merge(d.P.size());
  std::iota(merge.begin(), merge.end(), 0);
  for (size_t t = 0; 2 * t <= L; ++t) {
    const int keep = chain[t], gone = chain[L - t];
    if (keep != gone) {
      d.P[static_cast<size_t>(keep)] = 0.5 * (d.P[static_cast<size_t>(keep)] + d.P[static_cast<size_t>(gone)]);
      merge[static_cast<size_t>(gone)] = keep;
    }
    d.lip_chain.push_back(keep);
  }
  d.P[static_cast<size_t>(chain[0])].x() = 0.0;
  {
    std::vector<std::array<int, 3>> kept;
    for (auto t : d.T) {
      for (int& v : t) v = merge[static_cast<size_t>(v)];
      if (t[0] != t[1] && t[1] != t[2] && t[0] != t[2]) kept.push_back(t);
    }
    d.T.swap(kept);
  }
  d.cap.assign(d.T.size(), 0);

  // 3. Left eye cap: concentric rings shrunk toward the opening's centroid,
  // projected onto the eyeball along -Z.
  {
    const std::vector<int>& rim = loops.left_eye;
    d.eye_rim = rim;
    const size_t m = rim.size();
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (int v : rim) c += d.P[static_cast<size_t>(v)];
    c /= static_cast<double>(m);
    const MeshIndex eyeballs(ict.eyeballs);
    auto on_eyeball = [&](const Eigen::Vector3d& p) {
      Ray ray;
      ray.origin = p + Eigen::Vector3d(0, 0, 60.0);
      ray.direction = -Eigen::Vector3d::UnitZ();
      const RayHit hit = eyeballs.first_hit(ray);
      return hit.hit() ? Eigen::Vector3d(hit.point) : p;
    };
    const int rings = 4;
    std::vector<std::vector<int>> ring_ids{rim};
    for (int j = 1; j <= rings; ++j) {
      const double s = 1.0 - static_cast<double>(j) / (rings + 1);
      std::vector<int> ids;
      for (int v : rim) {
        ids.push_back(static_cast<int>(d.P.size()));
        d.P.push_back(on_eyeball(c + s * (d.P[static_cast<size_t>(v)] - c)));
      }
      ring_ids.push_back(ids);
    }
    const int centre = static_cast<int>(d.P.size());
    d.P.push_back(on_eyeball(c));
    for (int j = 1; j <= rings; ++j) {
      const auto& a = ring_ids[static_cast<size_t>(j - 1)];
      const auto& b = ring_ids[static_cast<size_t>(j)];
      for (size_t i = 0; i < m; ++i) {
        const size_t i1 = (i + 1) % m;
        d.T.push_back({a[i], a[i1], b[i1]});
        d.T.push_back({a[i], b[i1], b[i]});
        d.cap.push_back(1);
        d.cap.push_back(1);
      }
    }
    const auto& last = ring_ids.back();
    for (size_t i = 0; i < m; ++i) {
      d.T.push_back({last[i], last[(i + 1) % m], centre});
      d.cap.push_back(1);
    }
  }

  // 4. Neck cut: keep y >= y_cut. Vertices within 0.25 mm of the plane are
  // moved onto it first, so that clipping makes no sliver triangles.
  {
    const double snap = 0.25;
    std::vector<double> s(d.P.size());
    for (size_t v = 0; v < d.P.size(); ++v) {
      s[v] = d.P[v].y() - y_cut;
      if (std::abs(s[v]) < snap) {
        s[v] = 0.0;
        d.P[v].y() = y_cut;
      }
    }
    std::map<std::pair<int, int>, int> split;
    auto cut_vertex = [&](int a, int b) {
      const std::pair<int, int> key{std::min(a, b), std::max(a, b)};
      auto it = split.find(key);
      if (it != split.end()) return it->second;
      const double sa = s[static_cast<size_t>(key.first)], sb = s[static_cast<size_t>(key.second)];
      const double t = sa / (sa - sb);
      Eigen::Vector3d p = d.P[static_cast<size_t>(key.first)] +
                          t * (d.P[static_cast<size_t>(key.second)] - d.P[static_cast<size_t>(key.first)]);
      p.y() = y_cut;
      const int id = static_cast<int>(d.P.size());
      d.P.push_back(p);
      s.push_back(0.0);
      split.emplace(key, id);
      return id;
    };
    std::vector<std::array<int, 3>> kept;
    std::vector<char> kept_cap;
    for (size_t f = 0; f < d.T.size(); ++f) {
      const auto t = d.T[f];
      std::vector<int> poly;
      for (int k = 0; k < 3; ++k) {
        const int a = t[static_cast<size_t>(k)], b = t[static_cast<size_t>((k + 1) % 3)];
        const double sa = s[static_cast<size_t>(a)], sb = s[static_cast<size_t>(b)];
        if (sa >= 0.0) poly.push_back(a);
        if ((sa > 0.0 && sb < 0.0) || (sa < 0.0 && sb > 0.0)) poly.push_back(cut_vertex(a, b));
      }
      bool above = false;
      for (int v : poly) above = above || s[static_cast<size_t>(v)] > 0.0;
      if (poly.size() < 3 || !above) continue;
      for (size_t k = 1; k + 1 < poly.size(); ++k) {
        kept.push_back({poly[0], poly[k], poly[k + 1]});
        kept_cap.push_back(d.cap[f]);
      }
    }
    d.T.swap(kept);
    d.cap.swap(kept_cap);
  }

  // Zones.
  std::vector<std::array<Eigen::Vector3d, 2>> lip_segs, rim_segs;
  for (size_t i = 0; i + 1 < d.lip_chain.size(); ++i)
    lip_segs.push_back({d.P[static_cast<size_t>(d.lip_chain[i])], d.P[static_cast<size_t>(d.lip_chain[i + 1])]});
  for (size_t i = 0; i < d.eye_rim.size(); ++i)
    rim_segs.push_back({d.P[static_cast<size_t>(d.eye_rim[i])],
                        d.P[static_cast<size_t>(d.eye_rim[(i + 1) % d.eye_rim.size()])]});
  const std::vector<char> ear = ict_ear_vertices(ict);
  d.zone.resize(d.T.size());
  for (size_t f = 0; f < d.T.size(); ++f) {
    const auto& t = d.T[f];
    const Eigen::Vector3d c = (d.P[static_cast<size_t>(t[0])] + d.P[static_cast<size_t>(t[1])] + d.P[static_cast<size_t>(t[2])]) / 3.0;
    bool all_ict = true, all_face = true, all_ear = true;
    for (int v : t) {
      const bool ict_v = v < kIctSkinEnd;
      all_ict = all_ict && ict_v;
      all_face = all_face && ict_v && v < kIctFacePartEnd;
      all_ear = all_ear && ict_v && ear[static_cast<size_t>(v)];
    }
    int z = kScalp;
    double to_nostrils = std::numeric_limits<double>::infinity();
    for (int l = 31; l <= 35; ++l)
      to_nostrils = std::min(to_nostrils, (c - d.P[static_cast<size_t>(ict.landmarks68[static_cast<size_t>(l)])]).norm());
    if (d.cap[f] || distance_to_segments(c, lip_segs) < 7.0 || distance_to_segments(c, rim_segs) < 6.0 ||
        to_nostrils < 12.0)
      z = kFeature;
    else if (all_ear) z = kEar;
    else if (all_face) z = kFace;
    (void)all_ict;
    d.zone[f] = z;
  }
  return d;
}

}  // namespace

TriMesh control_mesh_asset(const ControlMesh& c) {
  TriMesh m = c.mesh;
  Eigen::VectorXd mirror(m.num_vertices()), origin(m.num_vertices());
  for (int v = 0; v < m.num_vertices(); ++v) {
    mirror(v) = c.mirror[static_cast<size_t>(v)];
    origin(v) = static_cast<double>(c.origin[static_cast<size_t>(v)]);
  }
  m.vertex_scalars["mirror"] = mirror;
  m.vertex_scalars["origin"] = origin;
  return m;
}

std::vector<int> ict_inner_lip_vertices(const IctHead& ict, int mouth_zip_ring) {
  const Topology topo = build_topology(ict.skin);
  const SkinLoops loops = classify_skin_loops(ict.skin, topo);
  const MouthLayers layers = mouth_layers(ict.skin, topo, loops.mouth, kMaxZipRing + 1);
  const int K = choose_zip_ring(ict.skin, layers, mouth_zip_ring);
  std::vector<int> out;
  for (int v = 0; v < ict.skin.num_vertices(); ++v)
    if (layers.layer_of[static_cast<size_t>(v)] < K) out.push_back(v);
  return out;
}

std::vector<int> mirror_map_from_positions(const TriMesh& mesh, double tolerance) {
  std::vector<int> mirror(static_cast<size_t>(mesh.num_vertices()), -1);
  if (mesh.num_vertices() == 0) return mirror;
  const PointIndex index(mesh.V);
  for (int v = 0; v < mesh.num_vertices(); ++v) {
    Eigen::Vector3d r = mesh.V.row(v).transpose();
    r.x() = -r.x();
    const NearestPoint n = index.nearest(r);
    if (std::sqrt(n.sq_distance) <= tolerance) mirror[static_cast<size_t>(v)] = n.index;
  }
  return mirror;
}

ControlMeshDiagnostics evaluate_control_mesh(const TriMesh& mesh, const std::vector<int>& mirror, const IctHead* ict,
                                             double neck_cut_y, const std::vector<int>& inner_lip) {
  ControlMeshDiagnostics q;
  q.num_vertices = mesh.num_vertices();
  q.num_faces = mesh.num_faces();
  const Topology topo = build_topology(mesh);
  q.num_boundary_loops = static_cast<int>(topo.boundary_loops.size());
  q.num_components = topo.num_components;
  q.manifold = topo.nonmanifold_edges.empty() && topo.nonmanifold_vertices.empty() &&
               topo.inconsistently_oriented_edges == 0;
  const double diag = bounding_box(mesh.V).diagonal();
  int good = 0;
  q.min_angle_deg = 180.0;
  RowMatX3d normals(mesh.num_faces(), 3);
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)), c = mesh.V.row(mesh.F(f, 2));
    const Eigen::Vector3d n = (b - a).cross(c - a);
    normals.row(f) = n.normalized().transpose();
    if (n.norm() * 0.5 < 1e-12 * diag * diag) ++q.degenerate_faces;
    const Eigen::Vector3d p[3] = {a, b, c};
    double amin = 180.0;
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d u = p[(k + 1) % 3] - p[k], w = p[(k + 2) % 3] - p[k];
      amin = std::min(amin, std::atan2(u.cross(w).norm(), u.dot(w)) * 180.0 / kPi);
    }
    q.min_angle_deg = std::min(q.min_angle_deg, amin);
    if (amin >= 15.0) ++good;
  }
  q.fraction_min_angle_ge_15 = mesh.num_faces() ? static_cast<double>(good) / mesh.num_faces() : 0.0;
  std::vector<char> folded(static_cast<size_t>(mesh.num_faces()), 0);
  for (size_t e = 0; e < topo.edges.size(); ++e) {
    if (topo.edge_face_count[e] != 2) continue;
    const int f0 = topo.edge_faces[e][0], f1 = topo.edge_faces[e][1];
    const double cosine = normals.row(f0).dot(normals.row(f1));
    if (cosine < 0.0) ++q.crease_edges;
    if (cosine < std::cos(150.0 * kPi / 180.0)) folded[static_cast<size_t>(f0)] = folded[static_cast<size_t>(f1)] = 1;
  }
  q.folded_faces = static_cast<int>(std::count(folded.begin(), folded.end(), 1));
  q.min_valence = std::numeric_limits<int>::max();
  for (int v = 0; v < mesh.num_vertices(); ++v) {
    q.min_valence = std::min(q.min_valence, topo.valence(v));
    q.max_valence = std::max(q.max_valence, topo.valence(v));
  }
  q.max_mirror_error = 0.0;
  if (static_cast<int>(mirror.size()) == mesh.num_vertices()) {
    for (int v = 0; v < mesh.num_vertices(); ++v) {
      const int m = mirror[static_cast<size_t>(v)];
      if (m < 0 || m >= mesh.num_vertices()) {
        q.max_mirror_error = std::numeric_limits<double>::infinity();
        break;
      }
      if (m == v) ++q.num_midline_vertices;
      Eigen::Vector3d r = mesh.V.row(v).transpose();
      r.x() = -r.x();
      q.max_mirror_error = std::max(q.max_mirror_error, (mesh.V.row(m).transpose() - r).norm() / diag);
    }
  } else {
    q.max_mirror_error = std::numeric_limits<double>::infinity();
  }
  if (ict) {
    std::vector<int> measured;
    for (int v = 0; v < ict->skin.num_vertices(); ++v)
      if (ict->skin.V(v, 1) > neck_cut_y) measured.push_back(v);
    RowMatX3d queries(static_cast<Eigen::Index>(measured.size()), 3);
    for (size_t i = 0; i < measured.size(); ++i) queries.row(static_cast<Eigen::Index>(i)) = ict->skin.V.row(measured[i]);
    const MeshIndex index(mesh);
    const ClosestPoints cp = index.closest_points(queries);
    const std::vector<char> ear = ict_ear_vertices(*ict);
    std::vector<char> hidden(static_cast<size_t>(ict->skin.num_vertices()), 0);
    for (int v : inner_lip) hidden[static_cast<size_t>(v)] = 1;
    double sum = 0, ear_sum = 0, vis_sum = 0;
    int ear_n = 0, vis_n = 0;
    for (size_t i = 0; i < measured.size(); ++i) {
      const double dist = cp.distance(static_cast<Eigen::Index>(i));
      const int v = measured[i];
      sum += dist;
      if (dist > q.fidelity_max) q.fidelity_max = dist, q.fidelity_max_vertex = v;
      if (ear[static_cast<size_t>(v)]) ear_sum += dist, ++ear_n, q.ear_fidelity_max = std::max(q.ear_fidelity_max, dist);
      if (!hidden[static_cast<size_t>(v)]) {
        vis_sum += dist;
        ++vis_n;
        if (dist > q.visible_fidelity_max) q.visible_fidelity_max = dist, q.visible_fidelity_max_vertex = v;
      }
    }
    q.num_ict_vertices_measured = static_cast<int>(measured.size());
    q.num_ict_ear_vertices = ear_n;
    q.fidelity_mean = measured.empty() ? 0.0 : sum / static_cast<double>(measured.size());
    q.ear_fidelity_mean = ear_n ? ear_sum / ear_n : 0.0;
    q.visible_fidelity_mean = vis_n ? vis_sum / vis_n : 0.0;
  }
  return q;
}

ControlMesh build_control_mesh(const IctHead& ict, const ControlMeshOptions& options) {
  if (ict.landmarks68.size() != 68) throw InvalidInput("ICT head has no 68 landmarks");
  const double y_cut = ict.skin.V(ict.landmarks68[8], 1) - options.neck_cut_below_chin;
  const DenseHalf dense = build_dense_half(ict, options, y_cut);

  // Compact the dense half (drop unused vertices) and check it is a disc.
  std::vector<int> new_id(dense.P.size(), -1);
  std::vector<Eigen::Vector3d> P;
  std::vector<std::array<int, 3>> T = dense.T;
  for (auto& t : T)
    for (int& v : t) {
      if (new_id[static_cast<size_t>(v)] < 0) {
        new_id[static_cast<size_t>(v)] = static_cast<int>(P.size());
        P.push_back(dense.P[static_cast<size_t>(v)]);
      }
      v = new_id[static_cast<size_t>(v)];
    }
  const TriMesh half = to_trimesh(P, T);
  {
    const Topology topo = build_topology(half);
    if (topo.boundary_loops.size() != 1 || topo.num_components != 1 || !topo.nonmanifold_edges.empty() ||
        !topo.nonmanifold_vertices.empty())
      throw ProcessingError("the closed half of the ICT skin is not a disc (" +
                            std::to_string(topo.boundary_loops.size()) + " boundary loops, " +
                            std::to_string(topo.num_components) + " components)");
  }

  ZoneRemeshInput in;
  in.V = half.V;
  in.F = half.F;
  in.face_zone = dense.zone;
  auto mapped = [&](int v) { return new_id[static_cast<size_t>(v)]; };
  for (size_t i = 0; i + 1 < dense.lip_chain.size(); ++i)
    in.constrained_edges.push_back({mapped(dense.lip_chain[i]), mapped(dense.lip_chain[i + 1])});
  for (size_t i = 0; i < dense.eye_rim.size(); ++i)
    in.constrained_edges.push_back({mapped(dense.eye_rim[i]), mapped(dense.eye_rim[(i + 1) % dense.eye_rim.size()])});
  // Fixed: lip line ends (midline, mouth corner) and the neck-midline corners.
  in.fixed_vertices.push_back(mapped(dense.lip_chain.front()));
  in.fixed_vertices.push_back(mapped(dense.lip_chain.back()));
  for (int v = 0; v < half.num_vertices(); ++v)
    if (half.V(v, 0) == 0.0 && half.V(v, 1) == y_cut) in.fixed_vertices.push_back(v);
  if (in.fixed_vertices.size() != 4)
    throw ProcessingError("the neck cut does not cross the midline twice (" +
                          std::to_string(in.fixed_vertices.size() - 2) + " crossings)");

  const MeshIndex surface(half);
  ZoneRemeshOptions ro;
  ro.zone_edge_length = {options.scalp_edge_length, options.face_edge_length, options.feature_edge_length,
                         options.ear_edge_length};
  ro.zone_order = {kScalp, kFace, kFeature, kEar};
  ro.iterations = options.iterations;
  ro.relaxation_steps = options.relaxation_steps;
  ro.final_iterations = options.final_smoothing_iterations;
  ro.project = [&surface](const Eigen::Vector3d& p) { return Eigen::Vector3d(surface.closest_point(p).point); };
  ZoneRemeshResult r = remesh_by_zones(in, ro);

  // Dense polylines the constrained vertices belong on.
  std::vector<std::array<Eigen::Vector3d, 2>> lip_segs, rim_segs, mid_segs, neck_segs;
  for (size_t i = 0; i + 1 < dense.lip_chain.size(); ++i)
    lip_segs.push_back({dense.P[static_cast<size_t>(dense.lip_chain[i])], dense.P[static_cast<size_t>(dense.lip_chain[i + 1])]});
  for (size_t i = 0; i < dense.eye_rim.size(); ++i)
    rim_segs.push_back({dense.P[static_cast<size_t>(dense.eye_rim[i])],
                        dense.P[static_cast<size_t>(dense.eye_rim[(i + 1) % dense.eye_rim.size()])]});
  {
    const HalfChains dc = find_chains(half, {}, in.fixed_vertices, {}, {});
    for (size_t i = 0; i + 1 < dc.midline.size(); ++i)
      mid_segs.push_back({half.V.row(dc.midline[i]).transpose(), half.V.row(dc.midline[i + 1]).transpose()});
    for (size_t i = 0; i + 1 < dc.neck.size(); ++i)
      neck_segs.push_back({half.V.row(dc.neck[i]).transpose(), half.V.row(dc.neck[i + 1]).transpose()});
  }

  // CGAL slides constrained vertices along chords of their polylines without
  // projecting them: put them back on the dense curves, then relax the
  // interior once more with the constrained vertices held.
  TriMesh h;
  h.V = r.V;
  h.F = r.F;
  HalfChains chains = find_chains(h, r.constrained_edges, r.fixed_vertices, lip_segs, rim_segs);
  auto put_on = [&](const std::vector<int>& chain, const std::vector<std::array<Eigen::Vector3d, 2>>& segs) {
    for (int v : chain)
      if (std::find(r.fixed_vertices.begin(), r.fixed_vertices.end(), v) == r.fixed_vertices.end())
        h.V.row(v) = closest_on_segments(h.V.row(v).transpose(), segs).transpose();
  };
  put_on(chains.midline, mid_segs);
  put_on(chains.neck, neck_segs);
  put_on(chains.lip, lip_segs);
  put_on(chains.rim, rim_segs);
  if (options.final_smoothing_iterations > 0) {
    ZoneRemeshInput in2;
    in2.V = h.V;
    in2.F = h.F;
    in2.face_zone = r.face_zone;
    for (size_t i = 0; i + 1 < chains.lip.size(); ++i) in2.constrained_edges.push_back({chains.lip[i], chains.lip[i + 1]});
    for (size_t i = 0; i < chains.rim.size(); ++i)
      in2.constrained_edges.push_back({chains.rim[i], chains.rim[(i + 1) % chains.rim.size()]});
    in2.fixed_vertices = r.fixed_vertices;
    ZoneRemeshOptions ro2 = ro;
    ro2.zone_order.clear();
    ro2.final_iterations = options.final_smoothing_iterations;
    ro2.relax_constraints = false;
    r = remesh_by_zones(in2, ro2);
    h.V = r.V;
    h.F = r.F;
    chains = find_chains(h, r.constrained_edges, r.fixed_vertices, lip_segs, rim_segs);
  }
  const std::vector<int>& midline = chains.midline;
  const std::vector<int>& neck = chains.neck;
  std::vector<char> is_mid(static_cast<size_t>(h.num_vertices()), 0);
  for (int v : midline) {
    h.V(v, 0) = 0.0;
    is_mid[static_cast<size_t>(v)] = 1;
  }
  for (int v : neck) h.V(v, 1) = y_cut;
  {
    std::vector<std::array<int, 2>> keep;
    for (size_t i = 0; i + 1 < chains.lip.size(); ++i) keep.push_back({chains.lip[i], chains.lip[i + 1]});
    for (size_t i = 0; i < chains.rim.size(); ++i) keep.push_back({chains.rim[i], chains.rim[(i + 1) % chains.rim.size()]});
    limit_valence(h, is_mid, keep, options.max_valence);
  }
  const Topology ht = build_topology(h);
  if (ht.boundary_loops.size() != 1 || !ht.nonmanifold_edges.empty() || !ht.nonmanifold_vertices.empty())
    throw ProcessingError("remeshed half is not a disc");
  // An interior edge joining two midline vertices would be its own mirror
  // image and make the welded mesh non-manifold.
  for (size_t e = 0; e < ht.edges.size(); ++e)
    if (!ht.is_boundary_edge(static_cast<int>(e)) && is_mid[static_cast<size_t>(ht.edges[e][0])] &&
        is_mid[static_cast<size_t>(ht.edges[e][1])])
      throw ProcessingError("remeshing joined two midline vertices by an interior edge");

  // Mirror and weld.
  const int nh = h.num_vertices();
  std::vector<int> copy(static_cast<size_t>(nh));
  int nfull = nh;
  for (int v = 0; v < nh; ++v) copy[static_cast<size_t>(v)] = is_mid[static_cast<size_t>(v)] ? v : nfull++;
  ControlMesh out;
  out.neck_cut_y = y_cut;
  out.mouth_zip_ring = dense.zip_ring;
  out.mesh.V.resize(nfull, 3);
  out.mirror.assign(static_cast<size_t>(nfull), -1);
  for (int v = 0; v < nh; ++v) {
    const int m = copy[static_cast<size_t>(v)];
    out.mesh.V.row(m) << -h.V(v, 0), h.V(v, 1), h.V(v, 2);
    out.mesh.V.row(v) = h.V.row(v);
    out.mirror[static_cast<size_t>(v)] = m;
    out.mirror[static_cast<size_t>(m)] = v;
  }
  const int fh = h.num_faces();
  out.mesh.F.resize(2 * fh, 3);
  for (int f = 0; f < fh; ++f) {
    out.mesh.F.row(f) = h.F.row(f);
    out.mesh.F.row(fh + f) << copy[static_cast<size_t>(h.F(f, 0))], copy[static_cast<size_t>(h.F(f, 2))],
        copy[static_cast<size_t>(h.F(f, 1))];
  }
  {
    const Topology ft = build_topology(out.mesh);
    if (ft.boundary_loops.size() != 1)
      throw ProcessingError("control mesh has " + std::to_string(ft.boundary_loops.size()) + " boundary loops");
    out.neck_loop = ft.boundary_loops[0];
  }
  const int corner = r.fixed_vertices[1];
  out.mouth_corners = {copy[static_cast<size_t>(corner)], corner};
  std::vector<std::array<int, 2>> lip_half, rim_half;
  for (size_t i = 0; i + 1 < chains.lip.size(); ++i) lip_half.push_back({chains.lip[i], chains.lip[i + 1]});
  for (size_t i = 0; i < chains.rim.size(); ++i) rim_half.push_back({chains.rim[i], chains.rim[(i + 1) % chains.rim.size()]});
  for (size_t i = chains.lip.size() - 1; i > 0; --i)
    out.lip_line_edges.push_back({copy[static_cast<size_t>(chains.lip[i])], copy[static_cast<size_t>(chains.lip[i - 1])]});
  for (const auto& e : lip_half) out.lip_line_edges.push_back(e);
  for (const auto& e : rim_half) {
    out.left_eye_rim_edges.push_back(e);
    out.right_eye_rim_edges.push_back({copy[static_cast<size_t>(e[1])], copy[static_cast<size_t>(e[0])]});
  }

  // Origins.
  out.origin.assign(static_cast<size_t>(nfull), VertexOrigin::Skin);
  {
    std::vector<char> on_rim(static_cast<size_t>(nh), 0), on_lip(static_cast<size_t>(nh), 0);
    for (const auto& e : rim_half) on_rim[static_cast<size_t>(e[0])] = on_rim[static_cast<size_t>(e[1])] = 1;
    for (const auto& e : lip_half) on_lip[static_cast<size_t>(e[0])] = on_lip[static_cast<size_t>(e[1])] = 1;
    for (int v = 0; v < nh; ++v) {
      VertexOrigin o = VertexOrigin::Skin;
      if (on_lip[static_cast<size_t>(v)]) {
        o = VertexOrigin::MouthClosure;
      } else if (!on_rim[static_cast<size_t>(v)]) {
        const ClosestPoint cp = surface.closest_point(h.V.row(v).transpose());
        if (cp.found() && dense.cap[static_cast<size_t>(cp.face)]) o = VertexOrigin::LeftEyeCap;
      }
      out.origin[static_cast<size_t>(v)] = o;
      const int m = copy[static_cast<size_t>(v)];
      if (m != v) out.origin[static_cast<size_t>(m)] = o == VertexOrigin::LeftEyeCap ? VertexOrigin::RightEyeCap : o;
    }
  }
  out.ict_inner_lip_vertices = dense.inner_lip;
  out.diagnostics = evaluate_control_mesh(out.mesh, out.mirror, &ict, y_cut, out.ict_inner_lip_vertices);
  return out;
}

}  // namespace headforge::generic
