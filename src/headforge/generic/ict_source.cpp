#include "headforge/generic/ict_source.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include "headforge/core/errors.h"
#include "headforge/io/mesh_io.h"

namespace headforge::generic {

namespace {

/// The vertices [begin, end) of `mesh` (scaled) and the faces whose corners
/// all lie in that range, reindexed from `begin`.
TriMesh extract_part(const TriMesh& mesh, int begin, int end, double scale) {
  TriMesh part;
  part.V = mesh.V.middleRows(begin, end - begin) * scale;
  std::vector<int> keep;
  keep.reserve(static_cast<size_t>(mesh.num_faces()));
  for (int f = 0; f < mesh.num_faces(); ++f) {
    bool inside = true;
    for (int k = 0; k < 3; ++k) inside = inside && mesh.F(f, k) >= begin && mesh.F(f, k) < end;
    if (inside) keep.push_back(f);
  }
  part.F.resize(static_cast<Eigen::Index>(keep.size()), 3);
  for (size_t i = 0; i < keep.size(); ++i)
    for (int k = 0; k < 3; ++k) part.F(static_cast<Eigen::Index>(i), k) = mesh.F(keep[i], k) - begin;
  return part;
}

TriMesh read_ict_obj(const std::filesystem::path& obj) {
  if (!std::filesystem::is_regular_file(obj)) throw IoError("ICT mesh not found: " + obj.string());
  io::ReadOptions read;
  read.read_materials = false;
  return io::read_mesh(obj, read);
}

}  // namespace

std::vector<int> read_ict_landmarks68(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("cannot open ICT landmark file " + path.string());
  std::stringstream buffer;
  buffer << in.rdbuf();
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(buffer.str());
  } catch (const nlohmann::json::exception& e) {
    throw InvalidInput(path.string() + ": not valid JSON (" + e.what() + ")");
  }
  if (!j.is_object() || !j.contains("idx_to_landmark_verts") || !j["idx_to_landmark_verts"].is_array())
    throw InvalidInput(path.string() + ": no idx_to_landmark_verts array");
  std::vector<int> out;
  for (const auto& v : j["idx_to_landmark_verts"]) {
    if (!v.is_number_integer()) throw InvalidInput(path.string() + ": idx_to_landmark_verts holds a non-integer");
    out.push_back(v.get<int>());
  }
  if (out.size() != 68)
    throw InvalidInput(path.string() + ": idx_to_landmark_verts has " + std::to_string(out.size()) +
                       " entries, expected 68");
  return out;
}

TriMesh ict_skin(const TriMesh& mesh) {
  if (mesh.num_vertices() < kIctSkinEnd)
    throw InvalidInput("ICT mesh has " + std::to_string(mesh.num_vertices()) + " vertices, expected at least " +
                       std::to_string(kIctSkinEnd) + " (the ICT skin)");
  return extract_part(mesh, kIctSkinBegin, kIctSkinEnd, 1.0);
}

TriMesh read_ict_skin(const std::filesystem::path& obj) {
  const TriMesh mesh = read_ict_obj(obj);
  try {
    return ict_skin(mesh);
  } catch (const InvalidInput& e) {
    throw InvalidInput(obj.string() + ": " + e.what());
  }
}

IctHead ict_head_from_mesh(const TriMesh& mesh, std::vector<int> landmarks68) {
  if (mesh.num_vertices() < kIctEyeballEnd)
    throw InvalidInput("ICT mesh has " + std::to_string(mesh.num_vertices()) + " vertices, expected at least " +
                       std::to_string(kIctEyeballEnd) + " (ICT Face Model topology)");
  if (landmarks68.size() != 68)
    throw InvalidInput("ICT landmark list has " + std::to_string(landmarks68.size()) + " entries, expected 68");
  for (int v : landmarks68)
    if (v < kIctSkinBegin || v >= kIctSkinEnd)
      throw InvalidInput("ICT landmark vertex " + std::to_string(v) + " is not a skin vertex (0.." +
                         std::to_string(kIctSkinEnd - 1) + ")");
  IctHead head;
  head.skin = extract_part(mesh, kIctSkinBegin, kIctSkinEnd, kIctToMillimetres);
  head.eyeballs = extract_part(mesh, kIctEyeballBegin, kIctEyeballEnd, kIctToMillimetres);
  if (head.skin.num_faces() == 0) throw InvalidInput("ICT mesh has no skin faces");
  if (head.eyeballs.num_faces() == 0) throw InvalidInput("ICT mesh has no eyeball faces");
  head.landmarks68 = std::move(landmarks68);
  return head;
}

IctHead load_ict_head(const std::filesystem::path& ict_dir) {
  const std::filesystem::path obj = ict_dir / "generic_neutral_mesh.obj";
  const std::filesystem::path json = ict_dir / "vertex_indices.json";
  if (!std::filesystem::is_regular_file(obj)) throw IoError("ICT mesh not found: " + obj.string());
  if (!std::filesystem::is_regular_file(json)) throw IoError("ICT landmark file not found: " + json.string());
  io::ReadOptions read;
  read.read_materials = false;
  const TriMesh mesh = io::read_mesh(obj, read);
  std::vector<int> landmarks = read_ict_landmarks68(json);
  IctHead head;
  try {
    head = ict_head_from_mesh(mesh, std::move(landmarks));
  } catch (const InvalidInput& e) {
    throw InvalidInput(obj.string() + ": " + e.what());
  }
  head.source = ict_dir;
  return head;
}

IctHead ict_identity_mix(const std::filesystem::path& ict_dir, const std::vector<double>& weights) {
  const std::filesystem::path neutral_obj = ict_dir / "generic_neutral_mesh.obj";
  const std::filesystem::path json = ict_dir / "vertex_indices.json";
  if (!std::filesystem::is_regular_file(json)) throw IoError("ICT landmark file not found: " + json.string());
  TriMesh mix = read_ict_obj(neutral_obj);
  const RowMatX3d neutral = mix.V;
  for (size_t k = 0; k < weights.size(); ++k) {
    if (weights[k] == 0.0) continue;
    char name[32];
    std::snprintf(name, sizeof name, "identity%03d.obj", static_cast<int>(k));
    const std::filesystem::path obj = ict_dir / name;
    const TriMesh id = read_ict_obj(obj);
    if (id.num_vertices() != neutral.rows())
      throw InvalidInput(obj.string() + ": has " + std::to_string(id.num_vertices()) + " vertices, the neutral " +
                         std::to_string(neutral.rows()));
    mix.V += weights[k] * (id.V - neutral);
  }
  IctHead head;
  try {
    head = ict_head_from_mesh(mix, read_ict_landmarks68(json));
  } catch (const InvalidInput& e) {
    throw InvalidInput(neutral_obj.string() + ": " + e.what());
  }
  head.source = ict_dir;
  return head;
}

void place_ict_head(IctHead& head, const Eigen::Isometry3d& placement) {
  const Eigen::Matrix3d R = placement.linear();
  const Eigen::RowVector3d t = placement.translation().transpose();
  head.skin.V = (head.skin.V * R.transpose()).rowwise() + t;
  head.eyeballs.V = (head.eyeballs.V * R.transpose()).rowwise() + t;
  if (head.skin.has_normals()) head.skin.N = head.skin.N * R.transpose();
  if (head.eyeballs.has_normals()) head.eyeballs.N = head.eyeballs.N * R.transpose();
}

RandomIctHead random_ict_head(const std::filesystem::path& ict_dir, const RandomIctHeadOptions& o) {
  if (o.identities < 0 || o.identities > kIctIdentityCount)
    throw InvalidInput("random ICT head: identities must be in 0.." + std::to_string(kIctIdentityCount));
  if (!(o.weight_sigma >= 0.0) || !(o.weight_clip >= 0.0))
    throw InvalidInput("random ICT head: weight_sigma and weight_clip must be non-negative");
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  RandomIctHead out;
  out.weights.resize(static_cast<size_t>(o.identities));
  for (double& w : out.weights) w = std::clamp(o.weight_sigma * normal(rng), -o.weight_clip, o.weight_clip);
  out.yaw_deg = o.max_yaw_deg * uniform(rng);
  Eigen::Vector3d t;
  for (int k = 0; k < 3; ++k) t[k] = o.max_translation_mm * uniform(rng);
  out.placement = Eigen::Translation3d(t) * Eigen::AngleAxisd(out.yaw_deg * M_PI / 180.0, Eigen::Vector3d::UnitY());
  out.head = ict_identity_mix(ict_dir, out.weights);
  place_ict_head(out.head, out.placement);
  return out;
}

TriMesh ict_scan_surface(const IctHead& head) {
  TriMesh m;
  const int ns = head.skin.num_vertices();
  m.V.resize(ns + head.eyeballs.num_vertices(), 3);
  m.V.topRows(ns) = head.skin.V;
  m.V.bottomRows(head.eyeballs.num_vertices()) = head.eyeballs.V;
  m.F.resize(head.skin.num_faces() + head.eyeballs.num_faces(), 3);
  m.F.topRows(head.skin.num_faces()) = head.skin.F;
  m.F.bottomRows(head.eyeballs.num_faces()) = head.eyeballs.F.array() + ns;
  return m;
}

}  // namespace headforge::generic
