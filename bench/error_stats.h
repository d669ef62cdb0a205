#pragma once
// Summary statistics of a list of errors and number formatting, shared by the
// quality reports (fit_quality, detect_quality).
#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

namespace headforge::bench {

/// Mean, median, 95th percentile and maximum of a list of errors.
struct ErrorStats {
  double mean = 0, median = 0, p95 = 0, max = 0;
  int count = 0;
};

inline ErrorStats error_stats(std::vector<double> v) {
  ErrorStats s;
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  double sum = 0;
  for (double x : v) sum += x;
  s.count = static_cast<int>(v.size());
  s.mean = sum / static_cast<double>(v.size());
  s.median = v[v.size() / 2];
  s.p95 = v[std::min(v.size() - 1, static_cast<size_t>(0.95 * static_cast<double>(v.size())))];
  s.max = v.back();
  return s;
}

/// `x` with `prec` decimals.
inline std::string fmt(double x, int prec = 2) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", prec, x);
  return b;
}

}  // namespace headforge::bench
