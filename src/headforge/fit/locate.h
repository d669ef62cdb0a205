#pragma once
// Reading points defined once on the generic control mesh off a fitted
// head: a point given as (triangle, barycentric) on the control mesh is
// followed through the 1-to-4 splits of every subdivision level
// (subdiv/butterfly.h: child 4f + k is the corner triangle at F(f,k) with
// corners (F(f,k), m_k, m_{k+2}), child 4f + 3 the middle (m_0, m_1, m_2),
// m_k the new vertex on the edge F(f,k)–F(f,k+1)) and evaluated with the
// same barycentrics on the displaced level.
//
// On the (undisplaced) subdivided level the barycentric map is the one that
// keeps the point's position on the flat control triangle, so a point at a
// control vertex stays that vertex (the scheme interpolates), a point on a
// control edge stays on the child edges, and the map is exact for affine
// data; on a displaced level the point moves with its face.
#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

#include "headforge/core/mesh.h"
#include "headforge/generic/annotations.h"
#include "headforge/generic/ict_source.h"
#include "headforge/subdiv/hierarchy.h"

namespace headforge::fit {

/// A named point on the control mesh.
struct GenericPoint {
  std::string name;
  int face = -1;
  Eigen::Vector3d bary = Eigen::Vector3d::Zero();
};

/// A point followed to a level.
struct LocatedPoint {
  std::string name;
  int face = -1;                                        ///< control face given
  Eigen::Vector3d bary = Eigen::Vector3d::Zero();       ///< control barycentrics given
  int level_face = -1;                                  ///< face on the level
  Eigen::Vector3d level_bary = Eigen::Vector3d::Zero(); ///< barycentrics on that face
  Eigen::Vector3d position = Eigen::Vector3d::Zero();   ///< on the displaced level
};

/// The face of level `levels` holding control point (face, bary) and its
/// barycentrics there (negative barycentrics are clamped to 0 and the rest
/// renormalised first).
std::pair<int, Eigen::Vector3d> descend_to_level(int face, const Eigen::Vector3d& bary, int levels);

/// The inverse: the control face and barycentrics of a point given on a
/// face of level `levels` (the piecewise-linear map between the control
/// triangles and their 4^levels children that descend_to_level follows).
std::pair<int, Eigen::Vector3d> ascend_to_control(int level_face, const Eigen::Vector3d& level_bary, int levels);

/// The points on level `level` (0..L; −1: the finest) of a hierarchy.
/// Throws InvalidInput for a level out of range or a face that is not a
/// control face.
std::vector<LocatedPoint> locate(const subdiv::Hierarchy& h, const std::vector<GenericPoint>& points, int level = -1);

/// The points on a mesh that has the control topology (a fit without
/// levels): plain barycentric evaluation.
std::vector<LocatedPoint> locate_on_control(const TriMesh& control, const std::vector<GenericPoint>& points);

/// Every landmark of the annotations, by name.
std::vector<GenericPoint> landmark_points(const generic::Annotations& annotations);

/// The ICT correspondence of the control mesh (generic/annotate.h): for
/// every ICT skin vertex i the closest point of the control mesh to the ICT
/// neutral's vertex i, named "ict<i>".
std::vector<GenericPoint> ict_points(const TriMesh& control, const generic::IctHead& ict_neutral);

/// The same read off the control mesh's own displaced hierarchy on the ICT
/// neutral skin (`levels` levels, details from the skin's triangles as a
/// fit's; the control vertices not displaced, as in a fit of a point
/// cloud): for every ICT vertex the closest point of the finest level,
/// carried back to the control mesh. Where the flat control triangles lie
/// off the skin, the closest point on them and the point the hierarchy
/// puts on the skin differ along the surface; this one is where a fit's
/// finest level, read with locate(), puts the vertex on the neutral.
std::vector<GenericPoint> ict_points_on_level(const TriMesh& control, const generic::IctHead& ict_neutral, int levels);

/// Reads points JSON: {"points": [{"name": "…", "face": f, "bary": [b0, b1,
/// b2]}, …]} ("name" optional). Throws IoError / InvalidInput naming the file.
std::vector<GenericPoint> read_generic_points(const std::filesystem::path& path);
/// Parses the same from text; `source` names it in errors.
std::vector<GenericPoint> parse_generic_points(const std::string& text, const std::string& source);
/// The JSON form read above (with located results when given).
std::string generic_points_to_json(const std::vector<GenericPoint>& points);
std::string located_points_to_json(const std::vector<LocatedPoint>& points, int level);

}  // namespace headforge::fit
