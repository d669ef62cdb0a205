#pragma once
// The source of the generic head: the skin, eyeballs and 68 facial landmarks
// of the ICT Face Model Light (USC Institute for Creative Technologies, MIT
// license), read from its FaceXModel files.
//
// ICT facts used here (generic_neutral_mesh.obj, 26,719 vertices):
//  - vertices 0..11247 are the skin (face 0..9408, head and neck
//    9409..11247); the skin polygons form one manifold surface with four
//    boundary loops (two eye openings, the mouth opening, the neck);
//  - vertices 21451..24590 are the two eyeballs;
//  - vertex_indices.json: idx_to_landmark_verts holds the 68 Multi-PIE
//    facial landmark vertices (jaw 0–16, brows 17–26, nose 27–35,
//    eyes 36–47, mouth 48–67).
// ICT is in centimetres; everything returned here is in millimetres. Axes are
// ICT's: +Y up, +Z the direction the face looks, +X the subject's left.
#include <cstdint>
#include <filesystem>
#include <vector>

#include "headforge/core/mesh.h"

namespace headforge::generic {

/// First and one-past-last ICT vertex index of each part.
inline constexpr int kIctSkinBegin = 0;
inline constexpr int kIctSkinEnd = 11248;
inline constexpr int kIctEyeballBegin = 21451;
inline constexpr int kIctEyeballEnd = 24591;
/// Millimetres per ICT unit (ICT is in centimetres).
inline constexpr double kIctToMillimetres = 10.0;

/// The ICT neutral head, converted to millimetres (ICT is in cm), ICT axes:
/// +Y up, +Z where the face looks, +X the subject's left.
struct IctHead {
  /// ICT vertices 0..11247 with the SAME indices as the ICT file; the
  /// triangulated faces whose vertices all lie in that range (4 boundary
  /// loops: 2 eyes, mouth, neck).
  TriMesh skin;
  /// ICT eyeball vertices 21451..24590 reindexed from 0 (eyeball vertex i is
  /// ICT vertex 21451 + i), with their faces.
  TriMesh eyeballs;
  /// vertex_indices.json idx_to_landmark_verts (ICT indices, Multi-PIE 68 order).
  std::vector<int> landmarks68;
  /// Folder read (empty when built from a mesh in memory).
  std::filesystem::path source;
};

/// Reads generic_neutral_mesh.obj and vertex_indices.json from `ict_dir`.
/// Throws IoError when a file is missing or unreadable, InvalidInput when
/// its content does not have the ICT layout (too few vertices, no landmark
/// list, landmark indices outside the skin).
IctHead load_ict_head(const std::filesystem::path& ict_dir);

/// Same, from an already-loaded ICT-topology mesh (e.g. identity007.obj
/// deformed heads) in ICT cm units. Throws InvalidInput when the mesh has
/// fewer than 24,591 vertices or a landmark is not a skin vertex.
IctHead ict_head_from_mesh(const TriMesh& ict_topology_mesh_cm, std::vector<int> landmarks68);

/// Reads idx_to_landmark_verts from an ICT vertex_indices.json file.
/// Throws IoError / InvalidInput (naming the file).
std::vector<int> read_ict_landmarks68(const std::filesystem::path& vertex_indices_json);

/// Where a control-mesh vertex comes from: the ICT skin, a cap closing the
/// left or right eye opening (on the eyeball surface), or the closure of the
/// mouth opening (the lips meeting).
enum class VertexOrigin : std::uint8_t { Skin = 0, LeftEyeCap = 1, RightEyeCap = 2, MouthClosure = 3 };

}  // namespace headforge::generic
