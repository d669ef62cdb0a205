#include "headforge/fit/silhouette.h"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>

#include "headforge/core/errors.h"

namespace headforge::fit {

namespace {

constexpr int kViewAxes[3][2] = {{1, 2}, {0, 2}, {0, 1}};

// Pixel index range [lo, hi] whose centres (k + 0.5) lie in [a, b], clamped to
// the image. Works in double before the cast so far-away geometry cannot
// overflow an int.
inline bool centre_range(double a, double b, int res, int& lo, int& hi) {
  const double l = std::ceil(a - 0.5), h = std::floor(b - 0.5);
  if (!(l <= h)) return false;
  if (h < 0.0 || l > res - 1) return false;
  lo = static_cast<int>(std::max(0.0, l));
  hi = static_cast<int>(std::min(static_cast<double>(res - 1), h));
  return lo <= hi;
}

// Fills the pixels whose centres lie inside triangle (a, b, c) (either
// winding; edges included).
inline void fill_triangle(std::uint8_t* img, int res, double ax, double ay, double bx, double by, double cx,
                          double cy) {
  double area = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
  if (area == 0.0 || !std::isfinite(area)) return;
  if (area < 0.0) {
    std::swap(bx, cx);
    std::swap(by, cy);
  }
  int i0, i1, j0, j1;
  if (!centre_range(std::min({ax, bx, cx}), std::max({ax, bx, cx}), res, i0, i1)) return;
  if (!centre_range(std::min({ay, by, cy}), std::max({ay, by, cy}), res, j0, j1)) return;
  // Edge functions e(p) = (q1 − q0) × (p − q0), positive inside for CCW.
  const double e0x = bx - ax, e0y = by - ay;
  const double e1x = cx - bx, e1y = cy - by;
  const double e2x = ax - cx, e2y = ay - cy;
  for (int j = j0; j <= j1; ++j) {
    const double py = j + 0.5;
    std::uint8_t* row = img + static_cast<size_t>(j) * res;
    const double px0 = i0 + 0.5;
    double w0 = e0x * (py - ay) - e0y * (px0 - ax);
    double w1 = e1x * (py - by) - e1y * (px0 - bx);
    double w2 = e2x * (py - cy) - e2y * (px0 - cx);
    for (int i = i0; i <= i1; ++i) {
      if (w0 >= 0.0 && w1 >= 0.0 && w2 >= 0.0) row[i] = 1;
      w0 -= e0y;
      w1 -= e1y;
      w2 -= e2y;
    }
  }
}

inline double plane_value(const ClipPlane& p, const double* x) { return p[0] * x[0] + p[1] * x[1] + p[2] * x[2] + p[3]; }

// Clips a convex polygon (n ≤ 8 points of 3 coordinates) against one plane.
int clip_polygon(const double (*in)[3], int n, const ClipPlane& plane, double (*out)[3]) {
  int m = 0;
  for (int k = 0; k < n; ++k) {
    const double* a = in[k];
    const double* b = in[(k + 1) % n];
    const double da = plane_value(plane, a), db = plane_value(plane, b);
    if (da >= 0.0) {
      out[m][0] = a[0];
      out[m][1] = a[1];
      out[m][2] = a[2];
      ++m;
    }
    if ((da >= 0.0) != (db >= 0.0)) {
      const double t = da / (da - db);
      for (int c = 0; c < 3; ++c) out[m][c] = a[c] + t * (b[c] - a[c]);
      ++m;
    }
  }
  return m;
}

}  // namespace

bool kept_by_planes(const std::vector<ClipPlane>& planes, const Eigen::Vector3d& x) {
  for (const ClipPlane& p : planes)
    if (p.head<3>().dot(x) + p[3] < 0.0) return false;
  return true;
}

ClipPlane transform_plane(const ClipPlane& plane, const Eigen::Matrix4d& transform) {
  // Kept set {x : pᵀ[x;1] ≥ 0}; image points y = M x, so pᵀ M⁻¹ [y;1] ≥ 0.
  const Eigen::Matrix4d inv = transform.inverse();
  Eigen::Vector4d q = (plane.transpose() * inv).transpose();
  const double n = q.head<3>().norm();
  if (!(n > 0.0) || !std::isfinite(n)) throw InvalidInput("clipping plane has a zero or non-finite normal");
  // The sign of det(M) does not matter: the kept side follows the points.
  return q / n;
}

SilhouetteGrid SilhouetteGrid::around(const Aabb& box, int resolution, double margin) {
  if (resolution < 4) throw InvalidInput("silhouette resolution must be at least 4 pixels");
  if (box.empty()) throw InvalidInput("cannot frame silhouettes around an empty box");
  SilhouetteGrid g;
  const double side = std::max(box.extent().maxCoeff(), 1e-300) * margin;
  g.resolution = resolution;
  g.pixel_size = side / resolution;
  g.origin = box.center() - Eigen::Vector3d::Constant(0.5 * side);
  return g;
}

void Silhouettes::reset(int res) {
  resolution = res;
  for (auto& m : mask) m.assign(static_cast<size_t>(res) * res, 0);
}

int Silhouettes::count(int view) const {
  int n = 0;
  for (std::uint8_t v : mask[view]) n += v;
  return n;
}

ClipPlane plane_in_pixels(const ClipPlane& plane, const SilhouetteGrid& grid) {
  // x = origin + h p  →  n·x + d = h n·p + (n·origin + d).
  ClipPlane q;
  q.head<3>() = plane.head<3>() * grid.pixel_size;
  q[3] = plane.head<3>().dot(grid.origin) + plane[3];
  return q;
}

void rasterize_mesh_pixels(const RowMatX3d& Vpix, const RowMatX3i& F, int resolution,
                           const std::vector<ClipPlane>& planes_pix, Silhouettes& out) {
  out.reset(resolution);
  const int res = resolution;
  std::uint8_t* img[3] = {out.mask[0].data(), out.mask[1].data(), out.mask[2].data()};
  const int nf = static_cast<int>(F.rows());
  const int np = static_cast<int>(planes_pix.size());
  // Per-vertex side of every plane, computed once.
  std::vector<std::uint8_t> inside;
  if (np > 0) {
    inside.assign(static_cast<size_t>(Vpix.rows()), 1);
    for (int v = 0; v < Vpix.rows(); ++v)
      for (const ClipPlane& p : planes_pix)
        if (plane_value(p, Vpix.row(v).data()) < 0.0) {
          inside[v] = 0;
          break;
        }
  }
  for (int f = 0; f < nf; ++f) {
    const int a = F(f, 0), b = F(f, 1), c = F(f, 2);
    const double* pa = Vpix.row(a).data();
    const double* pb = Vpix.row(b).data();
    const double* pc = Vpix.row(c).data();
    if (np == 0 || (inside[a] && inside[b] && inside[c])) {
      for (int view = 0; view < 3; ++view) {
        const int u = kViewAxes[view][0], w = kViewAxes[view][1];
        fill_triangle(img[view], res, pa[u], pa[w], pb[u], pb[w], pc[u], pc[w]);
      }
      continue;
    }
    // Partially clipped: clip the polygon against every plane, then fan.
    double poly[2][10][3];
    int n = 3;
    for (int c3 = 0; c3 < 3; ++c3) {
      poly[0][0][c3] = pa[c3];
      poly[0][1][c3] = pb[c3];
      poly[0][2][c3] = pc[c3];
    }
    int cur = 0;
    for (int k = 0; k < np && n >= 3; ++k) {
      if (n + 1 > 10) break;  // cannot happen for ≤ 7 planes
      n = clip_polygon(poly[cur], n, planes_pix[k], poly[1 - cur]);
      cur = 1 - cur;
    }
    if (n < 3) continue;
    for (int view = 0; view < 3; ++view) {
      const int u = kViewAxes[view][0], w = kViewAxes[view][1];
      for (int k = 1; k + 1 < n; ++k)
        fill_triangle(img[view], res, poly[cur][0][u], poly[cur][0][w], poly[cur][k][u], poly[cur][k][w],
                      poly[cur][k + 1][u], poly[cur][k + 1][w]);
    }
  }
}

void rasterize_mesh(const RowMatX3d& V, const RowMatX3i& F, const SilhouetteGrid& grid,
                    const std::vector<ClipPlane>& planes, Silhouettes& out) {
  RowMatX3d Vpix = (V.rowwise() - grid.origin.transpose()) / grid.pixel_size;
  std::vector<ClipPlane> pp;
  pp.reserve(planes.size());
  for (const ClipPlane& p : planes) pp.push_back(plane_in_pixels(p, grid));
  rasterize_mesh_pixels(Vpix, F, grid.resolution, pp, out);
}

void splat_points(const RowMatX3d& P, const Eigen::VectorXd& radius, const SilhouetteGrid& grid,
                  const std::vector<ClipPlane>& planes, Silhouettes& out) {
  out.reset(grid.resolution);
  const int res = grid.resolution;
  const bool has_radius = radius.size() == P.rows();
  for (int k = 0; k < P.rows(); ++k) {
    const Eigen::Vector3d x = P.row(k).transpose();
    if (!kept_by_planes(planes, x)) continue;
    const Eigen::Vector3d p = (x - grid.origin) / grid.pixel_size;
    const double r = has_radius ? radius[k] / grid.pixel_size : 0.0;
    for (int view = 0; view < 3; ++view) {
      const double u = p[kViewAxes[view][0]], w = p[kViewAxes[view][1]];
      std::uint8_t* img = out.mask[view].data();
      const double fu = std::floor(u), fw = std::floor(w);
      if (fu >= 0 && fw >= 0 && fu < res && fw < res)
        img[static_cast<size_t>(fw) * res + static_cast<size_t>(fu)] = 1;
      if (r <= 0.5) continue;
      int j0, j1;
      if (!centre_range(w - r, w + r, res, j0, j1)) continue;
      const double r2 = r * r;
      for (int j = j0; j <= j1; ++j) {
        const double dy = j + 0.5 - w;
        const double half = std::sqrt(std::max(0.0, r2 - dy * dy));
        int i0, i1;
        if (!centre_range(u - half, u + half, res, i0, i1)) continue;
        std::fill(img + static_cast<size_t>(j) * res + i0, img + static_cast<size_t>(j) * res + i1 + 1,
                  std::uint8_t{1});
      }
    }
  }
}

void fill_enclosed_holes(Silhouettes& s) {
  const int res = s.resolution;
  std::vector<int> stack;
  std::vector<std::uint8_t> outside;
  for (auto& m : s.mask) {
    outside.assign(m.size(), 0);
    stack.clear();
    auto push = [&](int i, int j) {
      const size_t k = static_cast<size_t>(j) * res + i;
      if (!m[k] && !outside[k]) {
        outside[k] = 1;
        stack.push_back(static_cast<int>(k));
      }
    };
    for (int i = 0; i < res; ++i) {
      push(i, 0);
      push(i, res - 1);
      push(0, i);
      push(res - 1, i);
    }
    while (!stack.empty()) {
      const int k = stack.back();
      stack.pop_back();
      const int i = k % res, j = k / res;
      if (i > 0) push(i - 1, j);
      if (i + 1 < res) push(i + 1, j);
      if (j > 0) push(i, j - 1);
      if (j + 1 < res) push(i, j + 1);
    }
    for (size_t k = 0; k < m.size(); ++k)
      if (!outside[k]) m[k] = 1;
  }
}

int xor_count(const Silhouettes& a, const Silhouettes& b, int view) {
  const auto& x = a.mask[view];
  const auto& y = b.mask[view];
  const size_t n = std::min(x.size(), y.size());
  int c = 0;
  for (size_t k = 0; k < n; ++k) c += x[k] ^ y[k];
  return c;
}

}  // namespace headforge::fit
