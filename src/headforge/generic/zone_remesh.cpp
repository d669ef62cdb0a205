#include "headforge/generic/zone_remesh.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/remesh.h>
#include <CGAL/Surface_mesh.h>

#include <map>
#include <string>

#include "headforge/core/errors.h"

namespace headforge::generic {

namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using Mesh = CGAL::Surface_mesh<Point>;
using VertexIndex = Mesh::Vertex_index;
using FaceIndex = Mesh::Face_index;
using EdgeIndex = Mesh::Edge_index;
namespace PMP = CGAL::Polygon_mesh_processing;

/// Projection functor in the form CGAL expects (vertex -> point).
struct Projector {
  const Mesh* mesh;
  const std::function<Eigen::Vector3d(const Eigen::Vector3d&)>* project;
  Point operator()(VertexIndex v) const {
    const Point& p = mesh->point(v);
    const Eigen::Vector3d q = (*project)(Eigen::Vector3d(p.x(), p.y(), p.z()));
    return Point(q.x(), q.y(), q.z());
  }
};

}  // namespace

ZoneRemeshResult remesh_by_zones(const ZoneRemeshInput& input, const ZoneRemeshOptions& options) {
  if (!options.project) throw InvalidInput("remesh_by_zones: no projection given");
  if (static_cast<int>(input.face_zone.size()) != input.F.rows())
    throw InvalidInput("remesh_by_zones: one zone per face expected");
  Mesh mesh;
  std::vector<VertexIndex> vmap(static_cast<size_t>(input.V.rows()));
  for (Eigen::Index i = 0; i < input.V.rows(); ++i)
    vmap[static_cast<size_t>(i)] = mesh.add_vertex(Point(input.V(i, 0), input.V(i, 1), input.V(i, 2)));
  auto zone = mesh.add_property_map<FaceIndex, int>("f:zone", -1).first;
  for (Eigen::Index f = 0; f < input.F.rows(); ++f) {
    const FaceIndex fi = mesh.add_face(vmap[static_cast<size_t>(input.F(f, 0))], vmap[static_cast<size_t>(input.F(f, 1))],
                                       vmap[static_cast<size_t>(input.F(f, 2))]);
    if (fi == Mesh::null_face())
      throw ProcessingError("remesh_by_zones: face " + std::to_string(f) + " cannot be added (non-manifold input)");
    zone[fi] = input.face_zone[static_cast<size_t>(f)];
  }
  auto constrained = mesh.add_property_map<EdgeIndex, bool>("e:constrained", false).first;
  for (const auto& e : input.constrained_edges) {
    const auto h = mesh.halfedge(vmap[static_cast<size_t>(e[0])], vmap[static_cast<size_t>(e[1])]);
    if (h == Mesh::null_halfedge())
      throw InvalidInput("remesh_by_zones: constrained edge " + std::to_string(e[0]) + "-" + std::to_string(e[1]) +
                         " is not an edge");
    constrained[mesh.edge(h)] = true;
  }
  for (EdgeIndex e : mesh.edges())
    if (mesh.is_border(e)) constrained[e] = true;
  auto fixed = mesh.add_property_map<VertexIndex, bool>("v:fixed", false).first;
  for (int v : input.fixed_vertices) fixed[vmap[static_cast<size_t>(v)]] = true;

  const Projector projector{&mesh, &options.project};
  for (int z : options.zone_order) {
    std::vector<FaceIndex> faces;
    for (FaceIndex f : mesh.faces())
      if (zone[f] == z) faces.push_back(f);
    if (faces.empty()) continue;
    PMP::isotropic_remeshing(faces, options.zone_edge_length.at(static_cast<size_t>(z)), mesh,
                             CGAL::parameters::number_of_iterations(static_cast<unsigned>(options.iterations))
                                 .number_of_relaxation_steps(static_cast<unsigned>(options.relaxation_steps))
                                 .edge_is_constrained_map(constrained)
                                 .vertex_is_constrained_map(fixed)
                                 .face_patch_map(zone)
                                 .relax_constraints(options.relax_constraints)
                                 .projection_functor(projector));
  }
  if (options.final_iterations > 0) {
    std::vector<FaceIndex> faces(mesh.faces().begin(), mesh.faces().end());
    // All faces as one patch: the zone borders may now flip and relax; the
    // constrained polylines stay.
    auto one = mesh.add_property_map<FaceIndex, int>("f:one", 0).first;
    PMP::isotropic_remeshing(faces, 0.0, mesh,
                             CGAL::parameters::number_of_iterations(static_cast<unsigned>(options.final_iterations))
                                 .number_of_relaxation_steps(static_cast<unsigned>(options.relaxation_steps))
                                 .edge_is_constrained_map(constrained)
                                 .vertex_is_constrained_map(fixed)
                                 .face_patch_map(one)
                                 .relax_constraints(options.relax_constraints)
                                 .projection_functor(projector));
  }

  // Back to plain arrays, in the mesh's (deterministic) element order.
  ZoneRemeshResult out;
  std::map<VertexIndex, int> index;
  out.V.resize(static_cast<Eigen::Index>(mesh.number_of_vertices()), 3);
  int n = 0;
  for (VertexIndex v : mesh.vertices()) {
    const Point& p = mesh.point(v);
    out.V.row(n) << p.x(), p.y(), p.z();
    index[v] = n++;
  }
  out.F.resize(static_cast<Eigen::Index>(mesh.number_of_faces()), 3);
  int f = 0;
  for (FaceIndex fi : mesh.faces()) {
    int k = 0;
    for (VertexIndex v : CGAL::vertices_around_face(mesh.halfedge(fi), mesh)) {
      if (k >= 3) throw ProcessingError("remesh_by_zones: a non-triangular face was produced");
      out.F(f, k++) = index.at(v);
    }
    out.face_zone.push_back(zone[fi]);
    ++f;
  }
  for (EdgeIndex e : mesh.edges())
    if (constrained[e])
      out.constrained_edges.push_back({index.at(mesh.vertex(e, 0)), index.at(mesh.vertex(e, 1))});
  for (int v : input.fixed_vertices) out.fixed_vertices.push_back(index.at(vmap[static_cast<size_t>(v)]));
  return out;
}

}  // namespace headforge::generic
