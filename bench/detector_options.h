#pragma once
// Command-line forms of the facial landmark detector's options shared by
// the benchmarks (detect_quality, fit_quality).
#include <Eigen/Core>

#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "headforge/detect/face_landmarks.h"

namespace headforge::bench {

/// An offsets table in the form of src/headforge/detect/landmark_offsets.inc
/// (68 rows {x, y, z}, // comments). Throws std::runtime_error when the file
/// does not hold 68 rows.
inline std::vector<Eigen::Vector3d> read_offsets_table(const std::string& path) {
  std::ifstream f(path);
  std::string line, text;
  while (std::getline(f, line)) text += line.substr(0, line.find("//")) + " ";
  for (char& c : text)
    if (c == '{' || c == '}' || c == ',') c = ' ';
  std::istringstream in(text);
  std::vector<double> v;
  for (double x; in >> x;) v.push_back(x);
  if (v.size() != 3 * detect::kFaceLandmarkCount) throw std::runtime_error(path + " does not hold 68 offsets");
  std::vector<Eigen::Vector3d> out;
  for (int i = 0; i < detect::kFaceLandmarkCount; ++i) out.emplace_back(v[3 * i], v[3 * i + 1], v[3 * i + 2]);
  return out;
}

/// "yaw:pitch,yaw:pitch,…" (degrees; a missing pitch is 0) as
/// FaceLandmarkOptions::views.
inline std::vector<Eigen::Vector2d> parse_views(const std::string& text) {
  std::vector<Eigen::Vector2d> views;
  std::istringstream in(text);
  for (std::string item; std::getline(in, item, ',');) {
    const size_t c = item.find(':');
    views.emplace_back(std::stod(item.substr(0, c)), c == std::string::npos ? 0.0 : std::stod(item.substr(c + 1)));
  }
  return views;
}

}  // namespace headforge::bench
