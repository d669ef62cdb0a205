#include "headforge/generic/annotate.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <queue>
#include <set>

#include "headforge/core/errors.h"
#include "headforge/core/geometry.h"
#include "headforge/core/mesh_index.h"
#include "headforge/core/point_index.h"
#include "headforge/core/topology.h"

namespace headforge::generic {

namespace {

using Vec3 = Eigen::Vector3d;

// ---------------------------------------------------------------- 68 points

std::vector<std::string> make_multipie_names() {
  std::vector<std::string> n;
  auto two = [](int i) { return (i < 10 ? "0" : "") + std::to_string(i); };
  for (int i = 0; i <= 16; ++i) n.push_back("jaw_" + two(i));
  for (int i = 0; i < 5; ++i) n.push_back("brow_right_" + std::to_string(i));
  for (int i = 0; i < 5; ++i) n.push_back("brow_left_" + std::to_string(i));
  for (int i = 0; i < 4; ++i) n.push_back("nose_bridge_" + std::to_string(i));
  for (int i = 0; i < 5; ++i) n.push_back("nose_base_" + std::to_string(i));
  for (int i = 0; i < 6; ++i) n.push_back("eye_right_" + std::to_string(i));
  for (int i = 0; i < 6; ++i) n.push_back("eye_left_" + std::to_string(i));
  for (int i = 0; i < 12; ++i) n.push_back("lip_outer_" + two(i));
  for (int i = 0; i < 8; ++i) n.push_back("lip_inner_" + std::to_string(i));
  return n;
}

/// Mirror partner of Multi-PIE point i (0-based).
int multipie_mirror(int i) {
  if (i <= 16) return 16 - i;
  if (i <= 26) return 43 - i;
  if (i <= 30) return i;
  if (i <= 35) return 66 - i;
  if (i <= 47) {
    static const int eye[12] = {45, 44, 43, 42, 47, 46, 39, 38, 37, 36, 41, 40};
    return eye[i - 36];
  }
  if (i <= 54) return 102 - i;
  if (i <= 59) return 114 - i;
  if (i <= 64) return 124 - i;
  return 132 - i;
}

// ---------------------------------------------------------------- helpers

Vec3 row(const RowMatX3d& V, int i) { return V.row(i).transpose(); }

int extreme(const std::vector<int>& cand, const RowMatX3d& V, const Vec3& dir) {
  int best = -1;
  double bv = -std::numeric_limits<double>::infinity();
  for (int i : cand) {
    const double v = row(V, i).dot(dir);
    if (v > bv) bv = v, best = i;
  }
  return best;
}

template <class Pred>
std::vector<int> filter(const std::vector<int>& cand, Pred pred) {
  std::vector<int> out;
  for (int i : cand)
    if (pred(i)) out.push_back(i);
  return out;
}

/// The candidate deepest behind the chord a→b of the midline profile (in the
/// y–z plane; "behind" is away from +Z), among candidates strictly between a
/// and b in height.
int deepest_behind_chord(const std::vector<int>& cand, const RowMatX3d& V, int a, int b) {
  const Eigen::Vector2d pa(V(a, 1), V(a, 2)), pb(V(b, 1), V(b, 2));
  Eigen::Vector2d d = (pb - pa).normalized();
  Eigen::Vector2d n(-d.y(), d.x());
  if (n.y() < 0) n = -n;  // anterior normal (+z component)
  const double ylo = std::min(pa.x(), pb.x()), yhi = std::max(pa.x(), pb.x());
  int best = -1;
  double depth = -std::numeric_limits<double>::infinity();
  for (int i : cand) {
    const Eigen::Vector2d p(V(i, 1), V(i, 2));
    if (p.x() <= ylo || p.x() >= yhi) continue;
    const double dd = -(p - pa).dot(n);
    if (dd > depth) depth = dd, best = i;
  }
  return best;
}

[[noreturn]] void not_found(const std::string& what) {
  throw ProcessingError("generic head annotation: could not locate " + what +
                        " on the ICT skin (is the input the ICT neutral head in millimetres?)");
}

int require(int v, const std::string& what) {
  if (v < 0) not_found(what);
  return v;
}

bool point_in_polygon(const std::vector<Eigen::Vector2d>& poly, const Eigen::Vector2d& p) {
  bool inside = false;
  for (size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const auto& a = poly[i];
    const auto& b = poly[j];
    if ((a.y() > p.y()) != (b.y() > p.y()) && p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x())
      inside = !inside;
  }
  return inside;
}

/// A polygon (x, y) of points scaled about their centroid.
std::vector<Eigen::Vector2d> frontal_polygon(const std::vector<Vec3>& pts, double scale) {
  Eigen::Vector2d c = Eigen::Vector2d::Zero();
  for (const Vec3& p : pts) c += p.head<2>();
  c /= double(pts.size());
  std::vector<Eigen::Vector2d> poly;
  for (const Vec3& p : pts) poly.push_back(c + scale * (p.head<2>() - c));
  return poly;
}

// ---------------------------------------------------------------- ear outline

/// The ear's outline seen from the side: the convex hull of its points in the
/// (z, y) plane, counter-clockwise.
struct EarOutline {
  std::vector<Eigen::Vector2d> hull;

  bool in(double z, double y) const {
    const Eigen::Vector2d p(z, y);
    for (size_t i = 0; i < hull.size(); ++i) {
      const Eigen::Vector2d a = hull[i], b = hull[(i + 1) % hull.size()];
      if ((b - a).x() * (p - a).y() - (b - a).y() * (p - a).x() < 0) return false;
    }
    return hull.size() >= 3;
  }
  double distance_to_contour(double z, double y) const {
    const Eigen::Vector2d p(z, y);
    double best = std::numeric_limits<double>::infinity();
    for (size_t i = 0; i < hull.size(); ++i) {
      const Eigen::Vector2d a = hull[i], b = hull[(i + 1) % hull.size()];
      const double len2 = (b - a).squaredNorm();
      const double t = len2 > 0 ? std::clamp((p - a).dot(b - a) / len2, 0.0, 1.0) : 0.0;
      best = std::min(best, (a + t * (b - a) - p).norm());
    }
    return best;
  }
};

/// Convex hull (Andrew's monotone chain) of points, counter-clockwise.
std::vector<Eigen::Vector2d> convex_hull(std::vector<Eigen::Vector2d> p) {
  std::sort(p.begin(), p.end(), [](const auto& a, const auto& b) { return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y()); });
  if (p.size() < 3) return p;
  std::vector<Eigen::Vector2d> h(2 * p.size());
  auto cross = [](const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return (a - o).x() * (b - o).y() - (a - o).y() * (b - o).x();
  };
  size_t k = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && cross(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  for (size_t i = p.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && cross(h[k - 2], h[k - 1], p[i - 1]) <= 0) --k;
    h[k++] = p[i - 1];
  }
  h.resize(k - 1);
  return h;
}

/// Largest edge-connected component of a vertex set.
std::vector<char> largest_component(const Topology& topo, const std::vector<char>& in) {
  std::vector<int> comp(in.size(), -1);
  int best = -1;
  size_t best_size = 0;
  int ncomp = 0;
  for (size_t s = 0; s < in.size(); ++s) {
    if (!in[s] || comp[s] >= 0) continue;
    std::vector<int> stack{int(s)};
    comp[s] = ncomp;
    size_t size = 0;
    while (!stack.empty()) {
      const int v = stack.back();
      stack.pop_back();
      ++size;
      for (const int* w = topo.ring_begin(v); w != topo.ring_end(v); ++w)
        if (in[*w] && comp[*w] < 0) comp[*w] = ncomp, stack.push_back(*w);
    }
    if (size > best_size) best_size = size, best = ncomp;
    ++ncomp;
  }
  std::vector<char> out(in.size(), 0);
  for (size_t v = 0; v < in.size(); ++v) out[v] = comp[v] == best && best >= 0;
  return out;
}

/// The points of the midline profile by their definitions
/// (docs/generic_annotations.md), among the points V(midline) on x = 0: the
/// ICT midline vertices, or points on a control mesh's midline curve. `lm`
/// are the 68 landmark positions on the same surface, `tragus_y` the height
/// of the tragus. Returns (name, index into V), in a fixed order.
std::vector<std::pair<std::string, int>> midline_profile(const RowMatX3d& V, const std::vector<int>& midline,
                                                         const std::vector<Vec3>& lm68, double tragus_y,
                                                         double menton_depth_mm) {
  auto lm = [&](int i) { return lm68[i]; };
  const std::vector<int> front = filter(midline, [&](int v) { return V(v, 2) > 0.0; });
  // Reference heights from the 68 landmarks.
  double brow_y = -1e300;
  for (int i = 17; i <= 26; ++i) brow_y = std::max(brow_y, lm(i).y());
  const double inner_brow_y = 0.5 * (lm(21).y() + lm(22).y());
  const Vec3 subnasal68 = lm(33), lower_lip68 = lm(57), chin68 = lm(8);

  const int vertex = extreme(midline, V, Vec3::UnitY());
  const int pronasale = extreme(front, V, Vec3::UnitZ());
  const int glabella = extreme(
      filter(front, [&](int v) { return V(v, 1) >= inner_brow_y - 10.0 && V(v, 1) <= brow_y + 20.0; }), V,
      Vec3::UnitZ());
  require(glabella, "glabella");
  const int nasion = deepest_behind_chord(front, V, glabella, pronasale);
  require(nasion, "nasion");
  // Rhinion: on the nasal dorsum half-way down from nasion to pronasale.
  const double rh_y = 0.5 * (V(nasion, 1) + V(pronasale, 1));
  int rhinion = -1;
  {
    double best = 1e300;
    for (int v : front)
      if (V(v, 1) < V(nasion, 1) && V(v, 1) > V(pronasale, 1) && V(v, 2) > V(nasion, 2) - 1.0 &&
          std::abs(V(v, 1) - rh_y) < best)
        best = std::abs(V(v, 1) - rh_y), rhinion = v;
  }
  require(rhinion, "rhinion");
  // Stomion: where the lips meet, the midline inner-lip points of the 68.
  const Vec3 stomion_mid = 0.5 * (lm(62) + lm(66));
  const int labrale_superius = extreme(
      filter(front, [&](int v) { return V(v, 1) > stomion_mid.y() && V(v, 1) < subnasal68.y(); }), V, Vec3::UnitZ());
  require(labrale_superius, "labrale superius");
  const int subnasale = deepest_behind_chord(
      filter(front, [&](int v) { return V(v, 2) < V(pronasale, 2) - 5.0; }), V, labrale_superius, pronasale);
  require(subnasale, "subnasale");
  int mid_philtrum = -1;
  {
    const double y = 0.5 * (V(subnasale, 1) + V(labrale_superius, 1));
    double best = 1e300;
    for (int v : front)
      if (V(v, 1) > V(labrale_superius, 1) && V(v, 1) < V(subnasale, 1) && V(v, 2) > V(subnasale, 2) - 3.0 &&
          std::abs(V(v, 1) - y) < best)
        best = std::abs(V(v, 1) - y), mid_philtrum = v;
  }
  require(mid_philtrum, "mid-philtrum");
  const int labrale_inferius = extreme(
      filter(front, [&](int v) { return V(v, 1) < stomion_mid.y() && V(v, 1) > lower_lip68.y() - 3.0; }), V,
      Vec3::UnitZ());
  require(labrale_inferius, "labrale inferius");
  const int pogonion = extreme(
      filter(front, [&](int v) { return V(v, 1) < lower_lip68.y() - 5.0 && V(v, 1) > chin68.y() - 10.0; }), V,
      Vec3::UnitZ());
  require(pogonion, "pogonion");
  const int mentolabial = deepest_behind_chord(front, V, labrale_inferius, pogonion);
  require(mentolabial, "mentolabial sulcus");
  const int menton = extreme(filter(front,
                                    [&](int v) {
                                      return V(v, 1) < V(pogonion, 1) && V(v, 2) >= V(pogonion, 2) - menton_depth_mm;
                                    }),
                             V, -Vec3::UnitY());
  require(menton, "menton");
  const int gnathion = extreme(
      filter(front, [&](int v) { return V(v, 1) <= V(pogonion, 1) && V(v, 1) >= V(menton, 1) &&
                                        V(v, 2) >= V(menton, 2) - 1e-9; }),
      V, Vec3(0, -1, 1).normalized());
  require(gnathion, "gnathion");

  int stomion = -1;
  {
    double best = 1e300;
    for (int v : front) {
      const double d = (Eigen::Vector2d(V(v, 1), V(v, 2)) - Eigen::Vector2d(stomion_mid.y(), stomion_mid.z())).norm();
      if (d < best) best = d, stomion = v;
    }
  }
  const int opisthocranion = extreme(filter(midline, [&](int v) { return V(v, 1) > tragus_y; }), V, -Vec3::UnitZ());
  std::vector<std::pair<std::string, int>> out = {
      {"vertex", vertex},           {"opisthocranion", opisthocranion},
      {"glabella", glabella},       {"nasion", nasion},
      {"rhinion", rhinion},         {"pronasale", pronasale},
      {"subnasale", subnasale},     {"mid_philtrum", mid_philtrum},
      {"labrale_superius", labrale_superius}, {"stomion", stomion},
      {"labrale_inferius", labrale_inferius}, {"mentolabial_sulcus", mentolabial},
      {"pogonion", pogonion},       {"gnathion", gnathion},
      {"menton", menton}};
  for (const auto& p : out) require(p.second, p.first);
  return out;
}

}  // namespace

const std::vector<std::string>& multipie68_names() {
  static const std::vector<std::string> names = make_multipie_names();
  return names;
}

int IctFeatures::find(const std::string& name) const {
  for (const auto& p : points)
    if (p.first == name) return p.second;
  return -1;
}

// ============================================================ ICT features

IctFeatures locate_ict_features(const IctHead& ict, const AnnotateOptions& o) {
  const TriMesh& skin = ict.skin;
  const RowMatX3d& V = skin.V;
  const int n = skin.num_vertices();
  if (n == 0 || skin.num_faces() == 0) throw InvalidInput("ICT head has an empty skin mesh");
  if (ict.landmarks68.size() != 68) throw InvalidInput("ICT head must list 68 landmark vertices");
  for (int v : ict.landmarks68)
    if (v < 0 || v >= n) throw InvalidInput("ICT landmark vertex " + std::to_string(v) + " is not a skin vertex");
  IctFeatures out;
  auto lm = [&](int i) { return row(V, ict.landmarks68[i]); };
  auto add = [&](const std::string& name, int v) { out.points.push_back({name, require(v, name)}); };

  // Mirror map of the skin vertices.
  {
    const PointIndex index(V);
    RowMatX3d R = V;
    R.col(0) *= -1.0;
    Eigen::VectorXi idx;
    Eigen::VectorXd sq;
    index.nearest(R, idx, sq);
    out.mirror.assign(idx.data(), idx.data() + n);
  }
  const double diag = bounding_box(V).diagonal();
  const double mid_eps = 1e-6 * diag;
  std::vector<int> midline, left, all(n);
  for (int v = 0; v < n; ++v) {
    all[v] = v;
    if (std::abs(V(v, 0)) <= mid_eps) midline.push_back(v);
    if (V(v, 0) > mid_eps) left.push_back(v);
  }
  if (midline.size() < 20) not_found("the midline (vertices on x = 0)");
  const std::vector<int> front = filter(midline, [&](int v) { return V(v, 2) > 0.0; });

  const Vec3 chin68 = lm(8);
  double brow_y = -1e300;
  for (int i = 17; i <= 26; ++i) brow_y = std::max(brow_y, lm(i).y());

  // ---- left ear: the flap stands off the head surface a ray towards the midline reaches next
  const Topology topo = build_topology(skin);
  const RowMatX3d N = vertex_normals(skin);
  const MeshIndex index(skin);
  const double x_out = bounding_box(V).max.x() + 10.0;
  const double ear_y_lo = chin68.y(), ear_y_hi = brow_y + 40.0;
  std::vector<int> side = filter(left, [&](int v) {
    return V(v, 0) > 0.5 * lm(16).x() && V(v, 1) > ear_y_lo && V(v, 1) < ear_y_hi && V(v, 2) < lm(16).z();
  });
  RowMatX3d orig(side.size(), 3), dirs(side.size(), 3);
  for (size_t k = 0; k < side.size(); ++k) {
    orig.row(k) << x_out, V(side[k], 1), V(side[k], 2);
    dirs.row(k) << -1.0, 0.0, 0.0;
  }
  const AllRayHits hits = index.all_hits(orig, dirs);
  std::vector<char> flap(n, 0), visible(n, 0);
  for (size_t k = 0; k < side.size(); ++k) {
    const int v = side[k];
    double head_x = -1e300, first_x = -1e300;
    bool first = true;
    for (int h = hits.offsets[k]; h < hits.offsets[k + 1]; ++h) {
      const RayHit& hit = hits.hits[h];
      if (hit.point.x() <= 0.0) break;
      if (first) first_x = hit.point.x(), first = false;
      if (hit.front_facing) head_x = hit.point.x();  // the last entry before the midline
    }
    if (!first && std::abs(first_x - V(v, 0)) < 0.3) visible[v] = 1;
    if (head_x > -1e299 && V(v, 0) > head_x + o.ear_flap_gap_mm) flap[v] = 1;
  }
  flap = largest_component(topo, flap);
  int flap_count = 0;
  for (char c : flap) flap_count += c;
  if (flap_count < 20) not_found("the left ear");
  // The flap is the free rim (helix and lobe); the front of the ear (helix
  // root, tragus, antihelix) is attached. It stands out of the smooth head
  // surface around the ear: a quadratic x = h(y, z) fitted to the visible
  // skin in a ring 12..40 mm around the flap's outline.
  std::vector<Eigen::Vector2d> flap_pts;
  for (int v = 0; v < n; ++v)
    if (flap[v]) flap_pts.push_back({V(v, 2), V(v, 1)});
  EarOutline mask{convex_hull(flap_pts)};
  Eigen::Matrix<double, 6, 1> h_coef;
  {
    Eigen::MatrixXd A(0, 6);
    std::vector<Eigen::Matrix<double, 1, 6>> rows;
    std::vector<double> rhs;
    for (int v : side) {
      if (!visible[v] || mask.in(V(v, 2), V(v, 1))) continue;
      const double d = mask.distance_to_contour(V(v, 2), V(v, 1));
      if (d < 12.0 || d > 40.0) continue;
      const double y = V(v, 1), z = V(v, 2);
      Eigen::Matrix<double, 1, 6> r;
      r << 1, y, z, y * y, y * z, z * z;
      rows.push_back(r);
      rhs.push_back(V(v, 0));
    }
    if (rows.size() < 20) not_found("the head surface around the left ear");
    A.resize(rows.size(), 6);
    Eigen::VectorXd b(rows.size());
    for (size_t k = 0; k < rows.size(); ++k) A.row(k) = rows[k], b(k) = rhs[k];
    h_coef = A.colPivHouseholderQr().solve(b);
  }
  auto head_x = [&](int v) {
    const double y = V(v, 1), z = V(v, 2);
    Eigen::Matrix<double, 1, 6> r;
    r << 1, y, z, y * y, y * z, z * z;
    return r.dot(h_coef);
  };
  std::vector<char> stand(n, 0);
  for (int v : side)
    if (flap[v] || (visible[v] && mask.distance_to_contour(V(v, 2), V(v, 1)) < 12.0 &&
                    V(v, 0) - head_x(v) > o.ear_protrusion_mm))
      stand[v] = 1;
  stand = largest_component(topo, stand);
  std::vector<Eigen::Vector2d> stand_pts;
  for (int v = 0; v < n; ++v)
    if (stand[v]) stand_pts.push_back({V(v, 2), V(v, 1)});
  mask = EarOutline{convex_hull(stand_pts)};
  std::vector<char> ear(n, 0), behind(n, 0);
  for (int v : side) {
    const bool in_mask = mask.in(V(v, 2), V(v, 1));
    if (stand[v] || (visible[v] && in_mask)) ear[v] = 1;
    if (flap[v] && N(v, 0) < 0.0) behind[v] = 1;
    if (!ear[v] && !visible[v] && in_mask) behind[v] = 1;
  }
  for (int v = 0; v < n; ++v) {
    if (flap[v]) out.left_ear_flap.push_back(v);
    if (ear[v]) out.left_ear.push_back(v);
    if (behind[v]) out.left_behind_ear.push_back(v);
  }
  // ---- 14 ear feature points (seed 003 Fig. 8), in the side view (z, y)
  double ymin = 1e300, ymax = -1e300;
  for (const auto& c : mask.hull) ymin = std::min(ymin, c.y()), ymax = std::max(ymax, c.y());
  const double H = ymax - ymin;
  auto contour_extreme = [&](double degrees) {
    const double a = degrees * M_PI / 180.0;
    const Eigen::Vector2d d(std::cos(a), std::sin(a));
    Eigen::Vector2d best = mask.hull.front();
    for (const auto& c : mask.hull)
      if (c.dot(d) > best.dot(d)) best = c;
    return best;
  };
  std::vector<int> ear_visible = filter(out.left_ear, [&](int v) { return visible[v] != 0; });
  std::vector<int> ear_all = out.left_ear;
  if (ear_visible.empty()) not_found("the visible side of the left ear");
  auto lift = [&](const Eigen::Vector2d& p) {  // the ear vertex seen at (z, y), the most lateral on ties
    int best = -1;
    double bd = 1e300;
    for (int v : ear_all) {
      const double d = (Eigen::Vector2d(V(v, 2), V(v, 1)) - p).squaredNorm() - 1e-6 * V(v, 0);
      if (d < bd) bd = d, best = v;
    }
    return best;
  };
  // The rim, going from the front of the helix root over the top, back and lobe.
  const double rim_angles[9] = {45.0, 90.0, 135.0, 157.5, 180.0, 225.0, 270.0, 292.5, 337.5};
  std::vector<int> ear14;
  for (double a : rim_angles) ear14.push_back(lift(contour_extreme(a)));
  // The lobe's front (p8) is often one hull corner with p7: take the point
  // half-way along the outline between p7 and p9 instead (the short way).
  {
    const Eigen::Vector2d a = contour_extreme(270.0), b = contour_extreme(337.5);
    const size_t m = mask.hull.size();
    size_t ia = 0, ib = 0;
    for (size_t i = 0; i < m; ++i) {
      if (mask.hull[i] == a) ia = i;
      if (mask.hull[i] == b) ib = i;
    }
    auto walk = [&](int step) {  // polyline from a to b along the hull
      std::vector<Eigen::Vector2d> path{mask.hull[ia]};
      for (size_t i = ia; i != ib;) {
        i = (i + m + step) % m;
        path.push_back(mask.hull[i]);
      }
      return path;
    };
    auto length = [](const std::vector<Eigen::Vector2d>& p) {
      double l = 0;
      for (size_t i = 1; i < p.size(); ++i) l += (p[i] - p[i - 1]).norm();
      return l;
    };
    const auto fwd = walk(1), bwd = walk(-1);
    const auto& path = length(fwd) < length(bwd) ? fwd : bwd;
    double half = 0.5 * length(path);
    Eigen::Vector2d mid = path.front();
    for (size_t i = 1; i < path.size(); ++i) {
      const double seg = (path[i] - path[i - 1]).norm();
      if (seg >= half && seg > 0) {
        mid = path[i - 1] + (half / seg) * (path[i] - path[i - 1]);
        break;
      }
      half -= seg;
      mid = path[i];
    }
    ear14[7] = lift(mid);
  }
  auto interior = [&](int v, double frac) { return mask.distance_to_contour(V(v, 2), V(v, 1)) > frac * H; };
  const int concha = extreme(filter(ear_visible, [&](int v) { return interior(v, 0.15); }), V, -Vec3::UnitX());
  require(concha, "the concha of the left ear");
  const double zc = V(concha, 2), yc = V(concha, 1);
  const int tragus = extreme(
      filter(ear_visible, [&](int v) { return V(v, 2) > zc + 0.08 * H && std::abs(V(v, 1) - yc) < 0.1 * H; }), V,
      Vec3::UnitX());
  const int antitragus = extreme(filter(ear_visible,
                                        [&](int v) {
                                          return V(v, 1) < yc - 0.05 * H && V(v, 1) > yc - 0.25 * H &&
                                                 V(v, 2) < zc + 0.1 * H && V(v, 2) > zc - 0.1 * H;
                                        }),
                                 V, Vec3::UnitX());
  const int antihelix = extreme(filter(ear_visible,
                                       [&](int v) {
                                         return V(v, 2) < zc - 0.1 * H && V(v, 1) > yc - 0.1 * H &&
                                                V(v, 1) < yc + 0.3 * H && interior(v, 0.15);
                                       }),
                                V, Vec3::UnitX());
  const int fossa = extreme(
      filter(ear_visible, [&](int v) { return V(v, 1) > yc + 0.35 * H && interior(v, 0.08); }), V, -Vec3::UnitX());
  ear14.push_back(require(tragus, "the tragus"));
  ear14.push_back(require(antitragus, "the antitragus"));
  ear14.push_back(concha);
  ear14.push_back(require(antihelix, "the antihelix"));
  ear14.push_back(require(fossa, "the triangular fossa"));
  for (int v : ear14) require(v, "an ear feature point");
  out.left_ear14 = ear14;

  // ---- lateral points
  int preauricular = -1;
  {
    double best = 1e300;
    for (int v : left) {
      if (ear[v] || !visible[v] || std::abs(V(v, 1) - V(tragus, 1)) > 3.0 || V(v, 2) <= V(tragus, 2)) continue;
      if (mask.in(V(v, 2), V(v, 1)) || mask.distance_to_contour(V(v, 2), V(v, 1)) < 2.0) continue;
      if (V(v, 2) < best) best = V(v, 2), preauricular = v;
    }
  }
  require(preauricular, "the left preauricular point");
  const double lower_lid_y = 0.5 * (lm(46).y() + lm(47).y());
  const int zygion = extreme(filter(left,
                                    [&](int v) {
                                      return !ear[v] && V(v, 2) > V(preauricular, 2) + 10.0 &&
                                             V(v, 2) < lm(45).z() && V(v, 1) > V(preauricular, 1) - 5.0 &&
                                             V(v, 1) < lower_lid_y;
                                    }),
                             V, Vec3::UnitX());
  require(zygion, "the left zygion");
  // Gonion: the jaw angle, where the ramus line (68-point jaw contour 14→16)
  // meets the line of the mandible's body (8→11); the skin vertex nearest
  // to their closest approach.
  int gonion = -1;
  {
    const Vec3 p1 = lm(16), d1 = (lm(14) - lm(16)).normalized();
    const Vec3 p2 = lm(8), d2 = (lm(11) - lm(8)).normalized();
    const Vec3 w = p1 - p2;
    const double b = d1.dot(d2), den = 1.0 - b * b;
    if (den < 1e-6) not_found("the jaw angle (parallel ramus and body lines)");
    const double s1 = (b * d2.dot(w) - d1.dot(w)) / den, s2 = (d2.dot(w) - b * d1.dot(w)) / den;
    const Vec3 c = 0.5 * (p1 + s1 * d1 + p2 + s2 * d2);
    double best = 1e300;
    for (int v : left)
      if (!ear[v] && (row(V, v) - c).norm() < best) best = (row(V, v) - c).norm(), gonion = v;
  }

  {
    std::vector<Vec3> lm68;
    for (int i = 0; i < 68; ++i) lm68.push_back(lm(i));
    for (const auto& p : midline_profile(V, midline, lm68, V(tragus, 1), o.menton_depth_mm)) add(p.first, p.second);
  }
  add("preauricular_left", preauricular);
  add("zygion_left", zygion);
  add("gonion_left", gonion);

  // ---- openings: boundary loops of the skin
  auto loop_near = [&](const Vec3& p) {
    int best = -1;
    double bd = 1e300;
    for (size_t l = 0; l < topo.boundary_loops.size(); ++l)
      for (int v : topo.boundary_loops[l]) {
        const double d = (row(V, v) - p).squaredNorm();
        if (d < bd) bd = d, best = int(l);
      }
    return best;
  };
  const int mouth = loop_near(0.5 * (lm(62) + lm(66)));
  Vec3 eye_l = Vec3::Zero(), eye_r = Vec3::Zero();
  for (int i = 0; i < 6; ++i) eye_l += lm(42 + i) / 6.0, eye_r += lm(36 + i) / 6.0;
  const int el = loop_near(eye_l), er = loop_near(eye_r);
  if (mouth < 0 || el < 0 || er < 0 || mouth == el || el == er)
    not_found("the mouth and eye openings (boundary loops of the skin)");
  out.mouth_loop = topo.boundary_loops[mouth];
  out.left_eye_loop = topo.boundary_loops[el];
  out.right_eye_loop = topo.boundary_loops[er];

  // ---- nostrils: nose-base surfaces whose normal looks at the opposite wall
  {
    const int subnasale = out.find("subnasale"), pronasale = out.find("pronasale");
    const double half_width = std::abs(lm(35).x()) + 4.0;
    std::vector<int> cand = filter(all, [&](int v) {
      return std::abs(V(v, 0)) < half_width && V(v, 1) > V(subnasale, 1) - 4.0 && V(v, 1) < V(pronasale, 1) &&
             V(v, 2) > lm(35).z() - 6.0 && V(v, 2) < V(pronasale, 2);
    });
    RowMatX3d O(cand.size(), 3), D(cand.size(), 3);
    for (size_t k = 0; k < cand.size(); ++k) {
      O.row(k) = V.row(cand[k]) + 0.05 * N.row(cand[k]);
      D.row(k) = N.row(cand[k]);
    }
    RaySegment seg;
    seg.tfar = 12.0;
    const RayHits rh = index.first_hits(O, D, seg);
    for (size_t k = 0; k < cand.size(); ++k)
      if (rh.face(k) >= 0) out.nostrils.push_back(cand[k]);
  }
  return out;
}

// ============================================================ control mesh

namespace {

struct Placer {
  const TriMesh& control;
  const std::vector<int>& mirror;
  FaceLookup faces;
  MeshIndex index;
  double eps;

  Placer(const TriMesh& c, const std::vector<int>& m)
      : control(c), mirror(m), faces(c.F), index(c), eps(1e-9 * bounding_box(c.V).diagonal()) {}

  SurfacePoint closest(const Vec3& p) const {
    const ClosestPoint cp = index.closest_point(p);
    return {cp.face, cp.bary};
  }

  /// Barycentrics of the points of face f on the plane x = 0 (two for a
  /// face the plane crosses or touches along an edge).
  std::vector<Vec3> plane_points(int f) const {
    const RowMatX3d& V = control.V;
    std::vector<Vec3> bs;
    for (int k = 0; k < 3; ++k) {
      const int i = control.F(f, k), j = control.F(f, (k + 1) % 3);
      const double xi = V(i, 0), xj = V(j, 0);
      if (std::abs(xi) <= eps) {
        Vec3 b = Vec3::Zero();
        b(k) = 1.0;
        bs.push_back(b);
      } else if (std::abs(xj) > eps && (xi > 0) != (xj > 0)) {
        const double t = xi / (xi - xj);
        Vec3 b = Vec3::Zero();
        b(k) = 1.0 - t;
        b((k + 1) % 3) = t;
        bs.push_back(b);
      }
    }
    return bs;
  }

  /// Closest point to p on the curve where the mesh meets x = 0.
  SurfacePoint closest_on_midline(const Vec3& p) const {
    SurfacePoint best;
    double bd = std::numeric_limits<double>::infinity();
    for (int f = 0; f < control.num_faces(); ++f) {
      const std::vector<Vec3> bs = plane_points(f);
      if (bs.size() != 2) continue;
      const Vec3 a = surface_position(control, {f, bs[0]}), c = surface_position(control, {f, bs[1]});
      const double len2 = (c - a).squaredNorm();
      const double t = len2 > 0 ? std::clamp((p - a).dot(c - a) / len2, 0.0, 1.0) : 0.0;
      const Vec3 b = (1 - t) * bs[0] + t * bs[1];
      const double d = (surface_position(control, {f, b}) - p).norm();
      if (d < bd) bd = d, best = {f, b};
    }
    if (best.face < 0) throw InvalidInput("the control mesh does not cross the midline plane x = 0");
    return best;
  }

  /// The end points of the segments where the mesh meets x = 0 (each with
  /// the triangle it was found in).
  std::vector<SurfacePoint> midline_curve() const {
    std::vector<SurfacePoint> out;
    for (int f = 0; f < control.num_faces(); ++f) {
      const std::vector<Vec3> bs = plane_points(f);
      if (bs.size() != 2) continue;
      out.push_back({f, bs[0]});
      out.push_back({f, bs[1]});
    }
    if (out.empty()) throw InvalidInput("the control mesh does not cross the midline plane x = 0");
    return out;
  }

  SurfacePoint mirrored(const SurfacePoint& p) const {
    return mirror_surface_point(control.F, mirror, faces, p);
  }

  int nearest_corner(const SurfacePoint& p) const {
    const Vec3 x = surface_position(control, p);
    int best = control.F(p.face, 0);
    for (int k = 1; k < 3; ++k)
      if ((row(control.V, control.F(p.face, k)) - x).norm() < (row(control.V, best) - x).norm())
        best = control.F(p.face, k);
    return best;
  }
};

std::string right_name(const std::string& left_name) {
  const std::string tag = "_left";
  const auto pos = left_name.find(tag);
  if (pos == std::string::npos) return left_name + "_right";
  return left_name.substr(0, pos) + "_right" + left_name.substr(pos + tag.size());
}

std::vector<int> sorted_unique(std::vector<int> v) {
  std::sort(v.begin(), v.end());
  v.erase(std::unique(v.begin(), v.end()), v.end());
  return v;
}

}  // namespace

Annotations annotate_generic_head(const TriMesh& control, const std::vector<int>& mirror, const IctHead& ict,
                                  const AnnotateOptions& o) {
  const int nv = control.num_vertices();
  if (nv == 0 || control.num_faces() == 0) throw InvalidInput("the control mesh is empty");
  if (int(mirror.size()) != nv) throw InvalidInput("the mirror map must have one entry per control-mesh vertex");
  for (int i = 0; i < nv; ++i)
    if (mirror[i] < 0 || mirror[i] >= nv || mirror[mirror[i]] != i)
      throw InvalidInput("the mirror map is not an involution at vertex " + std::to_string(i));
  report_message(o.reporter, "locating features on the ICT skin");
  const IctFeatures feat = locate_ict_features(ict, o);
  const RowMatX3d& IV = ict.skin.V;
  const RowMatX3d& CV = control.V;
  const Placer placer(control, mirror);
  const Topology topo = build_topology(control);

  Annotations a;
  a.num_vertices = nv;
  a.num_faces = control.num_faces();
  a.mirror = mirror;
  a.ict_skin_vertices = ict.skin.num_vertices();

  // ---------------------------------------------------------- landmarks
  int next_mid = 1, next_left = 101;
  // Places a landmark at `target` (closest point; on the midline curve for
  // midline points) or, when `at` is given, exactly there.
  auto add_point = [&](const std::string& name, Side side, int ict_vertex, const Vec3& target,
                       const SurfacePoint* at = nullptr) {
    Landmark l;
    l.name = name;
    l.side = side;
    l.ict_vertex = ict_vertex;
    if (at) {
      l.id = side == Side::Midline ? next_mid++ : next_left++;
      l.mirror = name;
      l.point = *at;
    } else if (side == Side::Midline) {
      l.id = next_mid++;
      l.mirror = name;
      Vec3 t = target;
      t.x() = 0.0;
      l.point = placer.closest_on_midline(t);
    } else {
      l.id = next_left++;
      l.point = placer.closest(target);
    }
    l.vertex = placer.nearest_corner(l.point);
    l.position = surface_position(control, l.point);
    if (side == Side::Left) {
      Landmark r = l;
      r.name = right_name(name);
      r.mirror = name;
      l.mirror = r.name;
      r.side = Side::Right;
      r.id = l.id + 100;
      r.ict_vertex = ict_vertex >= 0 ? feat.mirror[ict_vertex] : -1;
      r.point = placer.mirrored(l.point);
      r.vertex = mirror[l.vertex];
      r.position = surface_position(control, r.point);
      a.landmarks.push_back(l);
      a.landmarks.push_back(r);
    } else {
      a.landmarks.push_back(l);
    }
  };
  const auto& mp = multipie68_names();
  const double ieps = 1e-6 * bounding_box(IV).diagonal();
  // Multi-PIE: place the midline and left points; the right ones are their mirrors.
  for (int i = 0; i < 68; ++i) {
    const int v = ict.landmarks68[i];
    const double x = IV(v, 0);
    if (std::abs(x) <= ieps) {
      add_point(mp[i], Side::Midline, v, row(IV, v));
    } else if (x > 0) {
      const int j = multipie_mirror(i);
      // Left point named by its 68-scheme name, the partner by its own.
      add_point(mp[i] + "_left", Side::Left, v, row(IV, v));
      Landmark& left = a.landmarks[a.landmarks.size() - 2];
      Landmark& right = a.landmarks.back();
      left.name = mp[i];
      right.name = mp[j];
      left.mirror = mp[j];
      right.mirror = mp[i];
      right.ict_vertex = ict.landmarks68[j];
    }
  }
  std::vector<std::string> ear14_left, ear14_right;
  for (size_t k = 0; k < feat.left_ear14.size(); ++k) {
    const std::string name = std::string("ear_left_") + (k + 1 < 10 ? "0" : "") + std::to_string(k + 1);
    add_point(name, Side::Left, feat.left_ear14[k], row(IV, feat.left_ear14[k]));
    ear14_left.push_back(name);
    ear14_right.push_back(right_name(name));
  }
  for (const auto& p : feat.points)
    if (p.first.find("_left") != std::string::npos) add_point(p.first, Side::Left, p.second, row(IV, p.second));
  // The midline profile points by the same definitions on the control mesh's
  // own midline curve (so that e.g. pronasale is its most anterior point),
  // with the ICT vertex found by them on the ICT skin.
  {
    const std::vector<SurfacePoint> curve = placer.midline_curve();
    RowMatX3d CP(curve.size(), 3);
    std::vector<int> all_curve(curve.size());
    for (size_t k = 0; k < curve.size(); ++k) {
      CP.row(k) = surface_position(control, curve[k]).transpose();
      CP(k, 0) = 0.0;
      all_curve[k] = int(k);
    }
    std::vector<Vec3> lm68;
    for (int i = 0; i < 68; ++i) lm68.push_back(a.find_landmark(mp[i])->position);
    std::vector<std::string> names;
    for (const auto& p : midline_profile(CP, all_curve, lm68, a.find_landmark("ear_left_10")->position.y(),
                                         o.menton_depth_mm)) {
      add_point(p.first, Side::Midline, feat.find(p.first), Vec3::Zero(), &curve[p.second]);
      names.push_back(p.first);
    }
    a.landmark_sets.push_back({"midline_profile", names});
  }

  // ---------------------------------------------------------- landmark sets
  a.landmark_sets.push_back({"multipie68", mp});
  a.landmark_sets.push_back({"ear14_left", ear14_left});
  a.landmark_sets.push_back({"ear14_right", ear14_right});
  const std::vector<int> ear3_index = {1, 4, 6, 9};  // superaurale, postaurale, subaurale, tragus
  std::vector<std::string> ear_l, ear_r;
  for (int k : ear3_index) ear_l.push_back(ear14_left[k]), ear_r.push_back(ear14_right[k]);
  a.landmark_sets.push_back({"ear_left", ear_l});
  a.landmark_sets.push_back({"ear_right", ear_r});
  a.landmark_sets.push_back({"nose", {"pronasale", "subnasale", mp[31], mp[35]}});
  a.landmark_sets.push_back({"mouth", {mp[48], mp[54], mp[51], mp[57]}});
  a.landmark_sets.push_back({"cephalometric", {"vertex", "opisthocranion", "nasion", "gnathion", "preauricular_left",
                                               "preauricular_right"}});
  a.landmark_sets.push_back({"soft_tissue_thickness",
                             {"glabella", "nasion", "rhinion", "mid_philtrum", "labrale_superius", "labrale_inferius",
                              "mentolabial_sulcus", "pogonion", "menton", "zygion_left", "zygion_right", "gonion_left",
                              "gonion_right"}});
  auto P = [&](const std::string& name) { return a.find_landmark(name)->position; };

  // ---------------------------------------------------------- vertex labels
  // Each control vertex on the left half (x ≥ 0) takes the label of the ICT
  // vertex its closest ICT point is nearest to; the right half copies its
  // mirror, so every region is symmetric.
  const MeshIndex ict_index(ict.skin);
  const int ni = ict.skin.num_vertices();
  auto ict_set = [&](const std::vector<int>& left_side) {
    std::vector<char> s(ni, 0);
    for (int v : left_side) s[v] = 1, s[feat.mirror[v]] = 1;
    return s;
  };
  const std::vector<char> ict_ear = ict_set(feat.left_ear), ict_flap = ict_set(feat.left_ear_flap),
                          ict_behind = ict_set(feat.left_behind_ear), ict_nostril = ict_set(feat.nostrils);
  std::vector<int> nearest_ict(nv);
  {
    const ClosestPoints cps = ict_index.closest_points(CV);
    for (int v = 0; v < nv; ++v) {
      int k = 0;
      cps.bary.row(v).maxCoeff(&k);
      nearest_ict[v] = ict.skin.F(cps.face(v), k);
    }
  }
  const RowMatX3d CN = vertex_normals(control);
  std::vector<int> half;  // control vertices with x >= 0
  for (int v = 0; v < nv; ++v)
    if (CV(v, 0) >= -placer.eps) half.push_back(v);
  auto symmetric_set = [&](auto pred) {
    std::vector<char> s(nv, 0);
    for (int v : half)
      if (pred(v)) s[v] = 1, s[mirror[v]] = 1;
    return s;
  };

  // Reference geometry from the landmarks placed above.
  const Vec3 menton = P("menton"), gon = P("gonion_left"), pre = P("preauricular_left");
  const Vec3 glab = P("glabella"), sn = P("subnasale");
  double brow_top = -1e300;
  for (int i = 17; i <= 26; ++i) brow_top = std::max(brow_top, P(mp[i]).y());
  const double trichion_y = glab.y() + (glab.y() - sn.y());  // facial thirds
  double subaurale_y = P("ear_left_07").y();
  const Vec3 jaw_n = [&] {  // plane through menton and both gonia, normal upwards
    const Vec3 g2 = P("gonion_right");
    Vec3 nn = (gon - menton).cross(g2 - menton).normalized();
    return nn.y() < 0 ? Vec3(-nn) : nn;
  }();

  const std::vector<char> ears = symmetric_set([&](int v) { return ict_ear[nearest_ict[v]] != 0; });
  const std::vector<char> neck = symmetric_set([&](int v) {
    const Vec3 p = row(CV, v);
    if (ears[v]) return false;
    if (p.z() < gon.z()) return p.y() < subaurale_y - 10.0;
    return (p - menton).dot(jaw_n) < 0.0;
  });
  const std::vector<char> face = symmetric_set([&](int v) {
    const Vec3 p = row(CV, v);
    return !ears[v] && !neck[v] && p.z() > pre.z() && p.y() < trichion_y;
  });
  const std::vector<char> scalp = symmetric_set([&](int v) { return !ears[v] && !neck[v] && !face[v]; });

  std::vector<Vec3> eye_pts, lip_pts;
  for (int i = 42; i <= 47; ++i) eye_pts.push_back(P(mp[i]));
  for (int i = 48; i <= 59; ++i) lip_pts.push_back(P(mp[i]));
  const auto eye_poly = frontal_polygon(eye_pts, 1.15), lip_poly = frontal_polygon(lip_pts, 1.05);
  double eye_z = 0, lip_z = std::min(P(mp[48]).z(), P(mp[54]).z());
  for (const Vec3& p : eye_pts) eye_z += p.z() / 6.0;
  const std::vector<char> eyes = symmetric_set([&](int v) {
    return face[v] && CV(v, 0) > 0 && CV(v, 2) > eye_z - 15.0 &&
           point_in_polygon(eye_poly, Eigen::Vector2d(CV(v, 0), CV(v, 1)));
  });
  const std::vector<char> lips = symmetric_set([&](int v) {
    return face[v] && !eyes[v] && CV(v, 2) > lip_z - 10.0 &&
           point_in_polygon(lip_poly, Eigen::Vector2d(CV(v, 0), CV(v, 1)));
  });
  std::vector<char> nostrils = symmetric_set([&](int v) {
    return face[v] && !eyes[v] && !lips[v] && ict_nostril[nearest_ict[v]] != 0;
  });
  if (!feat.nostrils.empty()) {  // a coarse mesh keeps at least the vertex nearest each nostril
    Vec3 c = Vec3::Zero();
    int cnt = 0;
    for (int v : feat.nostrils)
      if (IV(v, 0) > 0) c += row(IV, v), ++cnt;
    if (cnt > 0) {
      c /= cnt;
      int best = -1;
      double bd = 1e300;
      for (int v : half)
        if (face[v] && !lips[v] && !eyes[v] && (row(CV, v) - c).norm() < bd) bd = (row(CV, v) - c).norm(), best = v;
      if (best >= 0) nostrils[best] = 1, nostrils[mirror[best]] = 1;
    }
  }
  const double eye_outer_x = std::abs(P(mp[45]).x());
  const std::vector<char> forehead = symmetric_set([&](int v) {
    const Vec3 p = row(CV, v);
    return face[v] && !eyes[v] && p.y() > brow_top + 5.0 && p.y() < trichion_y - 10.0 && std::abs(p.x()) < eye_outer_x &&
           CN(v, 2) > 0.3;
  });
  const double mouth_y = std::min(P(mp[48]).y(), P(mp[54]).y());
  const std::vector<char> lower_jaw = symmetric_set([&](int v) {
    const Vec3 p = row(CV, v);
    return face[v] && !lips[v] && !nostrils[v] && p.y() < mouth_y - 5.0 && p.z() > gon.z() - 10.0;
  });
  auto to_region = [&](const std::string& name, const std::vector<char>& s) {
    Region r{name, {}};
    for (int v = 0; v < nv; ++v)
      if (s[v]) r.vertices.push_back(v);
    a.regions.push_back(std::move(r));
  };
  to_region("face", face);
  to_region("scalp", scalp);
  to_region("ears", ears);
  to_region("neck", neck);
  to_region("forehead", forehead);
  to_region("eyes", eyes);
  to_region("nostrils", nostrils);
  to_region("lips", lips);
  to_region("lower_jaw", lower_jaw);

  // ---------------------------------------------------------- lips
  std::vector<int> lip_line;
  {
    const PointIndex cindex(CV);
    for (int v : feat.mouth_loop) {
      const int c = cindex.nearest(row(IV, v)).index;
      lip_line.push_back(c);
      lip_line.push_back(mirror[c]);
    }
    lip_line = sorted_unique(lip_line);
  }
  a.constrained_vertices = lip_line;
  std::vector<char> on_line(nv, 0);
  for (int v : lip_line) on_line[v] = 1;
  std::vector<int> upper, lower;
  for (int l : lip_line)
    for (const int* w = topo.ring_begin(l); w != topo.ring_end(l); ++w) {
      if (on_line[*w] || !lips[*w]) continue;
      (CV(*w, 1) > CV(l, 1) ? upper : lower).push_back(*w);
    }
  upper = sorted_unique(upper);
  lower = sorted_unique(lower);
  {
    std::set<std::pair<int, int>> pairs;
    for (int u : upper) {
      if (CV(u, 0) < -placer.eps) continue;
      int best = -1;
      double bd = 1e300;
      for (int d : lower) {
        if (d == u || topo.find_edge(u, d) >= 0) continue;
        const double cost = std::pow(CV(u, 0) - CV(d, 0), 2) + 0.1 * (row(CV, u) - row(CV, d)).squaredNorm();
        if (cost < bd) bd = cost, best = d;
      }
      if (best < 0) continue;
      pairs.insert({std::min(u, best), std::max(u, best)});
      const int mu = mirror[u], md = mirror[best];
      if (topo.find_edge(mu, md) < 0 && mu != md) pairs.insert({std::min(mu, md), std::max(mu, md)});
    }
    for (const auto& p : pairs) a.binding_edges.push_back({p.first, p.second, true, "lips"});
  }

  // ---------------------------------------------------------- binding edges on the mesh
  const std::vector<char> behind = symmetric_set([&](int v) { return ict_behind[nearest_ict[v]] != 0; });
  const std::vector<char> flap = symmetric_set([&](int v) { return ict_flap[nearest_ict[v]] != 0; });
  const double gonion_x = std::abs(gon.x());
  const std::vector<char> submental = symmetric_set([&](int v) {
    const Vec3 p = row(CV, v);
    return CN(v, 1) < -0.6 && p.y() < mouth_y && p.z() > gon.z() && std::abs(p.x()) < gonion_x;
  });
  for (const auto& e : topo.edges) {
    const int u = e[0], w = e[1];
    if ((behind[u] || behind[w]) && (behind[u] || flap[u]) && (behind[w] || flap[w]))
      a.binding_edges.push_back({u, w, false, CV(u, 0) + CV(w, 0) > 0 ? "behind_ear_left" : "behind_ear_right"});
    else if (submental[u] && submental[w])
      a.binding_edges.push_back({u, w, false, "under_chin"});
    else if (nostrils[u] && nostrils[w])
      a.binding_edges.push_back({u, w, false, "nostrils"});
  }

  // ---------------------------------------------------------- feature boxes
  auto make_box = [&](const std::string& name, const std::vector<Vec3>& pts, const std::vector<std::string>& lms) {
    Aabb b;
    for (const Vec3& p : pts) b.extend(p);
    for (const std::string& l : lms) b.extend(P(l));
    FeatureBox box;
    box.name = name;
    box.center = b.center();
    const Vec3 ext = b.extent();
    for (int k = 0; k < 3; ++k)
      box.half_extent(k) = 0.5 * ext(k) + std::max(o.box_margin_mm, o.box_margin_fraction * ext(k));
    box.landmarks = lms;
    a.feature_boxes.push_back(box);
  };
  {
    std::vector<Vec3> el, er;
    for (int v = 0; v < nv; ++v)
      if (ears[v]) (CV(v, 0) > 0 ? el : er).push_back(row(CV, v));
    for (const auto& n : ear14_left) el.push_back(P(n));
    for (const auto& n : ear14_right) er.push_back(P(n));
    make_box("ear_left", el, ear_l);
    make_box("ear_right", er, ear_r);
    std::vector<Vec3> nose;
    for (int i = 27; i <= 35; ++i) nose.push_back(P(mp[i]));
    nose.push_back(P("nasion"));
    nose.push_back(P("subnasale"));
    make_box("nose", nose, {"pronasale", "subnasale", mp[31], mp[35]});
    std::vector<Vec3> mouth;
    for (int i = 48; i <= 67; ++i) mouth.push_back(P(mp[i]));
    for (int v = 0; v < nv; ++v)
      if (lips[v]) mouth.push_back(row(CV, v));
    make_box("mouth", mouth, {mp[48], mp[54], mp[51], mp[57]});
  }

  // ---------------------------------------------------------- texture seam
  {
    const Vec3 top = P("vertex");
    int start = -1, target = -1;
    double bd = 1e300;
    for (int v = 0; v < nv; ++v)
      if (mirror[v] == v && (row(CV, v) - top).norm() < bd) bd = (row(CV, v) - top).norm(), start = v;
    if (start < 0)
      for (int v : half)
        if ((row(CV, v) - top).norm() < bd) bd = (row(CV, v) - top).norm(), start = v;
    bd = 1e300;
    for (int v = 0; v < nv; ++v)
      if (topo.vertex_is_boundary[v] && CV(v, 2) < 0 && CV(v, 0) >= -placer.eps && std::abs(CV(v, 0)) < bd)
        bd = std::abs(CV(v, 0)), target = v;
    if (start < 0 || target < 0) throw InvalidInput("the control mesh has no neck boundary behind the midline");
    double mean_edge = 0;
    for (const auto& e : topo.edges) mean_edge += (row(CV, e[0]) - row(CV, e[1])).norm();
    mean_edge /= double(std::max<size_t>(1, topo.edges.size()));
    // Dijkstra over the left half; stepping off the midline costs extra.
    std::vector<double> dist(nv, std::numeric_limits<double>::infinity());
    std::vector<int> prev(nv, -1);
    using Item = std::pair<double, int>;
    std::priority_queue<Item, std::vector<Item>, std::greater<Item>> pq;
    dist[start] = 0;
    pq.push({0, start});
    while (!pq.empty()) {
      const auto [d, v] = pq.top();
      pq.pop();
      if (d > dist[v]) continue;
      if (v == target) break;
      for (const int* w = topo.ring_begin(v); w != topo.ring_end(v); ++w) {
        if (CV(*w, 0) < -placer.eps) continue;
        const double off = (std::abs(CV(v, 0)) + std::abs(CV(*w, 0))) / mean_edge;
        const double c = (row(CV, v) - row(CV, *w)).norm() * (1.0 + 10.0 * off) + (CV(*w, 2) > top.z() ? 1e3 : 0.0);
        if (d + c < dist[*w]) dist[*w] = d + c, prev[*w] = v, pq.push({d + c, *w});
      }
    }
    if (prev[target] < 0 && target != start) throw ProcessingError("no seam path from the top of the head to the neck");
    for (int v = target; v >= 0; v = prev[v]) a.texture_seam.push_back(v);
    std::reverse(a.texture_seam.begin(), a.texture_seam.end());
  }

  // ---------------------------------------------------------- clip planes
  double ear_back_z = std::min(P("ear_left_05").z(), P("ear_right_05").z());
  // Never below the mesh: at most half-way from menton down to the neck boundary.
  const double below = std::min(o.neck_clip_below_menton_mm, 0.5 * (menton.y() - bounding_box(CV).min.y()));
  a.clip_planes.push_back({"neck", Vec3(0, menton.y() - below, 0), Vec3::UnitY()});
  a.clip_planes.push_back({"back_of_head", Vec3(0, 0, ear_back_z - o.back_clip_behind_ear_mm), Vec3::UnitZ()});

  validate_annotations(a, control, "generic head annotations");
  return a;
}

std::vector<SurfacePoint> ict_correspondence(const TriMesh& control, const IctHead& ict) {
  const MeshIndex index(control);
  const ClosestPoints cps = index.closest_points(ict.skin.V);
  std::vector<SurfacePoint> out(ict.skin.num_vertices());
  for (int v = 0; v < ict.skin.num_vertices(); ++v) out[v] = {cps.face(v), cps.bary.row(v).transpose()};
  return out;
}

}  // namespace headforge::generic
