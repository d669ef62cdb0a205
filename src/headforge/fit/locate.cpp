#include "headforge/fit/locate.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <fstream>
#include <sstream>

#include "headforge/core/errors.h"
#include "headforge/core/geometry.h"
#include "headforge/core/mesh_index.h"
#include "headforge/fit/fit_scan.h"
#include "headforge/generic/annotate.h"
#include "headforge/subdiv/surface_target.h"

namespace headforge::fit {

namespace {

Eigen::Vector3d normalised_bary(const Eigen::Vector3d& b) {
  Eigen::Vector3d c = b.cwiseMax(0.0);
  const double s = c.sum();
  return s > 0.0 ? Eigen::Vector3d(c / s) : Eigen::Vector3d::Constant(1.0 / 3.0);
}

Eigen::Vector3d evaluate(const RowMatX3d& V, const RowMatX3i& F, int f, const Eigen::Vector3d& b) {
  return b[0] * V.row(F(f, 0)).transpose() + b[1] * V.row(F(f, 1)).transpose() + b[2] * V.row(F(f, 2)).transpose();
}

void check_faces(const std::vector<GenericPoint>& points, int num_faces) {
  for (const GenericPoint& p : points)
    if (p.face < 0 || p.face >= num_faces)
      throw InvalidInput("point '" + p.name + "': face " + std::to_string(p.face) + " is not a control face (0.." +
                         std::to_string(num_faces - 1) + ")");
}

}  // namespace

std::pair<int, Eigen::Vector3d> descend_to_level(int face, const Eigen::Vector3d& bary, int levels) {
  Eigen::Vector3d b = normalised_bary(bary);
  int f = face;
  for (int l = 0; l < levels; ++l) {
    // Corner k holds the points with b_k ≥ 1/2: p = (2b_k − 1) v_k + 2 b_{k+1} m_k + 2 b_{k+2} m_{k+2}.
    int corner = -1;
    for (int k = 0; k < 3; ++k)
      if (b[k] >= 0.5) {
        corner = k;
        break;
      }
    Eigen::Vector3d c;
    if (corner >= 0) {
      const int k = corner;
      c = Eigen::Vector3d(2.0 * b[k] - 1.0, 2.0 * b[(k + 1) % 3], 2.0 * b[(k + 2) % 3]);
      f = 4 * f + k;
    } else {
      // Middle (m_0, m_1, m_2): p = (1 − 2b_2) m_0 + (1 − 2b_0) m_1 + (1 − 2b_1) m_2.
      c = Eigen::Vector3d(1.0 - 2.0 * b[2], 1.0 - 2.0 * b[0], 1.0 - 2.0 * b[1]);
      f = 4 * f + 3;
    }
    b = normalised_bary(c);
  }
  return {f, b};
}

std::pair<int, Eigen::Vector3d> ascend_to_control(int level_face, const Eigen::Vector3d& level_bary, int levels) {
  if (level_face < 0 || levels < 0) throw InvalidInput("ascend_to_control: a negative face or level count");
  Eigen::Vector3d c = normalised_bary(level_bary);
  int f = level_face;
  for (int l = 0; l < levels; ++l) {
    const int k = f % 4;
    Eigen::Vector3d b;
    if (k < 3) {
      // Corner child (v_k, m_k, m_{k+2}): the inverse of descend_to_level's map.
      b[k] = 0.5 * (c[0] + 1.0);
      b[(k + 1) % 3] = 0.5 * c[1];
      b[(k + 2) % 3] = 0.5 * c[2];
    } else {
      // Middle child (m_0, m_1, m_2).
      b = Eigen::Vector3d(0.5 * (1.0 - c[1]), 0.5 * (1.0 - c[2]), 0.5 * (1.0 - c[0]));
    }
    c = normalised_bary(b);
    f /= 4;
  }
  return {f, c};
}

std::vector<LocatedPoint> locate(const subdiv::Hierarchy& h, const std::vector<GenericPoint>& points, int level) {
  const int L = h.levels();
  if (level < 0) level = L;
  if (level > L)
    throw InvalidInput("level " + std::to_string(level) + " asked, the hierarchy has " + std::to_string(L));
  check_faces(points, static_cast<int>(h.F0.rows()));
  const TriMesh m = subdiv::hierarchy_level_mesh(h, level);
  std::vector<LocatedPoint> out(points.size());
#pragma omp parallel for schedule(static)
  for (size_t i = 0; i < points.size(); ++i) {
    const GenericPoint& p = points[i];
    LocatedPoint& q = out[i];
    q.name = p.name;
    q.face = p.face;
    q.bary = p.bary;
    const auto [f, b] = descend_to_level(p.face, p.bary, level);
    q.level_face = f;
    q.level_bary = b;
    q.position = evaluate(m.V, m.F, f, b);
  }
  return out;
}

std::vector<LocatedPoint> locate_on_control(const TriMesh& control, const std::vector<GenericPoint>& points) {
  check_faces(points, control.num_faces());
  std::vector<LocatedPoint> out(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    const GenericPoint& p = points[i];
    LocatedPoint& q = out[i];
    q.name = p.name;
    q.face = q.level_face = p.face;
    q.bary = p.bary;
    q.level_bary = normalised_bary(p.bary);
    q.position = evaluate(control.V, control.F, p.face, q.level_bary);
  }
  return out;
}

std::vector<GenericPoint> landmark_points(const generic::Annotations& a) {
  std::vector<GenericPoint> out;
  out.reserve(a.landmarks.size());
  for (const generic::Landmark& l : a.landmarks) out.push_back({l.name, l.point.face, l.point.bary});
  return out;
}

std::vector<GenericPoint> ict_points(const TriMesh& control, const generic::IctHead& ict) {
  const std::vector<generic::SurfacePoint> sp = generic::ict_correspondence(control, ict);
  std::vector<GenericPoint> out(sp.size());
  for (size_t i = 0; i < sp.size(); ++i) out[i] = {"ict" + std::to_string(i), sp[i].face, sp[i].bary};
  return out;
}

std::vector<GenericPoint> ict_points_on_level(const TriMesh& control, const generic::IctHead& ict, int levels) {
  if (levels < 0) throw InvalidInput("ict_points_on_level: levels must not be negative");
  if (levels == 0) return ict_points(control, ict);
  const TriMesh& skin = ict.skin;
  subdiv::SurfaceTarget::Options so;
  so.max_distance = FitOptions{}.detail_max_distance * bounding_box(skin.V).diagonal();
  const subdiv::SurfaceTarget target(skin, so);
  subdiv::HierarchyOptions ho;
  ho.levels = levels;
  const subdiv::HierarchyBuildResult h = subdiv::build_hierarchy(control, target, ho);
  TriMesh finest;
  finest.V = h.levels.back();
  finest.F = h.faces;
  const MeshIndex index(finest);
  const ClosestPoints cp = index.closest_points(skin.V);
  std::vector<GenericPoint> out(static_cast<size_t>(skin.num_vertices()));
  for (int i = 0; i < skin.num_vertices(); ++i) {
    if (cp.face[i] < 0) throw ProcessingError("ict_points_on_level: no closest point for an ICT vertex");
    const auto [f, b] = ascend_to_control(cp.face[i], cp.bary.row(i).transpose(), levels);
    out[static_cast<size_t>(i)] = {"ict" + std::to_string(i), f, b};
  }
  return out;
}

std::vector<GenericPoint> parse_generic_points(const std::string& text, const std::string& source) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw InvalidInput(source + ": not valid JSON (" + e.what() + ")");
  }
  if (!j.is_object() || !j.contains("points") || !j["points"].is_array())
    throw InvalidInput(source + ": expected an object with a \"points\" array");
  std::vector<GenericPoint> out;
  int index = 0;
  for (const auto& e : j["points"]) {
    const std::string where = source + ": points[" + std::to_string(index) + "]";
    if (!e.is_object() || !e.contains("face") || !e["face"].is_number_integer() || !e.contains("bary") ||
        !e["bary"].is_array() || e["bary"].size() != 3)
      throw InvalidInput(where + ": needs an integer \"face\" and a 3-number \"bary\"");
    GenericPoint p;
    p.face = e["face"].get<int>();
    for (int k = 0; k < 3; ++k) {
      if (!e["bary"][k].is_number()) throw InvalidInput(where + ": bary holds a non-number");
      p.bary[k] = e["bary"][k].get<double>();
    }
    if (!p.bary.allFinite() || p.bary.minCoeff() < -1e-9 || std::abs(p.bary.sum() - 1.0) > 1e-6)
      throw InvalidInput(where + ": bary must be non-negative and sum to 1");
    if (e.contains("name")) {
      if (!e["name"].is_string()) throw InvalidInput(where + ": name must be a string");
      p.name = e["name"].get<std::string>();
    } else {
      p.name = std::to_string(index);
    }
    out.push_back(p);
    ++index;
  }
  return out;
}

std::vector<GenericPoint> read_generic_points(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("cannot open points file " + path.string());
  std::stringstream buffer;
  buffer << in.rdbuf();
  return parse_generic_points(buffer.str(), path.string());
}

std::string generic_points_to_json(const std::vector<GenericPoint>& points) {
  nlohmann::json arr = nlohmann::json::array();
  for (const GenericPoint& p : points)
    arr.push_back({{"name", p.name}, {"face", p.face}, {"bary", {p.bary[0], p.bary[1], p.bary[2]}}});
  return nlohmann::json{{"points", arr}}.dump(1) + "\n";
}

std::string located_points_to_json(const std::vector<LocatedPoint>& points, int level) {
  nlohmann::json arr = nlohmann::json::array();
  for (const LocatedPoint& p : points)
    arr.push_back({{"name", p.name},
                   {"face", p.face},
                   {"bary", {p.bary[0], p.bary[1], p.bary[2]}},
                   {"level_face", p.level_face},
                   {"level_bary", {p.level_bary[0], p.level_bary[1], p.level_bary[2]}},
                   {"position", {p.position[0], p.position[1], p.position[2]}}});
  return nlohmann::json{{"level", level}, {"points", arr}}.dump(1) + "\n";
}

}  // namespace headforge::fit
