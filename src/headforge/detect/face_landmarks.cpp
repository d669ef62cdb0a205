#include "headforge/detect/face_landmarks.h"

#include <dlib/image_processing.h>
#include <dlib/image_processing/frontal_face_detector.h>
#include <dlib/image_transforms.h>
#include <dlib/serialize.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>

#include "headforge/core/errors.h"
#include "headforge/core/point_index.h"

namespace headforge::detect {

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

constexpr double kInf = std::numeric_limits<double>::infinity();

std::vector<std::string> make_names() {
  std::vector<std::string> n;
  char b[32];
  for (int i = 0; i <= 16; ++i) {
    std::snprintf(b, sizeof b, "jaw_%02d", i);
    n.emplace_back(b);
  }
  for (const char* side : {"right", "left"})
    for (int i = 0; i < 5; ++i) n.push_back(std::string("brow_") + side + "_" + std::to_string(i));
  for (int i = 0; i < 4; ++i) n.push_back("nose_bridge_" + std::to_string(i));
  for (int i = 0; i < 5; ++i) n.push_back("nose_base_" + std::to_string(i));
  for (const char* side : {"right", "left"})
    for (int i = 0; i < 6; ++i) n.push_back(std::string("eye_") + side + "_" + std::to_string(i));
  for (int i = 0; i < 12; ++i) {
    std::snprintf(b, sizeof b, "lip_outer_%02d", i);
    n.emplace_back(b);
  }
  for (int i = 0; i < 8; ++i) n.push_back("lip_inner_" + std::to_string(i));
  return n;
}

std::array<int, kFaceLandmarkCount> make_mirror() {
  std::array<int, kFaceLandmarkCount> m{};
  for (int i = 0; i < kFaceLandmarkCount; ++i) m[static_cast<size_t>(i)] = i;
  auto pair = [&](int a, int b) {
    m[static_cast<size_t>(a)] = b;
    m[static_cast<size_t>(b)] = a;
  };
  for (int i = 0; i < 8; ++i) pair(i, 16 - i);        // jaw
  for (int i = 0; i < 5; ++i) pair(17 + i, 26 - i);   // brows
  pair(31, 35);                                       // nose base
  pair(32, 34);
  for (int i = 0; i < 4; ++i) pair(36 + i, 45 - i);   // eye corners and upper lids
  pair(40, 47);                                       // lower lids
  pair(41, 46);
  for (int i = 0; i < 3; ++i) pair(48 + i, 54 - i);   // outer lip, upper
  pair(55, 59);                                       // outer lip, lower
  pair(56, 58);
  pair(60, 64);                                       // inner lip
  pair(61, 63);
  pair(65, 67);
  return m;
}

void check_options(const FaceLandmarkOptions& o) {
  if (o.image_size < 64 || o.image_size > 4096) throw InvalidInput("face landmarks: image_size must be in 64..4096");
  if (!(o.face_fraction > 0.05 && o.face_fraction <= 1.0))
    throw InvalidInput("face landmarks: face_fraction must be in (0.05, 1]");
  if (!(o.splat_spacings > 0.0) || !(o.depth_tolerance_mm > 0.0) || !(o.backproject_radius_px > 0.0) ||
      !(o.shading_blur_px >= 0.0))
    throw InvalidInput("face landmarks: splat_spacings, depth_tolerance_mm and backproject_radius_px must be positive");
  if (!o.offsets.empty() && o.offsets.size() != static_cast<size_t>(kFaceLandmarkCount))
    throw InvalidInput("face landmarks: offsets must be empty or 68");
  for (const Eigen::Vector3d& v : o.offsets)
    if (!v.allFinite()) throw InvalidInput("face landmarks: offsets must be finite");
  if (o.lights.empty()) throw InvalidInput("face landmarks: at least one light is needed");
  for (const Eigen::Vector3d& l : o.lights)
    if (!l.allFinite() || !(l.z() > 0.0)) throw InvalidInput("face landmarks: the lights must be on the camera's side");
  if (o.views.empty()) throw InvalidInput("face landmarks: at least one view is needed");
  for (const Eigen::Vector2d& v : o.views)
    if (!v.allFinite() || std::abs(v.x()) > 60.0 || std::abs(v.y()) > 60.0)
      throw InvalidInput("face landmarks: view angles must be finite and within ±60°");
  for (double w : o.group_weights)
    if (!(w >= 0.0) || !std::isfinite(w)) throw InvalidInput("face landmarks: group weights must be finite and >= 0");
  if (!o.generic_up.allFinite() || !o.generic_forward.allFinite() || o.generic_up.norm() == 0.0 ||
      o.generic_forward.norm() == 0.0 || o.generic_up.normalized().cross(o.generic_forward.normalized()).norm() < 1e-6)
    throw InvalidInput("face landmarks: generic up and forward must be non-zero and not parallel");
}

viz::Rgb to_rgb(double r, double g, double b) {
  auto c = [](double v) { return static_cast<std::uint8_t>(std::clamp(std::lround(v), 0L, 255L)); };
  return {c(r), c(g), c(b)};
}

/// Separable Gaussian blur of the finite entries (normalised convolution:
/// holes neither spread nor darken their neighbours).
std::vector<double> blur_depth(const std::vector<double>& depth, int n, double sigma) {
  if (sigma <= 0.0) return depth;
  const int r = std::max(1, static_cast<int>(std::ceil(2.5 * sigma)));
  std::vector<double> kernel(static_cast<size_t>(2 * r + 1));
  for (int k = -r; k <= r; ++k) kernel[static_cast<size_t>(k + r)] = std::exp(-0.5 * k * k / (sigma * sigma));
  const size_t N = static_cast<size_t>(n) * n;
  double full = 0;
  for (double kv : kernel) full += kv;
  full *= full;
  std::vector<double> sum(N, 0.0), wsum(N, 0.0), out(depth);
  // horizontal
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      double s = 0, w = 0;
      for (int k = -r; k <= r; ++k) {
        const int xx = x + k;
        if (xx < 0 || xx >= n) continue;
        const double d = depth[static_cast<size_t>(y) * n + xx];
        if (!std::isfinite(d)) continue;
        s += kernel[static_cast<size_t>(k + r)] * d;
        w += kernel[static_cast<size_t>(k + r)];
      }
      sum[static_cast<size_t>(y) * n + x] = s;
      wsum[static_cast<size_t>(y) * n + x] = w;
    }
  // vertical
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const size_t i = static_cast<size_t>(y) * n + x;
      double s = 0, w = 0;
      for (int k = -r; k <= r; ++k) {
        const int yy = y + k;
        if (yy < 0 || yy >= n) continue;
        const size_t j = static_cast<size_t>(yy) * n + x;
        s += kernel[static_cast<size_t>(k + r)] * sum[j];
        w += kernel[static_cast<size_t>(k + r)] * wsum[j];
      }
      // A gap is filled when most of its neighbourhood has depth.
      if (std::isfinite(depth[i]) ? w > 0 : w > 0.6 * full) out[i] = s / w;
    }
  return out;
}

/// Closes small gaps of a depth buffer (the scanner's dropouts, splat gaps):
/// `passes` times, every empty pixel with at least 5 of its 8 neighbours
/// set takes their mean. A pixel outside a straight or convex outline has
/// at most 3–4 set neighbours, so the outline does not grow; a hole of
/// width w closes after about w/2 passes.
void close_gaps(std::vector<double>& depth, int n, int passes) {
  std::vector<double> next;
  for (int pass = 0; pass < passes; ++pass) {
    next = depth;
    bool changed = false;
    for (int y = 1; y + 1 < n; ++y)
      for (int x = 1; x + 1 < n; ++x) {
        const size_t i = static_cast<size_t>(y) * n + x;
        if (std::isfinite(depth[i])) continue;
        int c = 0;
        double s = 0;
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const double d = depth[static_cast<size_t>(y + dy) * n + x + dx];
            if ((dx || dy) && std::isfinite(d)) {
              ++c;
              s += d;
            }
          }
        if (c >= 5) {
          next[i] = s / c;
          changed = true;
        }
      }
    depth.swap(next);
    if (!changed) break;
  }
}

double overlap(const Eigen::Vector4d& a, const Eigen::Vector4d& b) {
  const double ix = std::max(0.0, std::min(a[2], b[2]) - std::max(a[0], b[0]));
  const double iy = std::max(0.0, std::min(a[3], b[3]) - std::max(a[1], b[1]));
  const double inter = ix * iy;
  const double area = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter;
  return area > 0 ? inter / area : 0.0;
}

}  // namespace

LandmarkGroup landmark_group(int index) {
  if (index < 0 || index >= kFaceLandmarkCount) throw InvalidInput("face landmark index out of range");
  if (index <= 16) return LandmarkGroup::Jaw;
  if (index <= 26) return LandmarkGroup::Brows;
  if (index <= 35) return LandmarkGroup::Nose;
  if (index <= 47) return LandmarkGroup::Eyes;
  return LandmarkGroup::Mouth;
}

const char* landmark_group_name(LandmarkGroup group) {
  switch (group) {
    case LandmarkGroup::Jaw: return "jaw";
    case LandmarkGroup::Brows: return "brows";
    case LandmarkGroup::Nose: return "nose";
    case LandmarkGroup::Eyes: return "eyes";
    case LandmarkGroup::Mouth: return "mouth";
  }
  return "?";
}

const std::vector<std::string>& multipie68_names() {
  static const std::vector<std::string> names = make_names();
  return names;
}

const std::array<int, kFaceLandmarkCount>& multipie68_mirror() {
  static const std::array<int, kFaceLandmarkCount> mirror = make_mirror();
  return mirror;
}

RowMatX3d multipie68_positions(const TriMesh& control, const generic::Annotations& annotations) {
  const generic::LandmarkSet* set = annotations.find_landmark_set("multipie68");
  if (!set) throw InvalidInput("the generic head's annotations have no multipie68 landmark set");
  const auto& names = multipie68_names();
  if (set->landmarks != names)
    throw InvalidInput("the generic head's multipie68 set does not list the 68 points in the Multi-PIE order");
  RowMatX3d out(kFaceLandmarkCount, 3);
  for (int i = 0; i < kFaceLandmarkCount; ++i) {
    const generic::Landmark* l = annotations.find_landmark(names[static_cast<size_t>(i)]);
    if (!l) throw InvalidInput("the generic head has no landmark " + names[static_cast<size_t>(i)]);
    out.row(i) = generic::surface_position(control, l->point).transpose();
  }
  return out;
}

std::vector<Eigen::Vector3d> default_landmark_offsets() {
  static const double table[kFaceLandmarkCount][3] = {
#include "headforge/detect/landmark_offsets.inc"
  };
  std::vector<Eigen::Vector3d> out;
  for (const auto& t : table) out.emplace_back(t[0], t[1], t[2]);
  return out;
}

std::string default_model_path() {
  if (const char* env = std::getenv(kModelPathEnv); env && *env) return env;
  return kDebianModelPath;
}

Eigen::Vector3d FaceCamera::project(const Eigen::Vector3d& p) const {
  const Eigen::Vector3d d = p - center;
  return {0.5 * size + d.dot(right) * pixels_per_unit, 0.5 * size - d.dot(up) * pixels_per_unit, d.dot(view)};
}

Eigen::Vector3d FaceCamera::unproject(double x, double y, double depth) const {
  return center + right * ((x - 0.5 * size) / pixels_per_unit) + up * ((0.5 * size - y) / pixels_per_unit) +
         view * depth;
}

std::vector<std::pair<std::string, Eigen::Vector3d>> FaceLandmarkResult::targets(double min_weight) const {
  std::vector<std::pair<std::string, Eigen::Vector3d>> out;
  for (const FaceLandmark& l : landmarks)
    if (l.valid && l.weight >= min_weight) out.emplace_back(l.name, l.position);
  return out;
}

struct FaceLandmarkDetector::Impl {
  FaceLandmarkOptions options;
  dlib::shape_predictor predictor;
  dlib::frontal_face_detector face_detector;
  double load_seconds = 0.0;
};

FaceLandmarkDetector::FaceLandmarkDetector(const FaceLandmarkOptions& options) : impl_(std::make_unique<Impl>()) {
  check_options(options);
  impl_->options = options;
  const auto t = Clock::now();
  const std::string path = options.model_path.empty() ? default_model_path() : options.model_path;
  impl_->options.model_path = path;
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw IoError("the facial landmark model " + path +
                  " does not exist (install Debian's libdlib-data, or give its path with " + kModelPathEnv + ")");
  try {
    dlib::deserialize(path) >> impl_->predictor;
  } catch (const std::exception& e) {
    throw IoError("the facial landmark model " + path + " could not be read as a dlib shape predictor (" + e.what() +
                  ")");
  }
  if (impl_->predictor.num_parts() != static_cast<unsigned long>(kFaceLandmarkCount))
    throw IoError("the facial landmark model " + path + " predicts " + std::to_string(impl_->predictor.num_parts()) +
                  " points, not 68");
  if (options.use_face_detector) impl_->face_detector = dlib::get_frontal_face_detector();
  impl_->load_seconds = seconds_since(t);
}

FaceLandmarkDetector::~FaceLandmarkDetector() = default;
FaceLandmarkDetector::FaceLandmarkDetector(FaceLandmarkDetector&&) noexcept = default;
FaceLandmarkDetector& FaceLandmarkDetector::operator=(FaceLandmarkDetector&&) noexcept = default;
const FaceLandmarkOptions& FaceLandmarkDetector::options() const { return impl_->options; }
double FaceLandmarkDetector::load_seconds() const { return impl_->load_seconds; }

namespace {

/// Splat radius (scan units) and outlier flag of every scan point, from
/// the distances to their 6 nearest neighbours: computed once per scan and
/// shared by every view.
struct SplatSizes {
  std::vector<double> radius;  ///< scan units (pixel radius: max(0.75, radius × pixels per unit))
  std::vector<char> outlier;
  double median_radius = 0.0;  ///< splat_spacings × the median 6th-neighbour distance
};

SplatSizes splat_sizes(const PointCloud& scan, const FaceLandmarkOptions& o) {
  SplatSizes s;
  const int k = std::min(7, scan.size());
  const PointIndex index(scan.P);
  const KnnResult knn = index.knn(scan.P, k);
  std::vector<double> far(static_cast<size_t>(scan.size()));
  for (int i = 0; i < scan.size(); ++i) far[static_cast<size_t>(i)] = std::sqrt(knn.sq_distances(i, k - 1));
  std::vector<double> sorted = far;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(sorted.size() / 2), sorted.end());
  const double median_far = sorted[sorted.size() / 2];
  s.median_radius = o.splat_spacings * median_far;
  // Per-point splat radius and outliers. Fixed: every point gets the median
  // spacing, and a point whose 6th neighbour is farther than 4× the median
  // is an outlier. Adaptive (scans of uneven density, e.g. meshes whose
  // vertices are dense on the face and sparse on the cheeks): a point's
  // spacing is the median of its neighbours' 6th-neighbour distances (at
  // least the global median), and a point is an outlier when its own
  // distance exceeds 4× that of its neighbourhood or that exceeds
  // `max_splat_spacings` × the median.
  s.radius.assign(static_cast<size_t>(scan.size()), s.median_radius);
  s.outlier.assign(static_cast<size_t>(scan.size()), 0);
  for (int i = 0; i < scan.size(); ++i) {
    if (!o.adaptive_splats) {
      s.outlier[static_cast<size_t>(i)] = far[static_cast<size_t>(i)] > 4.0 * median_far;
      continue;
    }
    double nb[8];
    int c = 0;
    for (int j = 1; j < k; ++j) nb[c++] = far[static_cast<size_t>(knn.indices(i, j))];
    std::nth_element(nb, nb + c / 2, nb + c);
    const double local = c > 0 ? nb[c / 2] : far[static_cast<size_t>(i)];
    // Isolated from its neighbourhood, or in a neighbourhood far sparser
    // than any scanned surface (the scanner's outliers, spread through the
    // volume, are each other's neighbours).
    s.outlier[static_cast<size_t>(i)] = far[static_cast<size_t>(i)] > 4.0 * std::max(local, median_far) ||
                                        local > o.max_splat_spacings * median_far;
    s.radius[static_cast<size_t>(i)] = o.splat_spacings * std::max(local, median_far);
  }
  return s;
}

/// One rendered view: the depth buffers and the picture.
struct ViewRender {
  std::vector<double> smooth;        ///< smoothed, gap-closed depth
  std::vector<int> owner;            ///< point whose splat is nearest
  std::vector<int> centre;           ///< nearest point whose centre falls in the pixel
  std::vector<double> centre_depth;  ///< its depth
  viz::Image render;
  double radius_px = 0.0;  ///< the median splat radius in pixels
  int splatted = 0;
};

double pixel_radius(double r_units, const FaceCamera& cam) { return std::max(0.75, r_units * cam.pixels_per_unit); }

ViewRender render_view(const PointCloud& scan, const SplatSizes& sizes, const FaceCamera& cam,
                       const FaceLandmarkOptions& o, double scale) {
  ViewRender v;
  const int n = cam.size;
  const size_t N = static_cast<size_t>(n) * n;
  v.radius_px = pixel_radius(sizes.median_radius, cam);
  std::vector<double> depth(N, kInf);
  v.owner.assign(N, -1);
  v.centre.assign(N, -1);
  v.centre_depth.assign(N, kInf);
  const int r = static_cast<int>(std::ceil(v.radius_px));
  for (int i = 0; i < scan.size(); ++i) {
    if (sizes.outlier[static_cast<size_t>(i)]) continue;
    const double rad = pixel_radius(sizes.radius[static_cast<size_t>(i)], cam);
    const int ri = static_cast<int>(std::ceil(rad));
    const Eigen::Vector3d s = cam.project(scan.P.row(i).transpose());
    const int cx = static_cast<int>(std::floor(s.x())), cy = static_cast<int>(std::floor(s.y()));
    if (cx < -ri || cy < -ri || cx >= n + ri || cy >= n + ri) continue;
    ++v.splatted;
    if (cx >= 0 && cy >= 0 && cx < n && cy < n) {
      const size_t c = static_cast<size_t>(cy) * n + cx;
      if (s.z() < v.centre_depth[c]) {
        v.centre_depth[c] = s.z();
        v.centre[c] = i;
      }
    }
    for (int y = std::max(0, cy - ri); y <= std::min(n - 1, cy + ri); ++y)
      for (int x = std::max(0, cx - ri); x <= std::min(n - 1, cx + ri); ++x) {
        const double dx = x + 0.5 - s.x(), dy = y + 0.5 - s.y();
        if (dx * dx + dy * dy > rad * rad) continue;
        const size_t p = static_cast<size_t>(y) * n + x;
        if (s.z() < depth[p]) {
          depth[p] = s.z();
          v.owner[p] = i;
        }
      }
  }
  if (v.splatted == 0) throw ProcessingError("face landmarks: no scan point falls into the face picture");
  const double tol = o.depth_tolerance_mm * scale;
  // Visibility: where the splats leave a gap, the far side of the head shows
  // through; a pixel much deeper than the nearest surface around it is such a
  // gap and is cleared (then filled by the smoothing below).
  {
    const int w = std::max(2, 2 * r);
    std::vector<double> rowmin(N, kInf), localmin(N, kInf);
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) {
        double m = kInf;
        for (int xx = std::max(0, x - w); xx <= std::min(n - 1, x + w); ++xx) m = std::min(m, depth[static_cast<size_t>(y) * n + xx]);
        rowmin[static_cast<size_t>(y) * n + x] = m;
      }
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) {
        double m = kInf;
        for (int yy = std::max(0, y - w); yy <= std::min(n - 1, y + w); ++yy) m = std::min(m, rowmin[static_cast<size_t>(yy) * n + x]);
        localmin[static_cast<size_t>(y) * n + x] = m;
      }
    for (size_t p = 0; p < N; ++p)
      if (std::isfinite(depth[p]) && depth[p] > localmin[p] + 4.0 * tol) {
        depth[p] = kInf;
        v.owner[p] = -1;
      }
  }
  // Shading: normals of the smoothed depth buffer.
  v.smooth = blur_depth(depth, n, o.shading_blur_px);
  const int gap_passes = static_cast<int>(std::ceil(0.5 * o.close_gaps_mm * scale * cam.pixels_per_unit));
  if (gap_passes > 0) close_gaps(v.smooth, n, gap_passes);
  return v;
}

/// The picture of a rendered view: its smoothed depth shaded by its own
/// normals (Lambert, light from `light_dir` in the picture frame), in the
/// scan's colours when it has them.
viz::Image shade_view(const ViewRender& v, const PointCloud& scan, const FaceCamera& cam, const FaceLandmarkOptions& o,
                      double scale, const Eigen::Vector3d& light_dir) {
  const int n = cam.size;
  const double tol = o.depth_tolerance_mm * scale;
  const bool colours = o.use_colors && scan.has_colors();
  const Eigen::Vector3d light = light_dir.normalized();  // camera frame: right, up, toward
  viz::Image render(n, n, viz::Rgb{30, 30, 30});
  auto dz = [&](int x, int y) { return v.smooth[static_cast<size_t>(y) * n + x]; };
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const double d0 = dz(x, y);
      if (!std::isfinite(d0)) continue;
      auto slope = [&](int x1, int y1, int x2, int y2, double& g) {
        const bool a = x1 >= 0 && y1 >= 0 && x1 < n && y1 < n && std::isfinite(dz(x1, y1)) &&
                       std::abs(dz(x1, y1) - d0) < tol;
        const bool b = x2 >= 0 && y2 >= 0 && x2 < n && y2 < n && std::isfinite(dz(x2, y2)) &&
                       std::abs(dz(x2, y2) - d0) < tol;
        if (a && b) g = 0.5 * (dz(x2, y2) - dz(x1, y1));
        else if (b) g = dz(x2, y2) - d0;
        else if (a) g = d0 - dz(x1, y1);
        else g = 0.0;
        g *= cam.pixels_per_unit;
      };
      double gx = 0, gy = 0;
      slope(x - 1, y, x + 1, y, gx);  // depth per unit to the right
      slope(x, y - 1, x, y + 1, gy);  // depth per unit downwards
      const Eigen::Vector3d nrm = Eigen::Vector3d(gx, -gy, 1.0).normalized();
      const double shade = 0.12 + 0.88 * std::max(0.0, nrm.dot(light));
      Eigen::Vector3d base(225.0, 190.0, 165.0);
      const int own = v.owner[static_cast<size_t>(y) * n + x];
      if (colours && own >= 0) base = 255.0 * scan.C.row(own).transpose();
      const double f = colours ? 0.35 + 0.65 * shade : shade;
      render.set(x, y, to_rgb(base.x() * f, base.y() * f, base.z() * f));
    }
  return render;
}

/// The predictor's points on one view (pixels, mean of all predictions).
struct ViewPrediction {
  Eigen::Vector4d rectangle = Eigen::Vector4d::Zero();
  bool face_detected = false;
  std::vector<Eigen::Vector2d> px;
  std::vector<double> spread_px, scatter_px;
  std::vector<std::string> warnings;
  double detect_seconds = 0.0, predict_seconds = 0.0;
};

/// The landmark at a predicted pixel, back-projected onto the scan (not
/// corrected by the offsets).
struct BackProjected {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  bool valid = false, interpolated = false;
};

BackProjected back_project(const ViewRender& v, const SplatSizes& sizes, const FaceCamera& cam, const Eigen::Vector2d& pixel,
                           const FaceLandmarkOptions& o, double scale) {
  BackProjected b;
  const int n = cam.size;
  const double tol = o.depth_tolerance_mm * scale;
  std::vector<double> depths;
  const int cx = static_cast<int>(std::floor(pixel.x())), cy = static_cast<int>(std::floor(pixel.y()));
  const bool inside = cx >= 0 && cy >= 0 && cx < n && cy < n;
  const size_t pc = inside ? static_cast<size_t>(cy) * n + cx : 0;
  // At least the splat radius of the point under the landmark: on sparse
  // scans a pixel's own point may be a splat away.
  const double own_radius =
      inside && v.owner[pc] >= 0 ? pixel_radius(sizes.radius[static_cast<size_t>(v.owner[pc])], cam) : v.radius_px;
  const double bradius = std::max(o.backproject_radius_px, own_radius);
  const int br = static_cast<int>(std::ceil(bradius));
  for (int y = cy - br; y <= cy + br; ++y)
    for (int x = cx - br; x <= cx + br; ++x) {
      if (x < 0 || y < 0 || x >= n || y >= n) continue;
      const double dx = x + 0.5 - pixel.x(), dy = y + 0.5 - pixel.y();
      if (dx * dx + dy * dy > bradius * bradius) continue;
      const size_t p = static_cast<size_t>(y) * n + x;
      if (v.centre[p] >= 0 && std::isfinite(v.smooth[p]) && std::abs(v.centre_depth[p] - v.smooth[p]) <= tol)
        depths.push_back(v.centre_depth[p]);
    }
  double d = kInf;
  if (!depths.empty()) {
    std::nth_element(depths.begin(), depths.begin() + static_cast<long>(depths.size() / 2), depths.end());
    d = depths[depths.size() / 2];
  } else if (o.backproject_closed_gaps && inside && std::isfinite(v.smooth[pc])) {
    // A gap closed in the picture: its depth is interpolated from around it.
    d = v.smooth[pc];
    b.interpolated = true;
  }
  if (std::isfinite(d)) {
    b.position = cam.unproject(pixel.x(), pixel.y(), d);
    b.valid = true;
  }
  return b;
}

/// The camera of a view turned by yaw (about the head's up, positive: the
/// camera moves to the subject's left) and pitch (about the picture's
/// right axis, positive: the camera moves up), both in degrees.
FaceCamera turned_camera(const FaceCamera& front, double yaw_deg, double pitch_deg) {
  constexpr double kDeg = 3.14159265358979323846 / 180.0;
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(yaw_deg * kDeg, front.up) *
                             Eigen::AngleAxisd(-pitch_deg * kDeg, front.right)).toRotationMatrix();
  FaceCamera c = front;
  c.up = R * front.up;
  c.view = R * front.view;
  c.right = c.view.cross(c.up);
  return c;
}

/// The front camera of the head pose: up and facing directions of the
/// generic model mapped by A, centred on the placed generic landmarks.
FaceCamera front_camera(const Eigen::Matrix3d& A, const RowMatX3d& lm_scan, const FaceLandmarkOptions& o) {
  FaceCamera cam;
  const Eigen::Vector3d up = (A * o.generic_up.normalized()).normalized();
  Eigen::Vector3d fwd = A * o.generic_forward.normalized();
  fwd = (fwd - fwd.dot(up) * up).normalized();
  if (!up.allFinite() || !fwd.allFinite()) throw InvalidInput("face landmarks: the head pose is singular");
  cam.up = up;
  cam.view = -fwd;
  cam.right = cam.view.cross(cam.up);
  cam.size = o.image_size;
  cam.center = lm_scan.colwise().mean().transpose();
  double xmin = kInf, xmax = -kInf;
  for (int i = 0; i < kFaceLandmarkCount; ++i) {
    const double x = (lm_scan.row(i).transpose() - cam.center).dot(cam.right);
    xmin = std::min(xmin, x);
    xmax = std::max(xmax, x);
  }
  if (!(xmax - xmin > 0.0)) throw InvalidInput("face landmarks: the generic landmarks have no width");
  cam.pixels_per_unit = o.face_fraction * o.image_size / (xmax - xmin);
  return cam;
}

/// The face rectangle on a picture (dlib's face detector, the detection
/// overlapping the projected rectangle best; else that rectangle) and the
/// predictor's 68 points in it.
ViewPrediction predict_points(const viz::Image& render, const Eigen::Vector4d& proj_rect,
                              const dlib::shape_predictor& predictor, dlib::frontal_face_detector& face_detector,
                              const FaceLandmarkOptions& o) {
  ViewPrediction out;
  auto t = Clock::now();
  const int n = render.width();
  dlib::array2d<dlib::rgb_pixel> img(n, n);
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const viz::Rgb c = render.at(x, y);
      img[y][x] = dlib::rgb_pixel(c.r, c.g, c.b);
    }
  out.rectangle = proj_rect;
  if (o.use_face_detector) {
    const std::vector<dlib::rectangle> faces = face_detector(img);
    double best = 0.0;
    for (const dlib::rectangle& f : faces) {
      const Eigen::Vector4d rf(static_cast<double>(f.left()), static_cast<double>(f.top()),
                               static_cast<double>(f.right()), static_cast<double>(f.bottom()));
      const double ov = overlap(rf, proj_rect);
      if (ov >= o.min_detection_overlap && ov > best) {
        best = ov;
        out.rectangle = rf;
        out.face_detected = true;
      }
    }
    if (!out.face_detected)
      out.warnings.push_back(faces.empty() ? "no face found on the render; using the generic head's landmarks' rectangle"
                                           : "the faces found on the render are not where the generic head's face is; "
                                             "using its landmarks' rectangle");
  }
  out.detect_seconds = seconds_since(t);

  t = Clock::now();
  const Eigen::Vector4d& rc = out.rectangle;
  // The predictor runs on the rectangle and on copies of it shifted by
  // ±jitter (a 3×3 grid), on the picture and (mirror_average) on its mirror
  // image; the points are the mean of all predictions. Averaging removes
  // the predictions' rounding to whole pixels and part of their dependence
  // on where exactly the rectangle lies; their scatter measures how sure the
  // predictor is.
  const double rw = rc[2] - rc[0], rh = rc[3] - rc[1];
  const double js = o.prediction_jitter;
  std::vector<Eigen::Vector2d> shifts;
  if (js > 0.0) {
    for (int a = -1; a <= 1; ++a)
      for (int b = -1; b <= 1; ++b) shifts.emplace_back(a * js * rw, b * js * rh);
  } else {
    shifts.emplace_back(0.0, 0.0);
  }
  dlib::array2d<dlib::rgb_pixel> flipped;
  if (o.mirror_average) dlib::flip_image_left_right(img, flipped);
  const long W = n - 1;
  const auto& mirror = multipie68_mirror();
  std::vector<std::vector<Eigen::Vector2d>> direct, mirrored;  // per prediction, 68 points
  for (const Eigen::Vector2d& sh : shifts) {
    const dlib::rectangle rect(std::lround(rc[0] + sh.x()), std::lround(rc[1] + sh.y()), std::lround(rc[2] + sh.x()),
                               std::lround(rc[3] + sh.y()));
    const dlib::full_object_detection shape = predictor(img, rect);
    std::vector<Eigen::Vector2d> pts(kFaceLandmarkCount);
    for (int i = 0; i < kFaceLandmarkCount; ++i)
      pts[static_cast<size_t>(i)] = Eigen::Vector2d(static_cast<double>(shape.part(static_cast<unsigned long>(i)).x()),
                                                    static_cast<double>(shape.part(static_cast<unsigned long>(i)).y()));
    direct.push_back(pts);
    if (o.mirror_average) {
      const dlib::rectangle frect(W - rect.right(), rect.top(), W - rect.left(), rect.bottom());
      const dlib::full_object_detection fs = predictor(flipped, frect);
      for (int i = 0; i < kFaceLandmarkCount; ++i) {
        const dlib::point q = fs.part(static_cast<unsigned long>(mirror[static_cast<size_t>(i)]));
        pts[static_cast<size_t>(i)] = Eigen::Vector2d(static_cast<double>(W - q.x()), static_cast<double>(q.y()));
      }
      mirrored.push_back(pts);
    }
  }
  auto mean_of = [](const std::vector<std::vector<Eigen::Vector2d>>& v, int i) {
    Eigen::Vector2d m = Eigen::Vector2d::Zero();
    for (const auto& p : v) m += p[static_cast<size_t>(i)];
    return Eigen::Vector2d(m / static_cast<double>(v.size()));
  };
  out.px.assign(kFaceLandmarkCount, Eigen::Vector2d::Zero());
  out.spread_px.assign(kFaceLandmarkCount, 0.0);
  out.scatter_px.assign(kFaceLandmarkCount, 0.0);
  for (int i = 0; i < kFaceLandmarkCount; ++i) {
    const Eigen::Vector2d md = mean_of(direct, i);
    Eigen::Vector2d m = md;
    if (o.mirror_average) {
      const Eigen::Vector2d mm = mean_of(mirrored, i);
      out.spread_px[static_cast<size_t>(i)] = (mm - md).norm();
      m = 0.5 * (md + mm);
    }
    double ss = 0;
    int cnt = 0;
    for (const auto* set : {&direct, &mirrored})
      for (const auto& p : *set) {
        ss += (p[static_cast<size_t>(i)] - m).squaredNorm();
        ++cnt;
      }
    out.scatter_px[static_cast<size_t>(i)] = std::sqrt(ss / std::max(1, cnt));
    // dlib's points are pixel indices; their centres are at +0.5.
    out.px[static_cast<size_t>(i)] = m + Eigen::Vector2d(0.5, 0.5);
  }
  out.predict_seconds = seconds_since(t);
  return out;
}

}  // namespace

FaceLandmarkResult FaceLandmarkDetector::detect(const PointCloud& scan, const Eigen::Matrix4d& generic_to_scan,
                                                const RowMatX3d& generic_landmarks68) const {
  const FaceLandmarkOptions& o = impl_->options;
  const auto t_start = Clock::now();
  FaceLandmarkResult result;
  if (scan.size() < o.min_points)
    throw InvalidInput("the scan has " + std::to_string(scan.size()) + " points; facial landmark detection needs at least " +
                       std::to_string(o.min_points));
  if (!scan.P.allFinite()) throw InvalidInput("the scan has non-finite point coordinates");
  if (generic_landmarks68.rows() != kFaceLandmarkCount || !generic_landmarks68.allFinite())
    throw InvalidInput("face landmarks: the generic landmarks must be 68 finite points");
  if (!generic_to_scan.allFinite()) throw InvalidInput("face landmarks: the head pose is not finite");
  const Eigen::Matrix3d A = generic_to_scan.topLeftCorner<3, 3>();
  const Eigen::Vector3d tr = generic_to_scan.topRightCorner<3, 1>();
  const double det = A.determinant();
  if (!(std::abs(det) > 0.0) || !std::isfinite(det)) throw InvalidInput("face landmarks: the head pose is singular");
  const double scale = std::cbrt(std::abs(det));  // scan units per generic unit

  auto t = Clock::now();
  const SplatSizes sizes = splat_sizes(scan, o);
  result.spacing_seconds = seconds_since(t);
  result.render_seconds += result.spacing_seconds;
  const auto& names = multipie68_names();
  ViewRender front_render;
  ViewPrediction front_prediction;
  RowMatX3d lm_scan(kFaceLandmarkCount, 3);
  for (int i = 0; i < kFaceLandmarkCount; ++i)
    lm_scan.row(i) = (A * generic_landmarks68.row(i).transpose() + tr).transpose();
  const FaceCamera front = front_camera(A, lm_scan, o);
  // Per view, per point: the back-projected position.
  std::vector<std::vector<BackProjected>> found;
  for (size_t vi = 0; vi < o.views.size(); ++vi) {
    const FaceCamera cam = turned_camera(front, o.views[vi].x(), o.views[vi].y());
    // ---- render ----
    t = Clock::now();
    ViewRender v = render_view(scan, sizes, cam, o, scale);
    result.render_seconds += seconds_since(t);
    // Projected rectangle of the generic landmarks.
    Eigen::Vector4d proj_rect(kInf, kInf, -kInf, -kInf);
    for (int i = 0; i < kFaceLandmarkCount; ++i) {
      const Eigen::Vector3d s = cam.project(lm_scan.row(i).transpose());
      proj_rect[0] = std::min(proj_rect[0], s.x());
      proj_rect[1] = std::min(proj_rect[1], s.y());
      proj_rect[2] = std::max(proj_rect[2], s.x());
      proj_rect[3] = std::max(proj_rect[3], s.y());
    }
    // One prediction per light, averaged in the picture.
    ViewPrediction p;
    for (size_t li = 0; li < o.lights.size(); ++li) {
      viz::Image picture = shade_view(v, scan, cam, o, scale, o.lights[li]);
      ViewPrediction pl = predict_points(picture, proj_rect, impl_->predictor, impl_->face_detector, o);
      if (li == 0) {
        p = std::move(pl);
        v.render = std::move(picture);
      } else {
        for (int i = 0; i < kFaceLandmarkCount; ++i) {
          p.px[static_cast<size_t>(i)] += pl.px[static_cast<size_t>(i)];
          p.spread_px[static_cast<size_t>(i)] += pl.spread_px[static_cast<size_t>(i)];
          p.scatter_px[static_cast<size_t>(i)] += pl.scatter_px[static_cast<size_t>(i)];
        }
        p.detect_seconds += pl.detect_seconds;
        p.predict_seconds += pl.predict_seconds;
      }
    }
    const double nl = static_cast<double>(o.lights.size());
    for (int i = 0; i < kFaceLandmarkCount; ++i) {
      p.px[static_cast<size_t>(i)] /= nl;
      p.spread_px[static_cast<size_t>(i)] /= nl;
      p.scatter_px[static_cast<size_t>(i)] /= nl;
    }
    result.detect_seconds += p.detect_seconds;
    result.predict_seconds += p.predict_seconds;
    t = Clock::now();
    std::vector<BackProjected> b(kFaceLandmarkCount);
    for (int i = 0; i < kFaceLandmarkCount; ++i)
      b[static_cast<size_t>(i)] = back_project(v, sizes, cam, p.px[static_cast<size_t>(i)], o, scale);
    found.push_back(std::move(b));
    result.backproject_seconds += seconds_since(t);
    if (vi == 0) {
      result.camera = cam;
      result.splatted_points = v.splatted;
      result.splat_radius_px = v.radius_px;
      front_render = std::move(v);
      front_prediction = std::move(p);
    }
  }
  // ---- combine the views, correct ----
  result.landmarks.clear();
  result.valid_count = 0;
  const FaceCamera& cam = result.camera;
  for (int i = 0; i < kFaceLandmarkCount; ++i) {
    FaceLandmark l;
    l.index = i;
    l.name = names[static_cast<size_t>(i)];
    l.group = landmark_group(i);
    l.pixel = front_prediction.px[static_cast<size_t>(i)];
    l.spread_px = front_prediction.spread_px[static_cast<size_t>(i)];
    l.scatter_px = front_prediction.scatter_px[static_cast<size_t>(i)];
    l.uncertainty = l.scatter_px / cam.pixels_per_unit;
    // The views' positions in the front camera's frame (right, up, view).
    std::vector<Eigen::Vector3d> q;
    for (const auto& f : found)
      if (f[static_cast<size_t>(i)].valid) {
        const Eigen::Vector3d d = f[static_cast<size_t>(i)].position - cam.center;
        q.emplace_back(d.dot(cam.right), d.dot(cam.up), d.dot(cam.view));
      }
    l.interpolated = found[0][static_cast<size_t>(i)].interpolated;
    l.views = static_cast<int>(q.size());
    if (!q.empty()) {
      Eigen::Vector3d c = Eigen::Vector3d::Zero();
      if (o.view_median && q.size() >= 3) {
        for (int k = 0; k < 3; ++k) {
          std::vector<double> s;
          for (const Eigen::Vector3d& x : q) s.push_back(x[k]);
          std::sort(s.begin(), s.end());
          const size_t m = s.size() / 2;
          c[k] = s.size() % 2 ? s[m] : 0.5 * (s[m - 1] + s[m]);
        }
      } else {
        for (const Eigen::Vector3d& x : q) c += x;
        c /= static_cast<double>(q.size());
      }
      double ss = 0;
      for (const Eigen::Vector3d& x : q) ss += (x - c).squaredNorm();
      l.view_spread = std::sqrt(ss / static_cast<double>(q.size()));
      l.position = cam.center + c.x() * cam.right + c.y() * cam.up + c.z() * cam.view;
      if (!o.offsets.empty()) {
        // The measured error is removed: position − offset.
        const Eigen::Vector3d& off = o.offsets[static_cast<size_t>(i)];
        l.position -= scale * (off.x() * cam.right + off.y() * cam.up - off.z() * cam.view);
      }
      l.valid = true;
      l.weight = o.group_weights[static_cast<size_t>(l.group)];
      ++result.valid_count;
    }
    result.landmarks.push_back(l);
  }
  result.rectangle = front_prediction.rectangle;
  result.face_detected = front_prediction.face_detected;
  result.warnings = front_prediction.warnings;

  // ---- picture for people ----
  const Eigen::Vector4d& rc = result.rectangle;
  result.render = front_render.render;
  result.image = front_render.render;
  result.image.draw_rect(static_cast<int>(rc[0]), static_cast<int>(rc[1]), static_cast<int>(rc[2]),
                         static_cast<int>(rc[3]), result.face_detected ? viz::kCyan : viz::kOrange);
  for (const FaceLandmark& l : result.landmarks)
    result.image.draw_disc(l.pixel.x(), l.pixel.y(), 2.0, l.valid ? viz::kGreen : viz::kRed);
  result.load_seconds = 0.0;
  result.seconds = seconds_since(t_start);
  return result;
}

FaceLandmarkResult detect_face_landmarks(const PointCloud& scan, const Eigen::Matrix4d& generic_to_scan,
                                         const RowMatX3d& generic_landmarks68, const FaceLandmarkOptions& options) {
  const FaceLandmarkDetector detector(options);
  FaceLandmarkResult r = detector.detect(scan, generic_to_scan, generic_landmarks68);
  r.load_seconds = detector.load_seconds();
  r.seconds += r.load_seconds;
  return r;
}

}  // namespace headforge::detect
