#include "headforge/anatomy/soft_tissue.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "headforge/core/errors.h"
#include "headforge/core/geometry.h"
#include "headforge/core/topology.h"
#include "headforge/io/vtu.h"

namespace headforge::anatomy {

PrismMesh make_prisms(const TriMesh& face, const Eigen::VectorXd& thickness, const RowMatX3d& outward_directions) {
  const int n = face.num_vertices();
  if (thickness.size() != n || outward_directions.rows() != n)
    throw InvalidInput("prisms: " + std::to_string(n) + " vertices but " + std::to_string(thickness.size()) +
                       " thickness values and " + std::to_string(outward_directions.rows()) + " directions");
  PrismMesh p;
  p.outer = face.V;
  p.F = face.F;
  p.inner = face.V - (outward_directions.array().colwise() * thickness.array()).matrix();
  return p;
}

double prism_min_jacobian(const PrismMesh& prisms, int w) {
  Eigen::Vector3d o[3], i[3], e[3];
  for (int k = 0; k < 3; ++k) {
    o[k] = prisms.outer.row(prisms.F(w, k)).transpose();
    i[k] = prisms.inner.row(prisms.F(w, k)).transpose();
    e[k] = o[k] - i[k];
  }
  double best = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 3; ++k) {
    const int a = (k + 1) % 3, b = (k + 2) % 3;
    best = std::min(best, (o[a] - o[k]).cross(o[b] - o[k]).dot(e[k]));
    best = std::min(best, (i[a] - i[k]).cross(i[b] - i[k]).dot(e[k]));
  }
  return best;
}

std::vector<int> inverted_prisms(const PrismMesh& prisms) {
  std::vector<int> out;
  for (int w = 0; w < prisms.num_prisms(); ++w)
    if (!(prism_min_jacobian(prisms, w) > 0)) out.push_back(w);
  return out;
}

PrismRepairResult build_prisms(const TriMesh& face, const Eigen::VectorXd& thickness,
                               const RowMatX3d& outward_directions, const PrismRepairOptions& options) {
  PrismRepairResult r;
  r.thickness = thickness;
  r.directions = outward_directions;
  r.prisms = make_prisms(face, r.thickness, r.directions);
  r.inverted_before_list = inverted_prisms(r.prisms);
  r.inverted_before = static_cast<int>(r.inverted_before_list.size());
  if (r.inverted_before == 0) return r;

  const int n = face.num_vertices();
  const Topology topo = build_topology(face);
  std::vector<char> changed(n, 0);
  const RowMatX3d fn = face_normals(face);
  // Directions behind one of their own triangles invert that wedge whatever
  // the thickness: turn them to the outer side of their fan first.
  for (int v = 0; v < n; ++v) {
    bool behind = false;
    for (int i = topo.vertex_face_offsets[v]; i < topo.vertex_face_offsets[v + 1]; ++i)
      if (fn.row(topo.vertex_faces[i]).dot(r.directions.row(v)) <= 0) behind = true;
    if (!behind) continue;
    Eigen::Vector3d d;
    if (fan_direction(fn, topo.vertex_face_offsets, topo.vertex_faces, v, d)) {
      r.directions.row(v) = d.transpose();
      changed[v] = 1;
      ++r.directions_turned;
    }
  }
  r.prisms = make_prisms(face, r.thickness, r.directions);
  std::vector<int> inverted = inverted_prisms(r.prisms);
  r.inverted_after_turning = static_cast<int>(inverted.size());
  // Laplacian smoothing of the inner surface around the inverted wedges
  // untangles its folds; the direction and thickness of a vertex follow from
  // its inner corner (d = (o − i)/|o − i|, t = |o − i|). The smoothed
  // neighbourhood grows by one ring every `grow_every` rounds while wedges
  // stay inverted.
  constexpr int grow_every = 20;
  for (int it = 0; it < options.max_iterations && !inverted.empty(); ++it) {
    std::vector<char> active(n, 0);
    for (int w : inverted)
      for (int k = 0; k < 3; ++k) active[face.F(w, k)] = 1;
    const int rings = options.rings + it / grow_every;
    grow_by_rings(topo, active, rings);
    const RowMatX3d inner0 = r.prisms.inner;
    for (int v = 0; v < n; ++v) {
      if (!active[v] || topo.valence(v) == 0) continue;
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      for (const int* p = topo.ring_begin(v); p != topo.ring_end(v); ++p) mean += inner0.row(*p).transpose();
      mean /= topo.valence(v);
      const Eigen::Vector3d inner = (1 - options.step) * inner0.row(v).transpose() + options.step * mean;
      const Eigen::Vector3d offset = face.V.row(v).transpose() - inner;
      const double t = offset.norm();
      if (!(t > 0)) continue;
      r.directions.row(v) = (offset / t).transpose();
      r.thickness[v] = t;
      changed[v] = 1;
    }
    r.prisms = make_prisms(face, r.thickness, r.directions);
    inverted = inverted_prisms(r.prisms);
    r.iterations = it + 1;
  }
  r.inverted_after_smoothing = static_cast<int>(inverted.size());

  // Last resort at the corners of the wedges still inverted. A corner's
  // outer Jacobian is positive when its direction lies on the outer side of
  // the corner's triangles, which the mean of their unit normals does on any
  // fan that is not folded onto itself; a thin wedge then has inner
  // Jacobians close to the outer ones.
  if (!inverted.empty()) {
    for (int f = 0; f < face.num_faces(); ++f)
      if (!(fn.row(f).squaredNorm() > 0)) ++r.degenerate_outer;
    std::vector<char> shrunk(n, 0);
    for (int round = 0; round < options.max_shrink_rounds && !inverted.empty(); ++round) {
      std::vector<char> active(n, 0);
      for (int w : inverted)
        for (int k = 0; k < 3; ++k) active[face.F(w, k)] = 1;
      for (int v = 0; v < n; ++v) {
        if (!active[v]) continue;
        Eigen::Vector3d d;
        if (fan_direction(fn, topo.vertex_face_offsets, topo.vertex_faces, v, d)) r.directions.row(v) = d.transpose();
        r.thickness[v] *= options.shrink;
        changed[v] = 1;
        shrunk[v] = 1;
      }
      r.prisms = make_prisms(face, r.thickness, r.directions);
      inverted = inverted_prisms(r.prisms);
      r.shrink_rounds = round + 1;
    }
    for (char c : shrunk) r.vertices_shrunk += c ? 1 : 0;
  }
  r.inverted_after = static_cast<int>(inverted.size());
  r.min_thickness = n ? r.thickness.minCoeff() : 0.0;
  for (int v = 0; v < n; ++v) r.thinned_below_tenth += r.thickness[v] < 0.1 * thickness[v] ? 1 : 0;
  double change_sum = 0;
  for (int v = 0; v < n; ++v) {
    if (!changed[v]) continue;
    ++r.vertices_changed;
    change_sum += std::abs(r.thickness[v] - thickness[v]);
    r.max_thickness_change = std::max(r.max_thickness_change, std::abs(r.thickness[v] - thickness[v]));
    const double c = std::clamp(r.directions.row(v).dot(outward_directions.row(v).normalized()), -1.0, 1.0);
    r.max_direction_change_degrees = std::max(r.max_direction_change_degrees, std::acos(c) * 180.0 / M_PI);
  }
  if (r.vertices_changed) r.mean_thickness_change = change_sum / r.vertices_changed;
  return r;
}

io::VtuGrid prism_grid(const PrismMesh& prisms, const Eigen::VectorXd& thickness) {
  const Eigen::Index n = prisms.outer.rows();
  if (prisms.inner.rows() != n || thickness.size() != n)
    throw InvalidInput("prism grid: outer, inner and thickness sizes differ");
  io::VtuGrid grid;
  grid.cell_type = io::VtkCellType::Wedge;
  grid.points.resize(2 * n, 3);
  grid.points.topRows(n) = prisms.outer;
  grid.points.bottomRows(n) = prisms.inner;
  grid.cells.resize(prisms.num_prisms(), 6);
  for (int w = 0; w < prisms.num_prisms(); ++w)
    for (int k = 0; k < 3; ++k) {
      grid.cells(w, k) = prisms.F(w, k);
      grid.cells(w, 3 + k) = static_cast<int>(n) + prisms.F(w, k);
    }
  Eigen::VectorXd t(2 * n);
  t << thickness, thickness;
  grid.point_scalars.emplace_back("thickness", t);
  Eigen::VectorXd jac(prisms.num_prisms());
  for (int w = 0; w < prisms.num_prisms(); ++w) jac[w] = prism_min_jacobian(prisms, w);
  grid.cell_scalars.emplace_back("min_corner_jacobian", jac);
  return grid;
}

}  // namespace headforge::anatomy
