// PointCloudTarget (hierarchy.h): the points near a normal line, found by
// walking a bounding-volume hierarchy of the cloud along the cylinder, and
// the offset of the nearest layer (median or fitted plane).
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "headforge/core/errors.h"
#include "headforge/subdiv/hierarchy.h"

namespace headforge::subdiv {

namespace {

constexpr int kLeafPoints = 8;

struct Node {
  double lo[3];
  double hi[3];
  int begin = 0, end = 0;  ///< the node's points: P[begin, end)
  int right = -1;          ///< right child (the left child is the next node); -1 for a leaf
};

/// A point of the cylinder: its position relative to the line's foot and its
/// line parameter.
struct LinePoint {
  Eigen::Vector3d d;
  double t;
};

}  // namespace

struct PointCloudTarget::Tree {
  std::vector<std::array<double, 3>> P;  ///< the points in tree order (a leaf's points are contiguous)
  std::vector<Node> nodes;

  explicit Tree(const RowMatX3d& points) {
    const size_t n = static_cast<size_t>(points.rows());
    P.resize(n);
    for (size_t i = 0; i < n; ++i) P[i] = {points(i, 0), points(i, 1), points(i, 2)};
    nodes.reserve(2 * (n / kLeafPoints + 1));
    build(0, static_cast<int>(n));
  }

  int build(int begin, int end) {
    const int id = static_cast<int>(nodes.size());
    nodes.emplace_back();
    Node box;
    box.begin = begin;
    box.end = end;
    for (int k = 0; k < 3; ++k) {
      box.lo[k] = std::numeric_limits<double>::infinity();
      box.hi[k] = -std::numeric_limits<double>::infinity();
    }
    for (int i = begin; i < end; ++i)
      for (int k = 0; k < 3; ++k) {
        box.lo[k] = std::min(box.lo[k], P[static_cast<size_t>(i)][k]);
        box.hi[k] = std::max(box.hi[k], P[static_cast<size_t>(i)][k]);
      }
    if (end - begin > kLeafPoints) {
      int axis = 0;
      for (int k = 1; k < 3; ++k)
        if (box.hi[k] - box.lo[k] > box.hi[axis] - box.lo[axis]) axis = k;
      const int mid = begin + (end - begin) / 2;
      std::nth_element(P.begin() + begin, P.begin() + mid, P.begin() + end,
                       [axis](const std::array<double, 3>& a, const std::array<double, 3>& b) { return a[axis] < b[axis]; });
      build(begin, mid);
      box.right = build(mid, end);
    }
    nodes[static_cast<size_t>(id)] = box;
    return id;
  }

  /// Every point within `radius` of x, positions relative to `origin`
  /// (t = 0), in tree order.
  void ball(const Eigen::Vector3d& x, double radius, const Eigen::Vector3d& origin, std::vector<LinePoint>& out) const {
    out.clear();
    const double r2 = radius * radius;
    int stack[64];
    int top = 0;
    stack[top++] = 0;
    while (top > 0) {
      const int id = stack[--top];
      const Node& node = nodes[static_cast<size_t>(id)];
      double box2 = 0.0;
      for (int k = 0; k < 3; ++k) {
        const double below = node.lo[k] - x[k], above = x[k] - node.hi[k];
        if (below > 0.0) box2 += below * below;
        if (above > 0.0) box2 += above * above;
      }
      if (box2 > r2) continue;
      if (node.right < 0) {
        for (int i = node.begin; i < node.end; ++i) {
          const std::array<double, 3>& q = P[static_cast<size_t>(i)];
          const Eigen::Vector3d d(q[0] - x[0], q[1] - x[1], q[2] - x[2]);
          if (d.squaredNorm() > r2) continue;
          out.push_back({Eigen::Vector3d(q[0] - origin[0], q[1] - origin[1], q[2] - origin[2]), 0.0});
        }
        continue;
      }
      stack[top++] = node.right;
      stack[top++] = id + 1;
    }
  }

  /// Every point within `radius` of the line p + t n with |t| ≤ half_length,
  /// in tree order.
  void cylinder(const Eigen::Vector3d& p, const Eigen::Vector3d& n, double half_length, double radius,
                std::vector<LinePoint>& out) const {
    out.clear();
    const double r2 = radius * radius;
    // Slab test of the segment against each box grown by the radius (a
    // superset of the boxes within `radius` of the segment).
    double inv[3];
    bool flat[3];
    for (int k = 0; k < 3; ++k) {
      flat[k] = std::abs(n[k]) < 1e-300;
      inv[k] = flat[k] ? 0.0 : 1.0 / n[k];
    }
    int stack[64];
    int top = 0;
    stack[top++] = 0;
    while (top > 0) {
      const Node& node = nodes[static_cast<size_t>(stack[--top])];
      double t0 = -half_length, t1 = half_length;
      bool miss = false;
      for (int k = 0; k < 3 && !miss; ++k) {
        const double lo = node.lo[k] - radius - p[k], hi = node.hi[k] + radius - p[k];
        if (flat[k]) {
          miss = lo > 0.0 || hi < 0.0;
          continue;
        }
        double a = lo * inv[k], b = hi * inv[k];
        if (a > b) std::swap(a, b);
        t0 = std::max(t0, a);
        t1 = std::min(t1, b);
        miss = t0 > t1;
      }
      if (miss) continue;
      if (node.right < 0) {
        for (int i = node.begin; i < node.end; ++i) {
          const std::array<double, 3>& q = P[static_cast<size_t>(i)];
          const Eigen::Vector3d d(q[0] - p[0], q[1] - p[1], q[2] - p[2]);
          const double t = d.dot(n);
          if (std::abs(t) > half_length) continue;
          if (d.squaredNorm() - t * t > r2) continue;
          out.push_back({d, t});
        }
        continue;
      }
      // Depth ≤ log2(#P / kLeafPoints) + 1 < 64 for any int count.
      stack[top++] = node.right;
      stack[top++] = static_cast<int>(&node - nodes.data()) + 1;
    }
  }
};

PointCloudTarget::PointCloudTarget(const PointCloud& cloud, const Options& options) : options_(options) {
  if (cloud.size() == 0) throw InvalidInput("point cloud target: the cloud has no points");
  if (!cloud.P.allFinite()) throw InvalidInput("point cloud target: the cloud has a non-finite coordinate");
  if (!(options.max_distance > 0.0) || !std::isfinite(options.max_distance))
    throw InvalidInput("detail target: max_distance must be positive and finite");
  if (!(options.radius > 0.0) || !std::isfinite(options.radius))
    throw InvalidInput("point cloud target: radius must be positive and finite");
  if (options.min_points < 1) throw InvalidInput("point cloud target: min_points must be ≥ 1");
  if (options.plane_min_points < 3) throw InvalidInput("point cloud target: plane_min_points must be ≥ 3");
  if (!(options_.layer_gap > 0.0)) options_.layer_gap = 2.0 * options_.radius;
  if (!std::isfinite(options_.plane_radius)) throw InvalidInput("point cloud target: plane_radius must be finite");
  if (!(options_.plane_radius > 0.0)) options_.plane_radius = 3.0 * options_.radius;
  tree_ = std::make_unique<const Tree>(cloud.P);
}

PointCloudTarget::~PointCloudTarget() = default;
PointCloudTarget::PointCloudTarget(PointCloudTarget&&) noexcept = default;
PointCloudTarget& PointCloudTarget::operator=(PointCloudTarget&&) noexcept = default;

void PointCloudTarget::line_points(const Eigen::Vector3d& p, const Eigen::Vector3d& n, std::vector<double>& t) const {
  std::vector<LinePoint> found;
  tree_->cylinder(p, n, options_.max_distance, options_.radius, found);
  t.resize(found.size());
  for (size_t k = 0; k < found.size(); ++k) t[k] = found[k].t;
  std::sort(t.begin(), t.end());
}

namespace {

/// The plane estimate (hierarchy.h): t of the line's intersection with the
/// local plane around x = p + t_median n, from the neighbourhood `ball`
/// (positions relative to p), or NaN when there is no usable plane.
double plane_offset(const std::vector<LinePoint>& ball, const Eigen::Vector3d& n, double t_median, double radius,
                    double gap, int min_points) {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  // cos 75°: beyond it a small tilt error of the plane moves the intersection
  // far along the line.
  constexpr double kMinCos = 0.2588190451025208;
  constexpr double kTilt = 0.7;  // tan 35°
  thread_local std::vector<Eigen::Vector3d> e;
  thread_local std::vector<double> w, res, sorted;
  thread_local std::vector<char> use;
  e.clear();
  w.clear();
  const Eigen::Vector3d x = t_median * n;
  const double h2 = 0.25 * radius * radius;  // Gaussian width: half the neighbourhood radius
  for (const LinePoint& q : ball) {
    const Eigen::Vector3d d = q.d - x;
    const double along = d.dot(n);
    const double across2 = std::max(0.0, d.squaredNorm() - along * along);
    if (std::abs(along) > gap + kTilt * std::sqrt(across2)) continue;
    e.push_back(d);
    w.push_back(std::exp(-d.squaredNorm() / h2));
  }
  const size_t m = e.size();
  use.assign(m, 1);
  double t = kNaN;
  for (int pass = 0; pass < 2; ++pass) {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    double W = 0.0;
    int count = 0;
    for (size_t k = 0; k < m; ++k)
      if (use[k]) c += w[k] * e[k], W += w[k], ++count;
    if (count < min_points || !(W > 0.0)) return kNaN;
    c /= W;
    Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
    for (size_t k = 0; k < m; ++k)
      if (use[k]) {
        const Eigen::Vector3d f = e[k] - c;
        C.noalias() += w[k] * f * f.transpose();
      }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
    es.computeDirect(C);
    const Eigen::Vector3d ev = es.eigenvalues();
    // Points (nearly) on a line span no plane.
    if (!(ev(1) > 1e-12 * ev(2)) || !(ev(1) > 2.0 * ev(0))) return kNaN;
    const Eigen::Vector3d normal = es.eigenvectors().col(0);
    const double cn = normal.dot(n);
    if (std::abs(cn) < kMinCos) return kNaN;
    t = t_median + c.dot(normal) / cn;
    if (pass == 1) break;
    // Robust scale of the residuals; drop the points beyond 2.5 of it.
    res.resize(m);
    sorted.clear();
    for (size_t k = 0; k < m; ++k) {
      res[k] = std::abs((e[k] - c).dot(normal));
      sorted.push_back(res[k]);
    }
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    const double cut = 2.5 * 1.4826 * sorted[sorted.size() / 2];
    bool dropped = false;
    for (size_t k = 0; k < m; ++k)
      if (res[k] > cut) use[k] = 0, dropped = true;
    if (!dropped) break;
  }
  return t;
}

}  // namespace

std::optional<double> PointCloudTarget::offset(const Eigen::Vector3d& p, const Eigen::Vector3d& n) const {
  thread_local std::vector<LinePoint> pts, ball;
  tree_->cylinder(p, n, options_.max_distance, options_.radius, pts);
  if (pts.empty()) return std::nullopt;
  std::sort(pts.begin(), pts.end(), [](const LinePoint& a, const LinePoint& b) { return a.t < b.t; });
  // Layer containing the value nearest to 0.
  size_t nearest = 0;
  for (size_t k = 1; k < pts.size(); ++k)
    if (std::abs(pts[k].t) < std::abs(pts[nearest].t)) nearest = k;
  size_t lo = nearest, hi = nearest;
  while (lo > 0 && pts[lo].t - pts[lo - 1].t <= options_.layer_gap) --lo;
  while (hi + 1 < pts.size() && pts[hi + 1].t - pts[hi].t <= options_.layer_gap) ++hi;
  const size_t count = hi - lo + 1;
  if (static_cast<int>(count) < options_.min_points) return std::nullopt;
  const size_t mid = lo + count / 2;
  const double median = count % 2 == 1 ? pts[mid].t : 0.5 * (pts[mid - 1].t + pts[mid].t);
  if (options_.estimate == Estimate::Plane) {
    const double R = options_.plane_radius;
    tree_->ball(p + median * n, R, p, ball);
    const double t = plane_offset(ball, n, median, R, options_.layer_gap, options_.plane_min_points);
    if (std::isfinite(t) && t >= pts[lo].t - options_.radius && t <= pts[hi].t + options_.radius) return t;
  }
  return median;
}

}  // namespace headforge::subdiv
