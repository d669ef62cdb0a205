#include "headforge/fit/neck_detection.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace headforge::fit {

namespace {

double percentile_extent(std::vector<double>& v) {
  const size_t n = v.size();
  const size_t lo = static_cast<size_t>(std::floor(0.02 * static_cast<double>(n - 1)));
  const size_t hi = static_cast<size_t>(std::ceil(0.98 * static_cast<double>(n - 1)));
  std::nth_element(v.begin(), v.begin() + lo, v.end());
  const double a = v[lo];
  std::nth_element(v.begin(), v.begin() + hi, v.end());
  return v[hi] - a;
}

}  // namespace

std::optional<NeckLevel> find_neck_level(const RowMatX3d& points, const Eigen::Vector3d& up_in,
                                         const NeckDetectionOptions& o) {
  const double len = up_in.norm();
  if (points.rows() == 0 || !(len > 0.0) || o.slices < 3) return std::nullopt;
  const Eigen::Vector3d up = up_in / len;
  // Two directions perpendicular to up.
  Eigen::Vector3d e1 = up.unitOrthogonal();
  Eigen::Vector3d e2 = up.cross(e1);
  const Eigen::VectorXd h = points * up;
  const double hmax = h.maxCoeff(), hmin = h.minCoeff();
  const double height = hmax - hmin;
  if (!(height > 0.0)) return std::nullopt;
  const int n = o.slices;
  // Slice 0 is the top.
  std::vector<std::vector<double>> a(n), b(n);
  for (int i = 0; i < points.rows(); ++i) {
    int s = static_cast<int>((hmax - h[i]) / height * n);
    s = std::clamp(s, 0, n - 1);
    const Eigen::Vector3d x = points.row(i).transpose();
    a[s].push_back(x.dot(e1));
    b[s].push_back(x.dot(e2));
  }
  std::vector<double> width(n, -1.0);  // −1: too few points
  for (int s = 0; s < n; ++s)
    if (static_cast<int>(a[s].size()) >= o.min_slice_points)
      width[s] = std::max(percentile_extent(a[s]), percentile_extent(b[s]));
  std::optional<NeckLevel> best;
  const int j0 = std::max(1, static_cast<int>(std::floor(o.min_depth * n)));
  const int j1 = std::min(n - 2, static_cast<int>(std::ceil(o.max_depth * n)));
  for (int j = j0; j <= j1; ++j) {
    if (width[j] < 0.0) continue;
    double head = 0.0, below = 0.0;
    for (int s = 0; s < j; ++s) head = std::max(head, width[s]);
    for (int s = j + 1; s < n; ++s) below = std::max(below, width[s]);
    if (!(head > 0.0)) continue;
    if (width[j] > o.neck_ratio * head || below < o.shoulder_ratio * head) continue;
    if (!best || width[j] < best->neck_width) {
      NeckLevel lv;
      lv.height = hmax - height * (j + 1) / n;
      lv.head_width = head;
      lv.neck_width = width[j];
      lv.below_width = below;
      best = lv;
    }
  }
  return best;
}

}  // namespace headforge::fit
