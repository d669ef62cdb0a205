#include "headforge/anatomy/soft_tissue.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "headforge/core/errors.h"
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
  std::vector<int> inverted = r.inverted_before_list;
  // Phase 1 smooths directions only (keeps the measured thickness); if
  // elements are still inverted after half the rounds, phase 2 smooths the
  // thickness as well.
  const int direction_rounds = std::max(1, options.max_iterations / 2);
  for (int it = 0; it < options.max_iterations && !inverted.empty(); ++it) {
    std::vector<char> active(n, 0);
    for (int w : inverted)
      for (int k = 0; k < 3; ++k) active[face.F(w, k)] = 1;
    for (int ring = 0; ring < options.rings; ++ring) {
      std::vector<char> grown = active;
      for (int v = 0; v < n; ++v)
        if (active[v])
          for (const int* p = topo.ring_begin(v); p != topo.ring_end(v); ++p) grown[*p] = 1;
      active.swap(grown);
    }
    const RowMatX3d d0 = r.directions;
    const Eigen::VectorXd t0 = r.thickness;
    const bool smooth_thickness = it >= direction_rounds;
    for (int v = 0; v < n; ++v) {
      if (!active[v] || topo.valence(v) == 0) continue;
      Eigen::Vector3d mean_d = Eigen::Vector3d::Zero();
      double mean_t = 0;
      for (const int* p = topo.ring_begin(v); p != topo.ring_end(v); ++p) {
        mean_d += d0.row(*p).transpose();
        mean_t += t0[*p];
      }
      mean_t /= topo.valence(v);
      Eigen::Vector3d d = (1 - options.step) * d0.row(v).transpose() + options.step * mean_d.normalized();
      if (d.squaredNorm() > 0) r.directions.row(v) = d.normalized().transpose();
      if (smooth_thickness) r.thickness[v] = (1 - options.step) * t0[v] + options.step * mean_t;
      changed[v] = 1;
    }
    r.prisms = make_prisms(face, r.thickness, r.directions);
    inverted = inverted_prisms(r.prisms);
    r.iterations = it + 1;
  }
  r.inverted_after = static_cast<int>(inverted.size());
  for (int v = 0; v < n; ++v) {
    if (!changed[v]) continue;
    ++r.vertices_changed;
    r.max_thickness_change = std::max(r.max_thickness_change, std::abs(r.thickness[v] - thickness[v]));
    const double c = std::clamp(r.directions.row(v).dot(outward_directions.row(v).normalized()), -1.0, 1.0);
    r.max_direction_change_degrees = std::max(r.max_direction_change_degrees, std::acos(c) * 180.0 / M_PI);
  }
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
