#include "headforge/generic/ict_source.h"

#include <nlohmann/json.hpp>

#include <fstream>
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

}  // namespace headforge::generic
