#include "headforge/anatomy/ct_face_fit.h"

#include <chrono>
#include <string>

#include "headforge/core/errors.h"
#include "headforge/core/geometry.h"
#include "headforge/core/mesh_index.h"
#include "headforge/core/topology.h"
#include "headforge/subdiv/hierarchy.h"

namespace headforge::anatomy {

std::vector<std::uint8_t> refine_vertex_flags(const std::vector<TriMesh>& meshes,
                                              const std::vector<std::uint8_t>& coarse_flags) {
  if (meshes.empty()) throw InvalidInput("refine_vertex_flags: no meshes");
  if (static_cast<int>(coarse_flags.size()) != meshes[0].num_vertices())
    throw InvalidInput("refine_vertex_flags: " + std::to_string(coarse_flags.size()) + " flags for " +
                       std::to_string(meshes[0].num_vertices()) + " vertices");
  std::vector<std::uint8_t> flags = coarse_flags;
  for (size_t i = 1; i < meshes.size(); ++i) {
    const int old_n = static_cast<int>(flags.size());
    const int n = meshes[i].num_vertices();
    if (n < old_n) throw InvalidInput("refine_vertex_flags: a finer level has fewer vertices");
    const Topology topo = build_topology(meshes[i]);
    flags.resize(static_cast<size_t>(n), 0);
    for (int v = old_n; v < n; ++v) {
      // The neighbours kept from the coarser level are the two ends of the
      // edge this vertex was inserted on.
      int ends = 0, flagged = 0;
      for (const int* p = topo.ring_begin(v); p != topo.ring_end(v); ++p)
        if (*p < old_n) {
          ++ends;
          if (flags[*p]) ++flagged;
        }
      flags[v] = (ends == 2 && flagged == 2) ? 1 : 0;
    }
  }
  return flags;
}

double value_at(const TriMesh& mesh, const Eigen::VectorXd& values, const FaceLandmark& landmark) {
  if (landmark.face < 0 || landmark.face >= mesh.num_faces())
    throw InvalidInput("landmark " + landmark.name + " lies on no face of the mesh");
  double s = 0;
  for (int k = 0; k < 3; ++k) s += landmark.bary[k] * values[mesh.F(landmark.face, k)];
  return s;
}

align::RegistrationResult register_to_fitted_face(const TriMesh& g, const CtFaceFitResult& fit) {
  if (g.num_vertices() != fit.face.num_vertices() || g.num_faces() != fit.face.num_faces() || g.F != fit.face.F)
    throw InvalidInput("the given face mesh (" + std::to_string(g.num_vertices()) + " vertices, " +
                       std::to_string(g.num_faces()) + " triangles) is not in the generic head's topology at level " +
                       std::to_string(fit.level) + " (" + std::to_string(fit.face.num_vertices()) +
                       " vertices, " + std::to_string(fit.face.num_faces()) + " triangles)");
  // Landmarks that project to the same face-mesh point (e.g. inner and
  // outer lip points on closed lips) count once.
  const auto& lms = fit.landmarks;
  std::vector<Eigen::Vector3d> mv, fx;
  const double tol = 1e-6 * std::max(1.0, bounding_box(g.V).diagonal());
  for (const FaceLandmark& lm : lms) {
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k) p += lm.bary[k] * g.V.row(g.F(lm.face, k)).transpose();
    bool duplicate = false;
    for (size_t j = 0; j < mv.size() && !duplicate; ++j)
      duplicate = (mv[j] - p).norm() < tol || (fx[j] - lm.position).norm() < tol;
    if (duplicate) continue;
    mv.push_back(p);
    fx.push_back(lm.position);
  }
  RowMatX3d moving(static_cast<Eigen::Index>(mv.size()), 3), fixed(static_cast<Eigen::Index>(mv.size()), 3);
  for (size_t i = 0; i < mv.size(); ++i) {
    moving.row(static_cast<Eigen::Index>(i)) = mv[i].transpose();
    fixed.row(static_cast<Eigen::Index>(i)) = fx[i].transpose();
  }
  align::RegistrationOptions ro;
  ro.model = align::TransformModel::Similarity;
  return align::register_landmarks(moving, fixed, ro);
}

CtFaceFitResult fit_face_to_skin(const TriMesh& skin, const std::vector<std::uint8_t>& use,
                                 const generic::GenericHead& head, const CtFaceFitOptions& options) {
  if (skin.num_vertices() == 0 || skin.num_faces() == 0) throw InvalidInput("face fit: the skin surface is empty");
  if (!use.empty() && static_cast<int>(use.size()) != skin.num_vertices())
    throw InvalidInput("face fit: the vertex selection has the wrong size");
  if (options.levels < 0) throw InvalidInput("face fit: levels must not be negative");
  if (options.max_scan_points < 100) throw InvalidInput("face fit: max_scan_points must be at least 100");
  const auto t0 = std::chrono::steady_clock::now();
  CtFaceFitResult r;

  std::vector<int> pool;
  for (int v = 0; v < skin.num_vertices(); ++v)
    if (use.empty() || use[static_cast<size_t>(v)]) pool.push_back(v);
  if (pool.size() < 100) throw InvalidInput("face fit: fewer than 100 skin vertices selected");
  PointCloud scan;
  const long long n = static_cast<long long>(pool.size());
  const int m = static_cast<int>(std::min<long long>(n, options.max_scan_points));
  scan.P.resize(m, 3);
  for (int i = 0; i < m; ++i) scan.P.row(i) = skin.V.row(pool[static_cast<size_t>(i * n / m)]);
  r.scan_points = m;

  fit::FitOptions fo;
  fo.levels = options.levels;
  fo.reporter = options.reporter;
  if (options.given_orientation) {
    fo.initial.up = options.up.normalized();
    fo.initial.forward = options.forward.normalized();
  }
  const fit::FitModel model = fit::fit_model_from(head, options.model);
  r.fit = fit::fit_scan(model, scan, fo);

  // The face mesh and every level below it (for the flags).
  std::vector<TriMesh> levels;
  const subdiv::Hierarchy& h = r.fit.hierarchy.hierarchy;
  r.level = h.levels();
  if (r.level == 0) {
    levels.push_back(r.fit.control);
  } else {
    for (int l = 0; l <= r.level; ++l) levels.push_back(subdiv::hierarchy_level_mesh(h, l));
  }
  r.face = levels.back();

  std::vector<std::uint8_t> coarse(static_cast<size_t>(head.control.num_vertices()), 0);
  for (const std::string& name : options.interpolate_regions)
    for (int v : generic::region_vertices(head.annotations, name)) coarse[static_cast<size_t>(v)] = 1;
  r.interpolate = refine_vertex_flags(levels, coarse);
  for (std::uint8_t f : r.interpolate) r.flagged += f ? 1 : 0;
  for (const generic::Region& region : head.annotations.regions) {
    std::vector<std::uint8_t> flags(static_cast<size_t>(head.control.num_vertices()), 0);
    for (int v : region.vertices) flags[static_cast<size_t>(v)] = 1;
    r.regions.emplace_back(region.name, refine_vertex_flags(levels, flags));
  }

  const MeshIndex index(r.face);
  for (const generic::Landmark& lm : head.annotations.landmarks) {
    const Eigen::Vector3d p = generic::surface_position(r.fit.control, lm.point);
    const ClosestPoint c = index.closest_point(p);
    FaceLandmark fl;
    fl.name = lm.name;
    fl.face = c.face;
    fl.bary = c.bary;
    fl.position = c.point;
    fl.projection_distance = c.distance;
    r.landmarks.push_back(fl);
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace headforge::anatomy
