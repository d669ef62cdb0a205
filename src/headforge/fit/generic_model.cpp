#include "headforge/fit/generic_model.h"

#include <algorithm>

#include "headforge/core/errors.h"
#include "headforge/core/topology.h"

namespace headforge::fit {

FitModel fit_model_from(const generic::GenericHead& head, const GenericModelOptions& options) {
  const generic::Annotations& a = head.annotations;
  FitModel m;
  m.control = head.control;
  for (const generic::ClipPlane& p : a.clip_planes) {
    const bool is_back = p.name == "back_of_head";
    const bool is_neck = p.name == "neck";
    if ((is_back && !options.clip_back_of_head) || (is_neck && !options.clip_neck)) continue;
    const Eigen::Vector3d n = p.normal.normalized();
    m.clip_planes.emplace_back(n.x(), n.y(), n.z(), -n.dot(p.point));
  }
  for (const generic::FeatureBox& b : a.feature_boxes) {
    FeatureBox fb;
    fb.name = b.name;
    fb.center = b.center;
    fb.axes = b.axes;
    fb.half_extent = b.half_extent;
    for (const std::string& name : b.landmarks) {
      const generic::Landmark* l = a.find_landmark(name);
      if (!l) throw InvalidInput("feature box '" + b.name + "' names an unknown landmark '" + name + "'");
      if (l->vertex >= 0) fb.landmarks.push_back(l->vertex);
    }
    m.boxes.push_back(fb);
  }
  for (const generic::BindingEdge& e : a.binding_edges)
    if (std::find(options.binding_groups.begin(), options.binding_groups.end(), e.group) !=
        options.binding_groups.end())
      m.binding_edges.push_back({e.a, e.b});
  m.constrained_vertices = a.constrained_vertices;
  for (const std::string& name : options.stiff_regions)
    if (const generic::Region* r = a.find_region(name))
      m.stiff_vertices.insert(m.stiff_vertices.end(), r->vertices.begin(), r->vertices.end());
  for (const generic::Landmark& l : a.landmarks) m.landmarks.push_back({l.name, l.point.face, l.point.bary});
  return m;
}

std::vector<int> vertices_near_openings(const TriMesh& control, int rings) {
  const Topology topo = build_topology(control);
  const auto& loops = topo.boundary_loops;
  std::vector<char> mark(static_cast<size_t>(control.num_vertices()), 0);
  if (loops.size() < 2) return {};
  // The outer cut is the loop with the longest perimeter: its number of
  // edges says little (the ICT skin's mouth loop has 74 short edges, its neck
  // cut 54 long ones: 10.6 against 68.4 cm).
  auto perimeter = [&](const std::vector<int>& loop) {
    double len = 0.0;
    for (size_t k = 0; k < loop.size(); ++k)
      len += (control.V.row(loop[k]) - control.V.row(loop[(k + 1) % loop.size()])).norm();
    return len;
  };
  size_t outer = 0;
  double outer_length = perimeter(loops[0]);
  for (size_t i = 1; i < loops.size(); ++i)
    if (const double len = perimeter(loops[i]); len > outer_length) {
      outer = i;
      outer_length = len;
    }
  for (size_t i = 0; i < loops.size(); ++i)
    if (i != outer)
      for (int v : loops[i]) mark[v] = 1;
  grow_by_rings(topo, mark, rings);
  std::vector<int> out;
  for (int v = 0; v < control.num_vertices(); ++v)
    if (mark[v]) out.push_back(v);
  return out;
}

}  // namespace headforge::fit
