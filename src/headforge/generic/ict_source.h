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
#include <Eigen/Geometry>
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

/// The skin of an ICT-topology mesh in the mesh's own units (ICT: cm, not
/// converted): vertices 0..11247 with the same indices, and the faces whose
/// corners are all skin vertices, in the mesh's face order (4 boundary loops:
/// 2 eyes, mouth, neck). Throws InvalidInput when the mesh has fewer than
/// 11,248 vertices.
TriMesh ict_skin(const TriMesh& ict_topology_mesh);

/// Reads an ICT-topology mesh (generic_neutral_mesh.obj, identityNNN.obj, …;
/// materials not read) and returns its skin as ict_skin does, in ICT units.
/// Throws IoError when the file cannot be read, InvalidInput as ict_skin
/// (naming the file).
TriMesh read_ict_skin(const std::filesystem::path& obj);

/// Reads idx_to_landmark_verts from an ICT vertex_indices.json file.
/// Throws IoError / InvalidInput (naming the file).
std::vector<int> read_ict_landmarks68(const std::filesystem::path& vertex_indices_json);

/// Where a control-mesh vertex comes from: the ICT skin, a cap closing the
/// left or right eye opening (on the eyeball surface), or the closure of the
/// mouth opening (the lips meeting).
enum class VertexOrigin : std::uint8_t { Skin = 0, LeftEyeCap = 1, RightEyeCap = 2, MouthClosure = 3 };

/// ICT identity shapes identity000.obj … identity019.obj.
inline constexpr int kIctIdentityCount = 20;

/// How random_ict_head draws a person and places it.
struct RandomIctHeadOptions {
  /// Identity weights w_k ~ N(0, weight_sigma²), clipped to
  /// [−weight_clip, weight_clip] (the ICT identity shapes are one standard
  /// deviation of their principal components, so N(0, 1) is a plausible
  /// person; clipping at 2.5σ keeps out caricatures).
  double weight_sigma = 1.0;
  double weight_clip = 2.5;
  /// Number of identity shapes mixed (the first `identities`, ≤ 20).
  int identities = kIctIdentityCount;
  /// Placement: a yaw (rotation about +Y) uniform in ±max_yaw_deg, then a
  /// translation uniform in the cube ±max_translation_mm per axis.
  double max_yaw_deg = 180.0;
  double max_translation_mm = 500.0;
  unsigned seed = 1;
};

/// A person built from the ICT identity shapes, in millimetres, placed by
/// `placement` (ICT frame → placed frame: p' = placement · p).
struct RandomIctHead {
  IctHead head;           ///< skin and eyeballs already placed; ICT vertex numbering as in IctHead
  Eigen::Isometry3d placement = Eigen::Isometry3d::Identity();
  std::vector<double> weights;  ///< w_k of identity k
  double yaw_deg = 0.0;
};

/// neutral + Σ_k w_k (identity_k − neutral) from the files in `ict_dir`
/// (generic_neutral_mesh.obj, identityNNN.obj, vertex_indices.json), with
/// the given weights (missing weights count as 0), in millimetres, ICT axes,
/// not placed. Throws IoError / InvalidInput (naming the file) when a file is
/// missing or has another topology.
IctHead ict_identity_mix(const std::filesystem::path& ict_dir, const std::vector<double>& weights);

/// A random person (weights drawn as documented in RandomIctHeadOptions from
/// options.seed) placed at a random yaw and position; deterministic for a
/// seed. Errors as ict_identity_mix.
RandomIctHead random_ict_head(const std::filesystem::path& ict_dir, const RandomIctHeadOptions& options = {});

/// Applies a rigid placement to both parts of an ICT head.
void place_ict_head(IctHead& head, const Eigen::Isometry3d& placement);

/// Skin and eyeballs as one mesh, the surface a scanner sees: vertices
/// 0..11247 are the skin (ICT numbering), then the eyeballs (vertex
/// 11248 + i is eyeball vertex i, i.e. ICT vertex 21451 + i); faces: the skin
/// faces first (same order as head.skin.F), then the eyeball faces.
TriMesh ict_scan_surface(const IctHead& head);

}  // namespace headforge::generic
