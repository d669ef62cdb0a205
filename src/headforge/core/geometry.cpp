#include "headforge/core/geometry.h"

#include <algorithm>
#include <cmath>

#include "headforge/core/errors.h"
#include "headforge/core/topology.h"

namespace headforge {

namespace {
Eigen::Vector3d corner(const TriMesh& m, int f, int k) { return m.V.row(m.F(f, k)).transpose(); }
}  // namespace

RowMatX3d face_normals(const TriMesh& mesh) {
  RowMatX3d n(mesh.num_faces(), 3);
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const Eigen::Vector3d c = (corner(mesh, f, 1) - corner(mesh, f, 0)).cross(corner(mesh, f, 2) - corner(mesh, f, 0));
    const double len = c.norm();
    n.row(f) = len > 0 ? Eigen::RowVector3d(c.transpose() / len) : Eigen::RowVector3d::Zero();
  }
  return n;
}

Eigen::VectorXd face_areas(const TriMesh& mesh) {
  Eigen::VectorXd a(mesh.num_faces());
  for (int f = 0; f < mesh.num_faces(); ++f)
    a[f] = 0.5 * (corner(mesh, f, 1) - corner(mesh, f, 0)).cross(corner(mesh, f, 2) - corner(mesh, f, 0)).norm();
  return a;
}

double surface_area(const TriMesh& mesh) { return face_areas(mesh).sum(); }

RowMatX3d vertex_normals(const TriMesh& mesh, NormalWeighting weighting) {
  RowMatX3d n = RowMatX3d::Zero(mesh.num_vertices(), 3);
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const Eigen::Vector3d p[3] = {corner(mesh, f, 0), corner(mesh, f, 1), corner(mesh, f, 2)};
    const Eigen::Vector3d c = (p[1] - p[0]).cross(p[2] - p[0]);
    const double len = c.norm();
    if (len == 0) continue;
    const Eigen::Vector3d unit = c / len;
    for (int k = 0; k < 3; ++k) {
      double w = 1.0;
      if (weighting == NormalWeighting::Area) {
        w = len;
      } else if (weighting == NormalWeighting::Angle) {
        const Eigen::Vector3d e1 = p[(k + 1) % 3] - p[k];
        const Eigen::Vector3d e2 = p[(k + 2) % 3] - p[k];
        w = std::atan2(e1.cross(e2).norm(), e1.dot(e2));
      }
      n.row(mesh.F(f, k)) += w * unit.transpose();
    }
  }
  for (int i = 0; i < n.rows(); ++i) {
    const double len = n.row(i).norm();
    if (len > 0) n.row(i) /= len;
  }
  return n;
}


NormalTurning normal_turning(const TriMesh& mesh, const std::vector<char>& face_mask) {
  if (!face_mask.empty() && face_mask.size() != static_cast<size_t>(mesh.num_faces()))
    throw InvalidInput("normal_turning: the face mask has " + std::to_string(face_mask.size()) + " entries for " +
                       std::to_string(mesh.num_faces()) + " faces");
  const Topology topo = build_topology(mesh);
  const RowMatX3d n = face_normals(mesh);
  auto counted = [&](int f) { return face_mask.empty() || face_mask[static_cast<size_t>(f)] != 0; };
  std::vector<double> angles;
  NormalTurning t;
  for (size_t e = 0; e < topo.edges.size(); ++e) {
    if (topo.edge_face_count[e] != 2) continue;
    const int f0 = topo.edge_faces[e][0], f1 = topo.edge_faces[e][1];
    if (!counted(f0) || !counted(f1) || n.row(f0).squaredNorm() == 0.0 || n.row(f1).squaredNorm() == 0.0) continue;
    const double c = std::clamp(n.row(f0).dot(n.row(f1)), -1.0, 1.0);
    angles.push_back(std::acos(c) * 180.0 / M_PI);
    t.folded += c < 0.0;
  }
  t.edges = static_cast<int>(angles.size());
  if (angles.empty()) return t;
  double sum = 0.0;
  for (double a : angles) sum += a;
  t.mean_degrees = sum / static_cast<double>(angles.size());
  const size_t k = static_cast<size_t>(0.95 * static_cast<double>(angles.size() - 1));
  std::nth_element(angles.begin(), angles.begin() + static_cast<std::ptrdiff_t>(k), angles.end());
  t.p95_degrees = angles[k];
  return t;
}

}  // namespace headforge
