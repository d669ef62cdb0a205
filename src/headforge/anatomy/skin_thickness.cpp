#include "headforge/anatomy/skin_thickness.h"

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <algorithm>
#include <chrono>
#include <string>

#include "headforge/core/errors.h"
#include "headforge/core/geometry.h"
#include "headforge/core/mesh_index.h"
#include "headforge/core/topology.h"

namespace headforge::anatomy {
namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double median_of(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(mid), v.end());
  return v[mid];
}

}  // namespace

Eigen::VectorXd harmonic_fill(const RowMatX3i& faces, const Eigen::VectorXd& values, const std::vector<bool>& known,
                              double fallback, std::vector<int>* unreached) {
  const int n = static_cast<int>(values.size());
  if (static_cast<int>(known.size()) != n) throw InvalidInput("harmonic_fill: known has the wrong size");
  const Topology topo = build_topology(faces, n);
  Eigen::VectorXd out = values;
  // Unknown components that touch no known vertex cannot be solved: find them.
  std::vector<int> component(n, -1);
  std::vector<char> component_anchored;
  std::vector<int> stack;
  for (int s = 0; s < n; ++s) {
    if (known[s] || component[s] >= 0) continue;
    const int c = static_cast<int>(component_anchored.size());
    component_anchored.push_back(0);
    stack.assign(1, s);
    component[s] = c;
    while (!stack.empty()) {
      const int v = stack.back();
      stack.pop_back();
      for (const int* p = topo.ring_begin(v); p != topo.ring_end(v); ++p) {
        if (known[*p]) {
          component_anchored[c] = 1;
        } else if (component[*p] < 0) {
          component[*p] = c;
          stack.push_back(*p);
        }
      }
    }
  }
  std::vector<int> unknown_index(n, -1);
  int m = 0;
  for (int v = 0; v < n; ++v) {
    if (known[v]) continue;
    if (!component_anchored[component[v]]) {
      out[v] = fallback;
      if (unreached) unreached->push_back(v);
      continue;
    }
    unknown_index[v] = m++;
  }
  if (m == 0) return out;
  std::vector<Eigen::Triplet<double>> triplets;
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(m);
  for (int v = 0; v < n; ++v) {
    const int i = unknown_index[v];
    if (i < 0) continue;
    double diagonal = 0;
    for (const int* p = topo.ring_begin(v); p != topo.ring_end(v); ++p) {
      diagonal += 1.0;
      if (known[*p])
        rhs[i] += values[*p];
      else
        triplets.emplace_back(i, unknown_index[*p], -1.0);
    }
    triplets.emplace_back(i, i, diagonal);
  }
  Eigen::SparseMatrix<double> L(m, m);
  L.setFromTriplets(triplets.begin(), triplets.end());
  // Symmetric positive definite: every unknown component touches a known vertex.
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(L);
  if (solver.info() != Eigen::Success) throw ProcessingError("harmonic interpolation: factorisation failed");
  const Eigen::VectorXd x = solver.solve(rhs);
  for (int v = 0; v < n; ++v)
    if (unknown_index[v] >= 0) out[v] = x[unknown_index[v]];
  return out;
}

SkinThicknessResult skin_thickness(const TriMesh& face, const TriMesh& exosurface,
                                   const std::vector<std::uint8_t>& interpolate, const SkinThicknessOptions& options) {
  if (face.num_vertices() == 0 || face.num_faces() == 0) throw InvalidInput("skin thickness: the face mesh is empty");
  if (exosurface.num_faces() == 0) throw InvalidInput("skin thickness: the exosurface has no triangles");
  const int n = face.num_vertices();
  if (!interpolate.empty() && static_cast<int>(interpolate.size()) != n)
    throw InvalidInput("skin thickness: the interpolation flags have " + std::to_string(interpolate.size()) +
                       " entries for " + std::to_string(n) + " vertices");
  if (!(options.max_thickness > 0)) throw InvalidInput("skin thickness: max_thickness must be positive");

  SkinThicknessResult result;
  result.normals = vertex_normals(face, NormalWeighting::Angle);
  const auto t0 = std::chrono::steady_clock::now();
  MeshIndexOptions index_options;  // rays only: no closest-point BVH
  index_options.lazy_closest_point = true;
  const MeshIndex index(exosurface.V, exosurface.F, index_options);
  RaySegment segment;
  segment.tnear = 0.0;
  segment.tfar = options.max_thickness;
  const RowMatX3d directions = -result.normals;
  const RayHits hits = index.first_hits(face.V, directions, segment, options.threads);
  result.cast_seconds = seconds_since(t0);

  result.thickness = Eigen::VectorXd::Zero(n);
  result.source.assign(n, ThicknessSource::Measured);
  std::vector<bool> known(n, false);
  std::vector<double> measured_values;
  for (int v = 0; v < n; ++v) {
    if (!interpolate.empty() && interpolate[v]) {
      result.source[v] = ThicknessSource::Flagged;
    } else if (hits.face[v] < 0 || result.normals.row(v).squaredNorm() == 0) {
      result.source[v] = ThicknessSource::Missed;
    } else if (!hits.front_facing[v]) {
      result.source[v] = ThicknessSource::BackFacing;
    } else {
      known[v] = true;
      result.thickness[v] = hits.t[v];  // directions are unit: t is the distance
      measured_values.push_back(hits.t[v]);
    }
  }
  const auto t1 = std::chrono::steady_clock::now();
  std::vector<int> unreached;
  result.thickness = harmonic_fill(face.F, result.thickness, known, median_of(measured_values), &unreached);
  result.unreached = static_cast<int>(unreached.size());
  result.unreached_vertices = std::move(unreached);
  result.interpolate_seconds = seconds_since(t1);

  for (ThicknessSource s : result.source) {
    switch (s) {
      case ThicknessSource::Measured: ++result.measured; break;
      case ThicknessSource::Flagged: ++result.flagged; break;
      case ThicknessSource::Missed: ++result.missed; break;
      case ThicknessSource::BackFacing: ++result.back_facing; break;
    }
  }
  std::vector<double> all(result.thickness.data(), result.thickness.data() + n);
  result.mean = result.thickness.mean();
  result.min = result.thickness.minCoeff();
  result.max = result.thickness.maxCoeff();
  result.median = median_of(std::move(all));
  return result;
}

}  // namespace headforge::anatomy
