#pragma once
// The annotations of the generic head: everything the fitting, texturing,
// anatomy and animation stages need to know about the generic control mesh
// besides its geometry. Plain data, one versioned JSON file
// (assets/generic_head/annotations.json; schema in docs/generic_annotations.md):
//
//   "schema": "headforge.generic_head.annotations", "version": 1
//
// Every surface point is (triangle, barycentric) on the control mesh: point =
// b0 V(F(f,0)) + b1 V(F(f,1)) + b2 V(F(f,2)) (the convention of core/mesh_index.h),
// so it follows the mesh when a fitting moves the vertices. Units are those of
// the control mesh (millimetres); axes +Y up, +Z the face direction, +X the
// subject's left.
//
// Errors: the loaders throw IoError when the file cannot be read and
// InvalidInput, naming the file and the offending key or index, when the
// content breaks the schema (see validate functions below).
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "headforge/core/mesh.h"

namespace headforge::generic {

inline constexpr const char* kAnnotationsSchema = "headforge.generic_head.annotations";
inline constexpr int kAnnotationsVersion = 1;

/// Which side of the midline plane x = 0 a feature lies on (the subject's
/// left is +X).
enum class Side : std::uint8_t { Midline = 0, Left = 1, Right = 2 };
const char* side_name(Side side);

/// A point on the control mesh.
struct SurfacePoint {
  int face = -1;
  Eigen::Vector3d bary = Eigen::Vector3d::Zero();  ///< weights of F(face,0..2), sum 1, each ≥ 0
};

/// A named point on the control mesh.
struct Landmark {
  std::string name;
  /// Feature ID by the rule of Ip and Yin's feature mesh (seed 001): midline
  /// IDs 1..99, left side 101..199, right side 201..299 with ID(right) =
  /// ID(left partner) + 100.
  int id = 0;
  Side side = Side::Midline;
  /// Name of the mirror partner (its own name on the midline).
  std::string mirror;
  SurfacePoint point;
  /// The ICT Face Model skin vertex this landmark was taken from (-1: none).
  int ict_vertex = -1;
  /// The control-mesh vertex nearest to the point (the feature-mesh vertex
  /// carrying `id`).
  int vertex = -1;
  /// Position on the undeformed control mesh (redundant with `point`; kept
  /// for people reading the file and checked against the mesh on load).
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
};

/// An ordered list of landmark names (e.g. the 68 Multi-PIE points in their
/// standard order, or the landmarks used to blend one feature box).
struct LandmarkSet {
  std::string name;
  std::vector<std::string> landmarks;
};

/// An oriented box: points c + axes.col(k) * t_k with |t_k| ≤ half_extent(k).
struct FeatureBox {
  std::string name;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();  ///< orthonormal columns
  Eigen::Vector3d half_extent = Eigen::Vector3d::Zero();
  /// Landmarks of the boxed feature (their displacements blend the local
  /// alignment into the rest of the mesh, seed 000 §4.2).
  std::vector<std::string> landmarks;

  bool contains(const Eigen::Vector3d& p, double tolerance = 0.0) const;
};

/// An edge whose length the global fitting keeps short (seed 000 §4.3,
/// E_binding). Virtual edges join vertices that are not adjacent in the mesh
/// (corresponding upper- and lower-lip vertices).
struct BindingEdge {
  int a = -1, b = -1;
  bool is_virtual = false;
  std::string group;  ///< where it lies, e.g. "behind_ear_left", "lips"
};

/// A clipping plane: the kept half-space is (p − point) · normal ≥ 0.
struct ClipPlane {
  std::string name;
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitY();  ///< unit length
  bool keeps(const Eigen::Vector3d& p) const { return (p - point).dot(normal) >= 0.0; }
};

/// A named set of control-mesh vertices (sorted, unique).
struct Region {
  std::string name;
  std::vector<int> vertices;
};

/// Everything annotated on one control mesh.
struct Annotations {
  int num_vertices = 0;  ///< of the control mesh the annotations belong to
  int num_faces = 0;
  std::string units = "mm";
  std::vector<Landmark> landmarks;
  std::vector<LandmarkSet> landmark_sets;
  std::vector<FeatureBox> feature_boxes;
  std::vector<BindingEdge> binding_edges;
  /// Vertices held at their generic positions by E_constraint (the inner
  /// lips, seed 000 Fig. 4 right), sorted.
  std::vector<int> constrained_vertices;
  /// Mirror map about x = 0: mirror[mirror[i]] = i; midline vertices map to
  /// themselves.
  std::vector<int> mirror;
  std::vector<Region> regions;
  /// A connected vertex path over the back of the head along the midline,
  /// from the top of the head to the neck boundary (the cut of a cylindrical
  /// or planar unfolding).
  std::vector<int> texture_seam;
  std::vector<ClipPlane> clip_planes;
  /// The ICT skin vertex count the per-vertex correspondence is computed for
  /// (the correspondence itself is computed on request, see
  /// generic/generic_head.h, so the file stays small).
  int ict_skin_vertices = 0;

  /// Lookups by name; nullptr when absent.
  const Landmark* find_landmark(const std::string& name) const;
  const LandmarkSet* find_landmark_set(const std::string& name) const;
  const FeatureBox* find_box(const std::string& name) const;
  const Region* find_region(const std::string& name) const;
  const ClipPlane* find_clip_plane(const std::string& name) const;
};

/// Position of a surface point on a mesh (throws InvalidInput when the face
/// is out of range).
Eigen::Vector3d surface_position(const TriMesh& mesh, const SurfacePoint& p);

/// The mirror image of a surface point: the same barycentrics on the mirror
/// triangle {mirror[F(f,k)]}, reordered to that triangle's corner order.
/// Throws InvalidInput when the mirror triangle is not a face of the mesh.
/// `face_lookup` is the helper below (built once per mesh).
class FaceLookup {
 public:
  explicit FaceLookup(const RowMatX3i& F);
  /// The face with exactly these three corners (any order), or -1.
  int find(int a, int b, int c) const;

 private:
  std::vector<std::pair<std::array<int, 3>, int>> sorted_;
};
SurfacePoint mirror_surface_point(const RowMatX3i& F, const std::vector<int>& mirror, const FaceLookup& faces,
                                  const SurfacePoint& p);

/// Schema checks that need no mesh (indices against the recorded counts,
/// barycentrics, mirror involution, names, IDs by the 1xx/2xx rule, seam,
/// planes, boxes). Throws InvalidInput "<source>: <key>: <problem>".
void validate_annotations(const Annotations& a, const std::string& source);

/// The checks above plus those against the control mesh itself: counts match,
/// the mirror map reflects positions about x = 0 (within `tolerance` relative
/// to the bounding-box diagonal), mesh binding edges and seam steps are mesh
/// edges, virtual binding edges are not, the seam ends on the boundary, and
/// every stored landmark position matches its (face, bary) on the mesh.
void validate_annotations(const Annotations& a, const TriMesh& control, const std::string& source,
                          double tolerance = 1e-6);

/// JSON text of the annotations (schema above), ready to write.
std::string annotations_to_json(const Annotations& a);
/// Parses and validates (without mesh) JSON text; `source` names it in errors.
Annotations parse_annotations(const std::string& text, const std::string& source);

/// Reads and validates an annotations file (IoError / InvalidInput).
Annotations load_annotations(const std::filesystem::path& path);
/// Validates, then writes atomically (IoError on failure).
void save_annotations(const Annotations& a, const std::filesystem::path& path);

}  // namespace headforge::generic
