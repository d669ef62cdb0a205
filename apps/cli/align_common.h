#pragma once
// Helpers shared by the alignment subcommands (register, warp, distance,
// registration-study): landmark loading with file names in every message,
// and JSON forms of the results.
#include <nlohmann/json.hpp>

#include <string>

#include "headforge/align/landmarks.h"
#include "headforge/align/surface_distance.h"
#include "headforge/core/errors.h"
#include "headforge/core/mesh.h"
#include "headforge/core/progress.h"
#include "headforge/io/file_util.h"
#include "headforge/io/landmarks_io.h"
#include "headforge/io/mesh_io.h"

namespace headforge::cli {

/// Reads a landmark file; vertex indices are resolved on `mesh` when given,
/// and refused (naming the file) when not.
inline align::LandmarkSet load_landmarks(const std::string& path, const TriMesh* mesh) {
  align::LandmarkSet set = io::read_landmarks(path);
  if (mesh) {
    align::resolve_landmarks(set, *mesh);
  } else {
    for (const align::Landmark& l : set.points)
      if (!l.has_position)
        throw InvalidInput(io::display_name(path) + ": landmark '" + l.name +
                           "' is a vertex index, but this file must give positions (x, y, z)");
  }
  if (set.size() == 0) throw InvalidInput(io::display_name(path) + " holds no landmarks");
  return set;
}

/// Reads a mesh that must have faces (a surface).
inline TriMesh load_surface(const std::string& path) {
  TriMesh m = io::read_mesh(path);
  if (m.num_faces() == 0) throw InvalidInput(io::display_name(path) + " has no faces (a surface is needed)");
  validate_mesh(m, io::display_name(path));
  return m;
}

/// Warns about names found in one landmark file only.
inline void report_unmatched(Reporter* reporter, const align::LandmarkCorrespondence& c, const std::string& a,
                             const std::string& b) {
  auto list = [](const std::vector<std::string>& v) {
    std::string s;
    for (size_t i = 0; i < v.size() && i < 10; ++i) s += (i ? ", " : "") + v[i];
    if (v.size() > 10) s += ", ... (" + std::to_string(v.size() - 10) + " more)";
    return s;
  };
  if (!c.only_in_a.empty())
    report_message(reporter, std::to_string(c.only_in_a.size()) + " landmarks only in " + a + ": " + list(c.only_in_a),
                   true);
  if (!c.only_in_b.empty())
    report_message(reporter, std::to_string(c.only_in_b.size()) + " landmarks only in " + b + ": " + list(c.only_in_b),
                   true);
}

inline nlohmann::json matrix_json(const Eigen::MatrixXd& m) {
  nlohmann::json j = nlohmann::json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    nlohmann::json row = nlohmann::json::array();
    for (Eigen::Index c = 0; c < m.cols(); ++c) row.push_back(m(r, c));
    j.push_back(row);
  }
  return j;
}

inline nlohmann::json directed_json(const align::DirectedDistance& d, double diagonal) {
  const double p = diagonal > 0.0 ? 100.0 / diagonal : 0.0;
  return {{"samples", d.count}, {"mean", d.mean},         {"rms", d.rms},        {"max", d.max},
          {"mean_percent", d.mean * p}, {"rms_percent", d.rms * p}, {"max_percent", d.max * p}};
}

inline nlohmann::json distance_json(const align::SurfaceDistanceResult& r) {
  return {{"isd", r.isd},
          {"rms", r.rms},
          {"hausdorff", r.hausdorff},
          {"diagonal", r.diagonal},
          {"isd_percent", r.isd_percent},
          {"rms_percent", r.rms_percent},
          {"hausdorff_percent", r.hausdorff_percent},
          {"a_to_b", directed_json(r.a_to_b, r.diagonal)},
          {"b_to_a", directed_json(r.b_to_a, r.diagonal)}};
}

}  // namespace headforge::cli
