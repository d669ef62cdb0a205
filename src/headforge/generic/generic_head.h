#pragma once
// The generic head as the pipeline uses it: the control mesh
// (control_mesh.ply) and its annotations (annotations.json) from one folder,
// by default the repository's assets/generic_head.
//
// Errors: IoError when a file cannot be read; InvalidInput when a file is
// malformed or the annotations do not belong to the mesh (naming the file).
#include <filesystem>
#include <string>
#include <vector>

#include "headforge/core/mesh.h"
#include "headforge/generic/annotations.h"

namespace headforge::generic {

inline constexpr const char* kControlMeshFile = "control_mesh.ply";
inline constexpr const char* kAnnotationsFile = "annotations.json";

struct GenericHead {
  TriMesh control;          ///< millimetres, +Y up, +Z face direction, +X subject's left
  Annotations annotations;  ///< validated against `control`
  std::filesystem::path dir;
};

/// $HEADFORGE_GENERIC_DIR when set, otherwise the assets/generic_head folder
/// of the source tree this library was built from.
std::filesystem::path default_generic_head_dir();

/// Reads control_mesh.ply and annotations.json from `dir` and validates the
/// annotations against the mesh (generic/annotations.h).
GenericHead load_generic_head(const std::filesystem::path& dir = default_generic_head_dir());

/// Position of a named landmark on `mesh`, a mesh with the control mesh's
/// topology (the generic mesh itself or a fitted copy). Throws InvalidInput
/// for an unknown name or a mesh of another topology.
Eigen::Vector3d landmark_position(const TriMesh& mesh, const Annotations& annotations, const std::string& name);
Eigen::Vector3d landmark_position(const GenericHead& head, const std::string& name);

/// Positions (#names×3) of several landmarks, e.g. a landmark set.
RowMatX3d landmark_positions(const TriMesh& mesh, const Annotations& annotations,
                             const std::vector<std::string>& names);

/// A named region's vertices (throws InvalidInput when absent).
const std::vector<int>& region_vertices(const Annotations& annotations, const std::string& name);

}  // namespace headforge::generic
