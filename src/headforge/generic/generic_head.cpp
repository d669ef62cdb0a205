#include "headforge/generic/generic_head.h"

#include <cstdlib>

#include "headforge/core/errors.h"
#include "headforge/io/file_util.h"
#include "headforge/io/mesh_io.h"
#include "headforge/core/build_paths.h"

namespace headforge::generic {

std::filesystem::path default_generic_head_dir() {
  if (const char* env = std::getenv("HEADFORGE_GENERIC_DIR"); env && *env) return std::filesystem::path(env);
  return core::source_dir() / "assets" / "generic_head";
}

GenericHead load_generic_head(const std::filesystem::path& dir) {
  GenericHead head;
  head.dir = dir;
  const std::filesystem::path mesh_path = dir / kControlMeshFile, ann_path = dir / kAnnotationsFile;
  if (!std::filesystem::is_directory(dir))
    throw IoError(io::display_name(dir) + ": generic head folder not found (set HEADFORGE_GENERIC_DIR or --generic)");
  head.control = io::read_mesh(mesh_path);
  if (head.control.num_faces() == 0) throw InvalidInput(io::display_name(mesh_path) + " has no triangles");
  validate_mesh(head.control, io::display_name(mesh_path));
  head.annotations = load_annotations(ann_path);
  validate_annotations(head.annotations, head.control,
                       io::display_name(ann_path) + " (for " + io::display_name(mesh_path) + ")");
  return head;
}

Eigen::Vector3d landmark_position(const TriMesh& mesh, const Annotations& annotations, const std::string& name) {
  const Landmark* l = annotations.find_landmark(name);
  if (!l) throw InvalidInput("unknown generic-head landmark '" + name + "'");
  if (mesh.num_faces() != annotations.num_faces || mesh.num_vertices() != annotations.num_vertices)
    throw InvalidInput("landmark '" + name + "' asked of a mesh whose topology is not the generic head's");
  return surface_position(mesh, l->point);
}

Eigen::Vector3d landmark_position(const GenericHead& head, const std::string& name) {
  return landmark_position(head.control, head.annotations, name);
}

RowMatX3d landmark_positions(const TriMesh& mesh, const Annotations& annotations,
                             const std::vector<std::string>& names) {
  RowMatX3d P(names.size(), 3);
  for (size_t i = 0; i < names.size(); ++i) P.row(i) = landmark_position(mesh, annotations, names[i]).transpose();
  return P;
}

const std::vector<int>& region_vertices(const Annotations& annotations, const std::string& name) {
  const Region* r = annotations.find_region(name);
  if (!r) throw InvalidInput("unknown generic-head region '" + name + "'");
  return r->vertices;
}

}  // namespace headforge::generic
