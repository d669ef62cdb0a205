#include "headforge/core/mesh_index.h"

#include <embree3/rtcore.h>
#include <omp.h>

#include <algorithm>
#include <cassert>
#include <cmath>
#include <mutex>
#include <string>

#include "headforge/core/errors.h"
#include "headforge/core/morton.h"
#include "headforge/core/triangle_queries.h"

namespace headforge {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Relative margin (of the mesh's size) by which triangle bounds, query radii
// and ray segments are widened so that Embree's float arithmetic (about 6e-8
// relative) cannot exclude a candidate.
constexpr double kMargin = 1e-6;

// A triangle is skipped as degenerate when its height over the longest edge
// is below this fraction of that edge (or the edge has zero length).
constexpr double kDegenerateRatio = 1e-13;

// Beyond this distance from the mesh centre a query cannot be represented in
// Embree's float coordinates; such queries use an exhaustive search instead.
constexpr double kFloatRange = 1e30;

int resolve_threads(int threads) { return threads > 0 ? threads : omp_get_max_threads(); }

// Large batches run in Morton order of their points (see core/morton.h); an
// empty order means the caller's order.
std::vector<int> coherent_order(const RowMatX3d& points) {
  if (points.rows() < 4096) return {};
  return morton_order(points);
}

// The smallest float >= x (x finite or +inf).
float float_up(double x) {
  float f = static_cast<float>(x);
  if (static_cast<double>(f) < x) f = std::nextafter(f, std::numeric_limits<float>::infinity());
  return f;
}
float float_down(double x) {
  float f = static_cast<float>(x);
  if (static_cast<double>(f) > x) f = std::nextafter(f, -std::numeric_limits<float>::infinity());
  return f;
}

std::string embree_error_text(RTCError e) {
  switch (e) {
    case RTC_ERROR_NONE: return "no error";
    case RTC_ERROR_UNKNOWN: return "unknown error";
    case RTC_ERROR_INVALID_ARGUMENT: return "invalid argument";
    case RTC_ERROR_INVALID_OPERATION: return "invalid operation";
    case RTC_ERROR_OUT_OF_MEMORY: return "out of memory";
    case RTC_ERROR_UNSUPPORTED_CPU: return "unsupported CPU";
    case RTC_ERROR_CANCELLED: return "cancelled";
  }
  return "error " + std::to_string(static_cast<int>(e));
}

void check_device(RTCDevice device, const char* what) {
  const RTCError e = rtcGetDeviceError(device);
  if (e != RTC_ERROR_NONE) throw ProcessingError(std::string("MeshIndex: Embree failed to ") + what + ": " + embree_error_text(e));
}

// The corners of one triangle, pointing into the double vertex array (the
// exact tests read the mesh itself: it is far more compact than any per-face
// copy and stays in cache; shared corners are bit-identical, which the
// watertight ray test needs).
struct Tri {
  const double* a;
  const double* b;
  const double* c;
};

// (b - a) x (c - a)
inline void face_normal(const Tri& t, double* n) {
  const double u[3] = {t.b[0] - t.a[0], t.b[1] - t.a[1], t.b[2] - t.a[2]};
  const double v[3] = {t.c[0] - t.a[0], t.c[1] - t.a[1], t.c[2] - t.a[2]};
  n[0] = u[1] * v[2] - u[2] * v[1];
  n[1] = u[2] * v[0] - u[0] * v[2];
  n[2] = u[0] * v[1] - u[1] * v[0];
}

}  // namespace

// ------------------------------------------------------------------ device

EmbreeDevice::EmbreeDevice(const Options& options) {
  if (options.build_threads < 0) throw InvalidInput("EmbreeDevice: build_threads must be >= 0");
  const std::string config = options.build_threads > 0 ? "threads=" + std::to_string(options.build_threads) : "";
  device_ = rtcNewDevice(config.empty() ? nullptr : config.c_str());
  if (!device_) throw ProcessingError("EmbreeDevice: Embree could not create a device: " + embree_error_text(rtcGetDeviceError(nullptr)));
}
EmbreeDevice::~EmbreeDevice() {
  if (device_) rtcReleaseDevice(device_);
}
EmbreeDevice::EmbreeDevice(const EmbreeDevice& other) : device_(other.device_) {
  if (device_) rtcRetainDevice(device_);
}
EmbreeDevice& EmbreeDevice::operator=(const EmbreeDevice& other) {
  if (this != &other) {
    if (other.device_) rtcRetainDevice(other.device_);
    if (device_) rtcReleaseDevice(device_);
    device_ = other.device_;
  }
  return *this;
}
EmbreeDevice::EmbreeDevice(EmbreeDevice&& other) noexcept : device_(other.device_) { other.device_ = nullptr; }
EmbreeDevice& EmbreeDevice::operator=(EmbreeDevice&& other) noexcept {
  if (this != &other) {
    if (device_) rtcReleaseDevice(device_);
    device_ = other.device_;
    other.device_ = nullptr;
  }
  return *this;
}

// ------------------------------------------------------------------ index state

// Two BVHs over the same triangles:
//  - the closest-point scene uses Embree's triangle geometry (float vertex
//    buffer relative to `centre`), whose leaves and spatial-split build make
//    point queries fastest; candidates are then tested exactly in double and
//    the query radius is widened by the float rounding of the vertices;
//  - the ray scene (built on first use) uses user geometry with outward-
//    rounded, padded bounds and the double watertight test as intersector, so
//    that hits never depend on Embree's float triangle test.
struct MeshIndex::Impl {
  EmbreeDevice device;
  bool dynamic = false;
  RTCScene cp_scene = nullptr;
  RTCGeometry cp_geometry = nullptr;
  RTCScene ray_scene = nullptr;
  RTCGeometry ray_geometry = nullptr;
  std::once_flag ray_once;
  std::once_flag cp_once;

  RowMatX3d V;
  RowMatX3i F;
  std::vector<unsigned char> degenerate;  // per face: skipped by every query
  int num_degenerate = 0;
  double vertex_error = 0.0;  // max distance between a vertex and its float copy

  // Embree works in float coordinates relative to `centre`.
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  double extent = 0.0;  // max |v - centre| over coordinates
  double pad = 0.0;     // absolute widening of bounds and segments
  Eigen::Vector3d box_lo, box_hi;  // world bounds of all triangles, widened by 2 pad
  double merge_tol = 0.0;          // distance under which coincident edge hits merge

  explicit Impl(const EmbreeDevice& d) : device(d) {}
  ~Impl() {
    if (cp_geometry) rtcReleaseGeometry(cp_geometry);
    if (cp_scene) rtcReleaseScene(cp_scene);
    if (ray_geometry) rtcReleaseGeometry(ray_geometry);
    if (ray_scene) rtcReleaseScene(ray_scene);
  }

  Tri tri(int f) const {
    const int* i = F.data() + 3 * static_cast<Eigen::Index>(f);
    return {V.data() + 3 * static_cast<Eigen::Index>(i[0]), V.data() + 3 * static_cast<Eigen::Index>(i[1]),
            V.data() + 3 * static_cast<Eigen::Index>(i[2])};
  }
  void compute_face_data();
  void write_vertex_buffer();
  void build_closest_point_scene();
  void build_ray_scene();
  RTCScene rays() {
    std::call_once(ray_once, [this] { build_ray_scene(); });
    return ray_scene;
  }
  RTCScene points() {
    std::call_once(cp_once, [this] { build_closest_point_scene(); });
    return cp_scene;
  }
  // Widening of the float query radius around q: the float vertices may be
  // vertex_error away from the double ones, and Embree's float sphere–box
  // test carries rounding relative to the coordinates involved.
  double query_pad(const double* q) const {
    const double m = std::max({std::abs(q[0] - centre[0]), std::abs(q[1] - centre[1]), std::abs(q[2] - centre[2])});
    return vertex_error + kMargin * (m + extent);
  }
};

namespace {

void validate_input(const RowMatX3d& V, const RowMatX3i& F) {
  if (F.rows() == 0) throw InvalidInput("MeshIndex: the mesh has no faces");
  if (V.rows() == 0) throw InvalidInput("MeshIndex: the mesh has no vertices");
  if (!V.allFinite()) throw InvalidInput("MeshIndex: the mesh has a non-finite vertex coordinate");
  if (F.minCoeff() < 0 || F.maxCoeff() >= V.rows())
    throw InvalidInput("MeshIndex: a face index is out of range (the mesh has " + std::to_string(V.rows()) +
                       " vertices)");
  if (F.rows() >= static_cast<Eigen::Index>(std::numeric_limits<int>::max()))
    throw InvalidInput("MeshIndex: too many faces");
}

void bounds_callback(const RTCBoundsFunctionArguments* args) {
  const auto* impl = static_cast<const MeshIndex::Impl*>(args->geometryUserPtr);
  const Tri f = impl->tri(static_cast<int>(args->primID));
  float lo[3], hi[3];
  for (int i = 0; i < 3; ++i) {
    const double mn = std::min({f.a[i], f.b[i], f.c[i]}) - impl->centre[i];
    const double mx = std::max({f.a[i], f.b[i], f.c[i]}) - impl->centre[i];
    lo[i] = float_down(mn - impl->pad);
    hi[i] = float_up(mx + impl->pad);
  }
  RTCBounds* b = args->bounds_o;
  b->lower_x = lo[0];
  b->lower_y = lo[1];
  b->lower_z = lo[2];
  b->upper_x = hi[0];
  b->upper_y = hi[1];
  b->upper_z = hi[2];
}

// ---- closest point

struct PointQueryState {
  const MeshIndex::Impl* impl;
  double q[3];
  double max_sq;   // squared bound (inclusive)
  double best_sq;  // best squared distance so far
  double pad;      // absolute widening of the float radius
  int face;
  double point[3];
  double bary[3];
};

// Tests one non-degenerate triangle exactly and keeps it if it is nearer
// (ties: the lower face id, so results do not depend on traversal order).
inline void consider_face(PointQueryState& s, int prim, const Tri& f) {
  double n[3], pt[3], bc[3];
  face_normal(f, n);
  const double inv_nn = 1.0 / (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
  const double d2 = closest_point_on_triangle(s.q, f.a, f.b, f.c, n, inv_nn, pt, bc);
  if (d2 > s.max_sq) return;
  if (d2 < s.best_sq || (d2 == s.best_sq && prim < s.face)) {
    s.best_sq = d2;
    s.face = prim;
    for (int i = 0; i < 3; ++i) {
      s.point[i] = pt[i];
      s.bary[i] = bc[i];
    }
  }
}

bool point_query_callback(RTCPointQueryFunctionArguments* args) {
  auto* s = static_cast<PointQueryState*>(args->userPtr);
  const int prim = static_cast<int>(args->primID);
  const MeshIndex::Impl& im = *s->impl;
  if (im.degenerate[static_cast<size_t>(prim)]) return false;
  // Embree calls back for every triangle of a leaf it reaches: reject by the
  // triangle's box first (a lower bound on the distance, exact in double).
  const Tri f = im.tri(prim);
  double box_d2 = 0.0;
  for (int i = 0; i < 3; ++i) {
    const double lo = std::min({f.a[i], f.b[i], f.c[i]}), hi = std::max({f.a[i], f.b[i], f.c[i]});
    const double e = std::max({lo - s->q[i], 0.0, s->q[i] - hi});
    box_d2 += e * e;
  }
  if (box_d2 > s->best_sq || box_d2 > s->max_sq) return false;
  const double before = s->best_sq;
  consider_face(*s, prim, f);
  if (s->best_sq < before) {
    const float r = float_up(std::sqrt(s->best_sq) + s->pad);
    if (r < args->query->radius) {
      args->query->radius = r;
      return true;
    }
  }
  return false;
}

ClosestPoint to_closest_point(const PointQueryState& s) {
  ClosestPoint c;
  if (s.face < 0) return c;
  c.face = s.face;
  c.bary = Eigen::Vector3d(s.bary[0], s.bary[1], s.bary[2]);
  c.point = Eigen::Vector3d(s.point[0], s.point[1], s.point[2]);
  c.distance = std::sqrt(s.best_sq);
  return c;
}

void check_query(const double* q) {
  if (!std::isfinite(q[0]) || !std::isfinite(q[1]) || !std::isfinite(q[2]))
    throw InvalidInput("MeshIndex: a query point has a non-finite coordinate");
}

void check_max_distance(double d) {
  if (!(d >= 0.0)) throw InvalidInput("MeshIndex: the maximum distance must be non-negative");
}

// ---- rays

struct HitRecord {
  int face;
  double t;
  double bary[3];
};

struct RayState {
  RTCIntersectContext context;  // first member: Embree hands this pointer back
  const MeshIndex::Impl* impl;
  WatertightRay ray;
  double tnear, tfar;   // the caller's segment (double)
  double t0, dnorm;     // float ray parameter s = (t - t0) * dnorm
  double pad;
  bool collect_all;
  HitRecord best;
  std::vector<HitRecord>* hits;

  RayState(const MeshIndex::Impl* im, const double* o, const double* d) : impl(im), ray(o, d) {}
};

void intersect_callback(const RTCIntersectFunctionNArguments* args) {
  assert(args->N == 1);
  if (!args->valid[0]) return;
  auto* s = reinterpret_cast<RayState*>(args->context);
  const int prim = static_cast<int>(args->primID);
  if (s->impl->degenerate[static_cast<size_t>(prim)]) return;
  const Tri f = s->impl->tri(prim);
  HitRecord h;
  if (!intersect_ray_triangle(s->ray, f.a, f.b, f.c, h.t, h.bary)) return;
  if (h.t < s->tnear || h.t > s->tfar) return;
  h.face = prim;
  if (s->collect_all) {
    s->hits->push_back(h);
    return;
  }
  if (h.t < s->best.t || (h.t == s->best.t && prim < s->best.face)) {
    s->best = h;
    const float sfar = float_up((h.t - s->t0) * s->dnorm * (1.0 + kMargin) + 2.0 * s->pad);
    float& tfar = RTCRayN_tfar(RTCRayHitN_RayN(args->rayhit, args->N), args->N, 0);
    if (sfar < tfar) tfar = sfar;
  }
}

void check_ray(const double* o, const double* d, double tnear, double tfar) {
  if (!std::isfinite(o[0]) || !std::isfinite(o[1]) || !std::isfinite(o[2]))
    throw InvalidInput("MeshIndex: a ray origin has a non-finite coordinate");
  if (!std::isfinite(d[0]) || !std::isfinite(d[1]) || !std::isfinite(d[2]))
    throw InvalidInput("MeshIndex: a ray direction has a non-finite coordinate");
  if (d[0] == 0.0 && d[1] == 0.0 && d[2] == 0.0) throw InvalidInput("MeshIndex: a ray direction is zero");
  if (std::isnan(tnear) || std::isnan(tfar)) throw InvalidInput("MeshIndex: a ray segment bound is NaN");
}

RayHit make_hit(const MeshIndex::Impl& im, const HitRecord& h, const double* d) {
  RayHit r;
  r.face = h.face;
  r.t = h.t;
  r.bary = Eigen::Vector3d(h.bary[0], h.bary[1], h.bary[2]);
  const Tri f = im.tri(h.face);
  for (int i = 0; i < 3; ++i) r.point[i] = h.bary[0] * f.a[i] + h.bary[1] * f.b[i] + h.bary[2] * f.c[i];
  double n[3];
  face_normal(f, n);
  r.front_facing = d[0] * n[0] + d[1] * n[1] + d[2] * n[2] < 0.0;
  return r;
}

bool share_vertex(const RowMatX3i& F, int f, int g) {
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      if (F(f, i) == F(g, j)) return true;
  return false;
}

bool has_zero(const double* b) { return b[0] == 0.0 || b[1] == 0.0 || b[2] == 0.0; }

// Traces one ray through the BVH. With collect_all, every hit in the
// segment lands in `hits` (unsorted); otherwise the nearest is returned.
HitRecord trace(const MeshIndex::Impl& im, const double* o, const double* d, double tnear, double tfar,
                bool collect_all, std::vector<HitRecord>* hits) {
  HitRecord none{-1, kInf, {0, 0, 0}};
  // Clip the segment to the (widened) bounds of the mesh, in double.
  double t_enter = tnear, t_exit = tfar;
  for (int i = 0; i < 3; ++i) {
    if (d[i] == 0.0) {
      if (o[i] < im.box_lo[i] || o[i] > im.box_hi[i]) return none;
      continue;
    }
    double t1 = (im.box_lo[i] - o[i]) / d[i];
    double t2 = (im.box_hi[i] - o[i]) / d[i];
    if (t1 > t2) std::swap(t1, t2);
    t_enter = std::max(t_enter, t1);
    t_exit = std::min(t_exit, t2);
  }
  if (!(t_enter <= t_exit)) return none;

  RayState s(&im, o, d);
  rtcInitIntersectContext(&s.context);
  s.tnear = tnear;
  s.tfar = tfar;
  s.t0 = t_enter;
  s.dnorm = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  s.pad = im.pad + kMargin * im.extent;
  s.collect_all = collect_all;
  s.best = none;
  s.hits = hits;

  RTCRayHit rh;
  rh.ray.org_x = static_cast<float>(o[0] + t_enter * d[0] - im.centre[0]);
  rh.ray.org_y = static_cast<float>(o[1] + t_enter * d[1] - im.centre[1]);
  rh.ray.org_z = static_cast<float>(o[2] + t_enter * d[2] - im.centre[2]);
  rh.ray.dir_x = static_cast<float>(d[0] / s.dnorm);
  rh.ray.dir_y = static_cast<float>(d[1] / s.dnorm);
  rh.ray.dir_z = static_cast<float>(d[2] / s.dnorm);
  rh.ray.tnear = 0.0f;
  rh.ray.tfar = float_up((t_exit - t_enter) * s.dnorm * (1.0 + kMargin) + 2.0 * s.pad);
  rh.ray.time = 0.0f;
  rh.ray.mask = 0xFFFFFFFFu;
  rh.ray.id = 0;
  rh.ray.flags = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(im.ray_scene, &s.context, &rh);
  return s.best;
}

// Sorts the raw hits of one ray and merges coincident hits at shared edges
// and vertices (see MeshIndex::all_hits).
void finish_all_hits(const MeshIndex::Impl& im, std::vector<HitRecord>& raw, const double* d,
                     std::vector<RayHit>& out) {
  std::sort(raw.begin(), raw.end(),
            [](const HitRecord& x, const HitRecord& y) { return x.t < y.t || (x.t == y.t && x.face < y.face); });
  out.clear();
  std::vector<HitRecord> kept;
  kept.reserve(raw.size());
  for (const HitRecord& h : raw) {
    if (!kept.empty()) {
      HitRecord& k = kept.back();
      if (k.face == h.face) continue;  // the same triangle reached twice
      if (has_zero(h.bary) && has_zero(k.bary) && share_vertex(im.F, h.face, k.face)) {
        const Tri fh = im.tri(h.face);
        const Tri fk = im.tri(k.face);
        double dist2 = 0.0;
        for (int i = 0; i < 3; ++i) {
          const double ph = h.bary[0] * fh.a[i] + h.bary[1] * fh.b[i] + h.bary[2] * fh.c[i];
          const double pk = k.bary[0] * fk.a[i] + k.bary[1] * fk.b[i] + k.bary[2] * fk.c[i];
          dist2 += (ph - pk) * (ph - pk);
        }
        if (dist2 <= im.merge_tol * im.merge_tol) {
          if (h.face < k.face) k = HitRecord{h.face, k.t, {h.bary[0], h.bary[1], h.bary[2]}};
          continue;
        }
      }
    }
    kept.push_back(h);
  }
  out.reserve(kept.size());
  for (const HitRecord& h : kept) out.push_back(make_hit(im, h, d));
}

}  // namespace

void MeshIndex::Impl::compute_face_data() {
  const Eigen::Index nf = F.rows();
  degenerate.assign(static_cast<size_t>(nf), 0);
  int count = 0;
#pragma omp parallel for schedule(static) reduction(+ : count)
  for (Eigen::Index f = 0; f < nf; ++f) {
    const Tri t = tri(static_cast<int>(f));
    const Eigen::Vector3d a(t.a), b(t.b), c(t.c);
    const Eigen::Vector3d n = (b - a).cross(c - a);
    const double longest2 = std::max({(b - a).squaredNorm(), (c - b).squaredNorm(), (a - c).squaredNorm()});
    const double nn = n.squaredNorm();
    // |n| = height * longest edge; degenerate when height < ratio * longest.
    const bool bad = !(longest2 > 0.0) || !(nn > kDegenerateRatio * kDegenerateRatio * longest2 * longest2) ||
                     !std::isfinite(nn);
    degenerate[static_cast<size_t>(f)] = bad ? 1 : 0;
    if (bad) ++count;
  }
  num_degenerate = count;

  Eigen::Vector3d lo = Eigen::Vector3d::Constant(kInf), hi = Eigen::Vector3d::Constant(-kInf);
  for (Eigen::Index f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) {
      lo = lo.cwiseMin(V.row(F(f, k)).transpose());
      hi = hi.cwiseMax(V.row(F(f, k)).transpose());
    }
  extent = std::max((hi - centre).cwiseAbs().maxCoeff(), (lo - centre).cwiseAbs().maxCoeff());
  const double diag = (hi - lo).norm();
  pad = kMargin * (extent + diag);
  if (!(pad > 0.0)) pad = std::numeric_limits<double>::min();
  box_lo = lo.array() - 2.0 * pad;
  box_hi = hi.array() + 2.0 * pad;
  merge_tol = 1e-9 * std::max(diag, extent);
}

void MeshIndex::Impl::write_vertex_buffer() {
  auto* vb = static_cast<float*>(rtcGetGeometryBufferData(cp_geometry, RTC_BUFFER_TYPE_VERTEX, 0));
  const Eigen::Index nv = V.rows();
  double err2 = 0.0;
#pragma omp parallel for schedule(static) reduction(max : err2)
  for (Eigen::Index i = 0; i < nv; ++i) {
    double e2 = 0.0;
    for (int k = 0; k < 3; ++k) {
      const double x = V(i, k) - centre[k];
      const float xf = static_cast<float>(x);
      vb[3 * i + k] = xf;
      // The float triangle is the float copy of (v - centre); its offset from
      // the double triangle includes the rounding of the subtraction.
      const double e = std::abs(static_cast<double>(xf) - x) + std::abs(x) * 1.2e-16;
      e2 += e * e;
    }
    err2 = std::max(err2, e2);
  }
  vertex_error = std::sqrt(err2);
}

void MeshIndex::Impl::build_closest_point_scene() {
  RTCDevice dev = device.handle();
  cp_scene = rtcNewScene(dev);
  if (!cp_scene) check_device(dev, "create a scene");
  rtcSetSceneFlags(cp_scene, dynamic ? RTC_SCENE_FLAG_DYNAMIC : RTC_SCENE_FLAG_NONE);
  rtcSetSceneBuildQuality(cp_scene, dynamic ? RTC_BUILD_QUALITY_LOW : RTC_BUILD_QUALITY_HIGH);
  cp_geometry = rtcNewGeometry(dev, RTC_GEOMETRY_TYPE_TRIANGLE);
  if (!cp_geometry) check_device(dev, "create a geometry");
  // Embree over-allocates vertex buffers it creates so that the last vertex
  // can be read with a 16-byte load.
  if (!rtcSetNewGeometryBuffer(cp_geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float),
                               static_cast<size_t>(V.rows())))
    check_device(dev, "allocate the vertex buffer");
  auto* ib = static_cast<unsigned*>(rtcSetNewGeometryBuffer(cp_geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                            3 * sizeof(unsigned), static_cast<size_t>(F.rows())));
  if (!ib) check_device(dev, "allocate the index buffer");
  for (Eigen::Index i = 0; i < F.size(); ++i) ib[i] = static_cast<unsigned>(F.data()[i]);
  write_vertex_buffer();
  rtcSetGeometryBuildQuality(cp_geometry, dynamic ? RTC_BUILD_QUALITY_REFIT : RTC_BUILD_QUALITY_HIGH);
  rtcCommitGeometry(cp_geometry);
  rtcAttachGeometry(cp_scene, cp_geometry);
  rtcCommitScene(cp_scene);
  check_device(dev, "build the BVH");
}

void MeshIndex::Impl::build_ray_scene() {
  RTCDevice dev = device.handle();
  ray_scene = rtcNewScene(dev);
  if (!ray_scene) check_device(dev, "create a scene");
  rtcSetSceneFlags(ray_scene, dynamic ? RTCSceneFlags(RTC_SCENE_FLAG_ROBUST | RTC_SCENE_FLAG_DYNAMIC)
                                      : RTC_SCENE_FLAG_ROBUST);
  rtcSetSceneBuildQuality(ray_scene, dynamic ? RTC_BUILD_QUALITY_LOW : RTC_BUILD_QUALITY_HIGH);
  ray_geometry = rtcNewGeometry(dev, RTC_GEOMETRY_TYPE_USER);
  if (!ray_geometry) check_device(dev, "create a geometry");
  rtcSetGeometryUserPrimitiveCount(ray_geometry, static_cast<unsigned>(F.rows()));
  rtcSetGeometryUserData(ray_geometry, this);
  rtcSetGeometryBoundsFunction(ray_geometry, bounds_callback, this);
  rtcSetGeometryIntersectFunction(ray_geometry, intersect_callback);
  rtcSetGeometryBuildQuality(ray_geometry, dynamic ? RTC_BUILD_QUALITY_REFIT : RTC_BUILD_QUALITY_HIGH);
  rtcCommitGeometry(ray_geometry);
  rtcAttachGeometry(ray_scene, ray_geometry);
  rtcCommitScene(ray_scene);
  check_device(dev, "build the ray BVH");
}

// ------------------------------------------------------------------ MeshIndex

MeshIndex::MeshIndex(const RowMatX3d& V, const RowMatX3i& F, const Options& options)
    : MeshIndex(V, F, options, EmbreeDevice()) {}

MeshIndex::MeshIndex(const RowMatX3d& V, const RowMatX3i& F, const Options& options, const EmbreeDevice& device) {
  validate_input(V, F);
  impl_ = std::make_unique<Impl>(device);
  impl_->dynamic = options.dynamic;
  impl_->V = V;
  impl_->F = F;
  const Aabb box = bounding_box(V);
  impl_->centre = box.center();
  impl_->compute_face_data();
  if (!options.lazy_closest_point) impl_->points();
}

MeshIndex::~MeshIndex() = default;
MeshIndex::MeshIndex(MeshIndex&&) noexcept = default;
MeshIndex& MeshIndex::operator=(MeshIndex&&) noexcept = default;

int MeshIndex::num_vertices() const { return static_cast<int>(impl_->V.rows()); }
int MeshIndex::num_faces() const { return static_cast<int>(impl_->F.rows()); }
int MeshIndex::num_degenerate_faces() const { return impl_->num_degenerate; }
const RowMatX3d& MeshIndex::vertices() const { return impl_->V; }
const RowMatX3i& MeshIndex::faces() const { return impl_->F; }

void MeshIndex::update_positions(const RowMatX3d& V) {
  if (V.rows() != impl_->V.rows())
    throw InvalidInput("MeshIndex::update_positions: expected " + std::to_string(impl_->V.rows()) +
                       " vertices, got " + std::to_string(V.rows()));
  if (!V.allFinite()) throw InvalidInput("MeshIndex::update_positions: a vertex coordinate is not finite");
  Impl& im = *impl_;
  im.V = V;
  im.compute_face_data();
  // A dynamic scene refits; a static one is rebuilt.
  if (im.cp_scene) {  // a lazy closest-point BVH not built yet is built from the new positions
    im.write_vertex_buffer();
    rtcUpdateGeometryBuffer(im.cp_geometry, RTC_BUFFER_TYPE_VERTEX, 0);
    rtcCommitGeometry(im.cp_geometry);
    rtcCommitScene(im.cp_scene);
  }
  if (im.ray_scene) {
    // The bounds callback reads the new face data.
    rtcCommitGeometry(im.ray_geometry);
    rtcCommitScene(im.ray_scene);
  }
  check_device(im.device.handle(), "update the BVH");
}

namespace {

// One closest-point query. `hint` is a face likely to be near q (e.g. the
// answer for the previous query of a coherent batch) or -1: its exact
// distance seeds the search radius, which prunes the traversal from the
// start. The result does not depend on the hint.
PointQueryState closest_query(const MeshIndex::Impl& im, const double* q, double max_distance, int hint) {
  PointQueryState s{&im, {q[0], q[1], q[2]}, max_distance * max_distance, kInf, im.query_pad(q), -1, {}, {}};
  const double offset = std::max({std::abs(q[0] - im.centre[0]), std::abs(q[1] - im.centre[1]),
                                  std::abs(q[2] - im.centre[2])});
  if (offset > kFloatRange) {
    for (Eigen::Index f = 0; f < im.F.rows(); ++f)
      if (!im.degenerate[static_cast<size_t>(f)]) consider_face(s, static_cast<int>(f), im.tri(static_cast<int>(f)));
    return s;
  }
  if (hint >= 0 && !im.degenerate[static_cast<size_t>(hint)]) consider_face(s, hint, im.tri(hint));
  RTCPointQuery pq;
  pq.x = static_cast<float>(q[0] - im.centre[0]);
  pq.y = static_cast<float>(q[1] - im.centre[1]);
  pq.z = static_cast<float>(q[2] - im.centre[2]);
  pq.time = 0.0f;
  const double r = std::min(max_distance, std::sqrt(s.best_sq));
  pq.radius = std::isfinite(r) ? float_up(r + s.pad) : std::numeric_limits<float>::infinity();
  RTCPointQueryContext ctx;
  rtcInitPointQueryContext(&ctx);
  rtcPointQuery(im.cp_scene, &pq, &ctx, point_query_callback, &s);
  return s;
}

}  // namespace

ClosestPoint MeshIndex::closest_point(const Eigen::Vector3d& q, double max_distance) const {
  check_query(q.data());
  check_max_distance(max_distance);
  impl_->points();
  return to_closest_point(closest_query(*impl_, q.data(), max_distance, -1));
}

ClosestPoints MeshIndex::closest_points(const RowMatX3d& queries, double max_distance, int threads) const {
  if (!queries.allFinite()) throw InvalidInput("MeshIndex: a query point has a non-finite coordinate");
  check_max_distance(max_distance);
  const Eigen::Index nq = queries.rows();
  ClosestPoints out;
  out.face.resize(nq);
  out.bary.resize(nq, 3);
  out.point.resize(nq, 3);
  out.distance.resize(nq);
  impl_->points();
  const std::vector<int> order = coherent_order(queries);
  const Impl& im = *impl_;
  int found = 0;
#pragma omp parallel num_threads(resolve_threads(threads)) reduction(+ : found)
  {
    int hint = -1;  // the previous answer of this thread: consecutive queries are close
#pragma omp for schedule(dynamic, 1024)
    for (Eigen::Index j = 0; j < nq; ++j) {
      const Eigen::Index i = order.empty() ? j : order[static_cast<size_t>(j)];
      const ClosestPoint c = to_closest_point(closest_query(im, queries.row(i).data(), max_distance, hint));
      if (c.found()) hint = c.face;
      out.face[i] = c.face;
      out.bary.row(i) = c.bary.transpose();
      out.point.row(i) = c.point.transpose();
      out.distance[i] = c.distance;
      if (c.found()) ++found;
    }
  }
  out.num_found = found;
  return out;
}

RayHit MeshIndex::first_hit(const Ray& ray) const {
  check_ray(ray.origin.data(), ray.direction.data(), ray.tnear, ray.tfar);
  impl_->rays();
  const HitRecord h = trace(*impl_, ray.origin.data(), ray.direction.data(), ray.tnear, ray.tfar, false, nullptr);
  if (h.face < 0) return RayHit{};
  return make_hit(*impl_, h, ray.direction.data());
}

std::vector<RayHit> MeshIndex::all_hits(const Ray& ray) const {
  check_ray(ray.origin.data(), ray.direction.data(), ray.tnear, ray.tfar);
  impl_->rays();
  std::vector<HitRecord> raw;
  trace(*impl_, ray.origin.data(), ray.direction.data(), ray.tnear, ray.tfar, true, &raw);
  std::vector<RayHit> out;
  finish_all_hits(*impl_, raw, ray.direction.data(), out);
  return out;
}

namespace {
void check_ray_batch(const RowMatX3d& origins, const RowMatX3d& directions, const RaySegment& seg) {
  if (origins.rows() != directions.rows())
    throw InvalidInput("MeshIndex: " + std::to_string(origins.rows()) + " ray origins but " +
                       std::to_string(directions.rows()) + " directions");
  for (Eigen::Index i = 0; i < origins.rows(); ++i)
    check_ray(origins.row(i).data(), directions.row(i).data(), seg.tnear, seg.tfar);
}
}  // namespace

void MeshIndex::prepare_ray_queries() const { impl_->rays(); }

RayHits MeshIndex::first_hits(const RowMatX3d& origins, const RowMatX3d& directions, const RaySegment& segment,
                              int threads) const {
  check_ray_batch(origins, directions, segment);
  impl_->rays();
  const Eigen::Index nr = origins.rows();
  RayHits out;
  out.face.resize(nr);
  out.t.resize(nr);
  out.bary.resize(nr, 3);
  out.point.resize(nr, 3);
  out.front_facing.resize(nr);
  int hits = 0;
  const Impl& im = *impl_;
  const std::vector<int> order = coherent_order(origins);
#pragma omp parallel for schedule(dynamic, 512) num_threads(resolve_threads(threads)) reduction(+ : hits)
  for (Eigen::Index j = 0; j < nr; ++j) {
    const Eigen::Index i = order.empty() ? j : order[static_cast<size_t>(j)];
    const double* o = origins.row(i).data();
    const double* d = directions.row(i).data();
    const HitRecord h = trace(im, o, d, segment.tnear, segment.tfar, false, nullptr);
    const RayHit r = h.face >= 0 ? make_hit(im, h, d) : RayHit{};
    out.face[i] = r.face;
    out.t[i] = r.t;
    out.bary.row(i) = r.bary.transpose();
    out.point.row(i) = r.point.transpose();
    out.front_facing[i] = r.front_facing;
    if (r.hit()) ++hits;
  }
  out.num_hits = hits;
  return out;
}

AllRayHits MeshIndex::all_hits(const RowMatX3d& origins, const RowMatX3d& directions, const RaySegment& segment,
                               int threads) const {
  check_ray_batch(origins, directions, segment);
  impl_->rays();
  const Eigen::Index nr = origins.rows();
  std::vector<std::vector<RayHit>> per_ray(static_cast<size_t>(nr));
  const Impl& im = *impl_;
  const std::vector<int> order = coherent_order(origins);
#pragma omp parallel num_threads(resolve_threads(threads))
  {
    std::vector<HitRecord> raw;
#pragma omp for schedule(dynamic, 256)
    for (Eigen::Index j = 0; j < nr; ++j) {
      const Eigen::Index i = order.empty() ? j : order[static_cast<size_t>(j)];
      raw.clear();
      const double* d = directions.row(i).data();
      trace(im, origins.row(i).data(), d, segment.tnear, segment.tfar, true, &raw);
      finish_all_hits(im, raw, d, per_ray[static_cast<size_t>(i)]);
    }
  }
  AllRayHits out;
  out.offsets.resize(static_cast<size_t>(nr) + 1);
  out.offsets[0] = 0;
  for (Eigen::Index i = 0; i < nr; ++i)
    out.offsets[i + 1] = out.offsets[i] + static_cast<int>(per_ray[static_cast<size_t>(i)].size());
  out.hits.reserve(static_cast<size_t>(out.offsets[nr]));
  for (auto& v : per_ray) out.hits.insert(out.hits.end(), v.begin(), v.end());
  return out;
}

}  // namespace headforge
