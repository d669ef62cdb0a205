#include "headforge/generic/annotations.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include "headforge/core/errors.h"
#include "headforge/core/topology.h"
#include "headforge/io/file_util.h"

namespace headforge::generic {

using json = nlohmann::ordered_json;

const char* side_name(Side side) {
  switch (side) {
    case Side::Midline: return "midline";
    case Side::Left: return "left";
    case Side::Right: return "right";
  }
  return "midline";
}

bool FeatureBox::contains(const Eigen::Vector3d& p, double tolerance) const {
  const Eigen::Vector3d local = axes.transpose() * (p - center);
  return (local.cwiseAbs().array() <= half_extent.array() + tolerance).all();
}

namespace {
template <class T>
const T* find_named(const std::vector<T>& items, const std::string& name) {
  for (const T& t : items)
    if (t.name == name) return &t;
  return nullptr;
}
}  // namespace

const Landmark* Annotations::find_landmark(const std::string& name) const { return find_named(landmarks, name); }
const LandmarkSet* Annotations::find_landmark_set(const std::string& name) const {
  return find_named(landmark_sets, name);
}
const FeatureBox* Annotations::find_box(const std::string& name) const { return find_named(feature_boxes, name); }
const Region* Annotations::find_region(const std::string& name) const { return find_named(regions, name); }
const ClipPlane* Annotations::find_clip_plane(const std::string& name) const { return find_named(clip_planes, name); }

Eigen::Vector3d surface_position(const TriMesh& mesh, const SurfacePoint& p) {
  if (p.face < 0 || p.face >= mesh.num_faces())
    throw InvalidInput("surface point on triangle " + std::to_string(p.face) + " of a mesh with " +
                       std::to_string(mesh.num_faces()) + " triangles");
  Eigen::Vector3d x = Eigen::Vector3d::Zero();
  for (int k = 0; k < 3; ++k) x += p.bary(k) * mesh.V.row(mesh.F(p.face, k)).transpose();
  return x;
}

FaceLookup::FaceLookup(const RowMatX3i& F) {
  sorted_.reserve(F.rows());
  for (int f = 0; f < F.rows(); ++f) {
    std::array<int, 3> key{F(f, 0), F(f, 1), F(f, 2)};
    std::sort(key.begin(), key.end());
    sorted_.push_back({key, f});
  }
  std::sort(sorted_.begin(), sorted_.end());
}

int FaceLookup::find(int a, int b, int c) const {
  std::array<int, 3> key{a, b, c};
  std::sort(key.begin(), key.end());
  auto it = std::lower_bound(sorted_.begin(), sorted_.end(), std::make_pair(key, -1));
  if (it != sorted_.end() && it->first == key) return it->second;
  return -1;
}

SurfacePoint mirror_surface_point(const RowMatX3i& F, const std::vector<int>& mirror, const FaceLookup& faces,
                                  const SurfacePoint& p) {
  const int a = mirror.at(F(p.face, 0)), b = mirror.at(F(p.face, 1)), c = mirror.at(F(p.face, 2));
  const int g = faces.find(a, b, c);
  if (g < 0)
    throw InvalidInput("the mirror image of triangle " + std::to_string(p.face) + " is not a triangle of the mesh");
  SurfacePoint q;
  q.face = g;
  const int src[3] = {a, b, c};
  for (int k = 0; k < 3; ++k)
    for (int j = 0; j < 3; ++j)
      if (F(g, j) == src[k]) q.bary(j) = p.bary(k);
  return q;
}

// ---------------------------------------------------------------- validation

namespace {

[[noreturn]] void fail(const std::string& source, const std::string& key, const std::string& problem) {
  throw InvalidInput(source + ": " + key + ": " + problem);
}

void check_vertex(int v, int n, const std::string& source, const std::string& key) {
  if (v < 0 || v >= n)
    fail(source, key, "vertex index " + std::to_string(v) + " out of range [0, " + std::to_string(n) + ")");
}

void check_surface_point(const SurfacePoint& p, int num_faces, const std::string& source, const std::string& key) {
  if (p.face < 0 || p.face >= num_faces)
    fail(source, key, "triangle index " + std::to_string(p.face) + " out of range [0, " + std::to_string(num_faces) +
                          ")");
  // Barycentrics are written with 17 significant digits; 1e-9 leaves room
  // for the rounding of hand-edited values while catching real mistakes.
  const double sum = p.bary.sum();
  if (!p.bary.allFinite() || std::abs(sum - 1.0) > 1e-9)
    fail(source, key, "barycentric coordinates sum to " + std::to_string(sum) + ", not 1");
  if ((p.bary.array() < -1e-9).any()) fail(source, key, "negative barycentric coordinate (point outside its triangle)");
}

void check_unit(const Eigen::Vector3d& n, const std::string& source, const std::string& key) {
  if (!n.allFinite() || std::abs(n.norm() - 1.0) > 1e-9) fail(source, key, "is not a unit vector");
}

}  // namespace

void validate_annotations(const Annotations& a, const std::string& source) {
  const int nv = a.num_vertices, nf = a.num_faces;
  if (nv <= 0 || nf <= 0) fail(source, "mesh", "vertex and face counts must be positive");
  if (a.units.empty()) fail(source, "units", "empty");

  // symmetry
  if (static_cast<int>(a.mirror.size()) != nv)
    fail(source, "symmetry.mirror", "has " + std::to_string(a.mirror.size()) + " entries for " + std::to_string(nv) +
                                        " vertices");
  for (int i = 0; i < nv; ++i) {
    check_vertex(a.mirror[i], nv, source, "symmetry.mirror[" + std::to_string(i) + "]");
    if (a.mirror[a.mirror[i]] != i)
      fail(source, "symmetry.mirror[" + std::to_string(i) + "]",
           "is not an involution (mirror[mirror[" + std::to_string(i) + "]] = " + std::to_string(a.mirror[a.mirror[i]]) +
               ")");
  }

  // landmarks
  std::map<std::string, const Landmark*> by_name;
  for (size_t i = 0; i < a.landmarks.size(); ++i) {
    const Landmark& l = a.landmarks[i];
    const std::string key = "landmarks[" + std::to_string(i) + "] (" + l.name + ")";
    if (l.name.empty()) fail(source, key, "empty name");
    if (!by_name.emplace(l.name, &l).second) fail(source, key, "duplicate name");
    check_surface_point(l.point, nf, source, key);
    if (l.vertex != -1) check_vertex(l.vertex, nv, source, key + ".vertex");
    if (l.ict_vertex < -1) fail(source, key, "ict_vertex must be -1 or an index");
    if (!l.position.allFinite()) fail(source, key, "position is not finite");
  }
  std::set<int> ids;
  for (size_t i = 0; i < a.landmarks.size(); ++i) {
    const Landmark& l = a.landmarks[i];
    const std::string key = "landmarks[" + std::to_string(i) + "] (" + l.name + ")";
    auto it = by_name.find(l.mirror);
    if (it == by_name.end()) fail(source, key, "mirror partner '" + l.mirror + "' is not a landmark");
    const Landmark& m = *it->second;
    if (m.mirror != l.name) fail(source, key, "mirror partner '" + m.name + "' names '" + m.mirror + "' back");
    if (!ids.insert(l.id).second) fail(source, key, "duplicate feature id " + std::to_string(l.id));
    switch (l.side) {
      case Side::Midline:
        if (l.mirror != l.name) fail(source, key, "a midline landmark must be its own mirror");
        if (l.id < 1 || l.id > 99) fail(source, key, "midline feature id " + std::to_string(l.id) + " not in 1..99");
        break;
      case Side::Left:
        if (m.side != Side::Right) fail(source, key, "left landmark whose mirror is not on the right");
        if (l.id < 101 || l.id > 199) fail(source, key, "left feature id " + std::to_string(l.id) + " not in 101..199");
        if (m.id != l.id + 100) fail(source, key, "right partner's id is not left id + 100");
        break;
      case Side::Right:
        if (m.side != Side::Left) fail(source, key, "right landmark whose mirror is not on the left");
        if (l.id < 201 || l.id > 299) fail(source, key, "right feature id " + std::to_string(l.id) + " not in 201..299");
        break;
    }
  }
  for (const LandmarkSet& s : a.landmark_sets)
    for (const std::string& n : s.landmarks)
      if (!by_name.count(n)) fail(source, "landmark_sets." + s.name, "names unknown landmark '" + n + "'");

  // boxes
  for (const FeatureBox& b : a.feature_boxes) {
    const std::string key = "feature_boxes." + b.name;
    if (!b.center.allFinite() || !b.half_extent.allFinite() || (b.half_extent.array() <= 0).any())
      fail(source, key, "center and positive half_extent required");
    if (!b.axes.allFinite() || (b.axes.transpose() * b.axes - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-9)
      fail(source, key, "axes are not orthonormal");
    for (const std::string& n : b.landmarks)
      if (!by_name.count(n)) fail(source, key, "names unknown landmark '" + n + "'");
  }

  // binding edges, constrained vertices
  for (size_t i = 0; i < a.binding_edges.size(); ++i) {
    const BindingEdge& e = a.binding_edges[i];
    const std::string key = "binding_edges." + e.group + "[" + std::to_string(i) + "]";
    check_vertex(e.a, nv, source, key);
    check_vertex(e.b, nv, source, key);
    if (e.a == e.b) fail(source, key, "joins a vertex to itself");
  }
  for (size_t i = 0; i < a.constrained_vertices.size(); ++i)
    check_vertex(a.constrained_vertices[i], nv, source, "constrained_vertices[" + std::to_string(i) + "]");

  // regions
  std::set<std::string> region_names;
  for (const Region& r : a.regions) {
    if (!region_names.insert(r.name).second) fail(source, "regions." + r.name, "duplicate region");
    for (size_t i = 0; i < r.vertices.size(); ++i) {
      check_vertex(r.vertices[i], nv, source, "regions." + r.name + "[" + std::to_string(i) + "]");
      if (i > 0 && r.vertices[i] <= r.vertices[i - 1])
        fail(source, "regions." + r.name, "vertex indices must be sorted and unique");
    }
  }

  // seam
  if (a.texture_seam.size() == 1) fail(source, "texture_seam", "a path needs at least two vertices");
  for (size_t i = 0; i < a.texture_seam.size(); ++i)
    check_vertex(a.texture_seam[i], nv, source, "texture_seam[" + std::to_string(i) + "]");

  // planes
  for (const ClipPlane& p : a.clip_planes) {
    if (!p.point.allFinite()) fail(source, "clip_planes." + p.name, "point is not finite");
    check_unit(p.normal, source, "clip_planes." + p.name + ".normal");
  }
  if (a.ict_skin_vertices < 0) fail(source, "ict_correspondence.ict_skin_vertices", "negative");
}

void validate_annotations(const Annotations& a, const TriMesh& control, const std::string& source,
                          double tolerance) {
  validate_annotations(a, source);
  if (a.num_vertices != control.num_vertices() || a.num_faces != control.num_faces())
    fail(source, "mesh",
         "annotations are for " + std::to_string(a.num_vertices) + " vertices / " + std::to_string(a.num_faces) +
             " triangles but the control mesh has " + std::to_string(control.num_vertices()) + " / " +
             std::to_string(control.num_faces()));
  const double tol = tolerance * bounding_box(control.V).diagonal();
  for (int i = 0; i < a.num_vertices; ++i) {
    Eigen::Vector3d r = control.V.row(a.mirror[i]).transpose();
    r.x() = -r.x();
    if ((r - control.V.row(i).transpose()).norm() > tol)
      fail(source, "symmetry.mirror[" + std::to_string(i) + "]",
           "vertex " + std::to_string(a.mirror[i]) + " is not the reflection of vertex " + std::to_string(i));
  }
  const Topology topo = build_topology(control);
  for (size_t i = 0; i < a.binding_edges.size(); ++i) {
    const BindingEdge& e = a.binding_edges[i];
    const bool is_edge = topo.find_edge(e.a, e.b) >= 0;
    const std::string key = "binding_edges." + e.group + "[" + std::to_string(i) + "]";
    if (!e.is_virtual && !is_edge) fail(source, key, "is not an edge of the control mesh");
    if (e.is_virtual && is_edge) fail(source, key, "is marked virtual but is an edge of the control mesh");
  }
  for (size_t i = 0; i + 1 < a.texture_seam.size(); ++i)
    if (topo.find_edge(a.texture_seam[i], a.texture_seam[i + 1]) < 0)
      fail(source, "texture_seam[" + std::to_string(i) + "]", "consecutive seam vertices are not joined by an edge");
  if (!a.texture_seam.empty() && !topo.vertex_is_boundary[a.texture_seam.back()])
    fail(source, "texture_seam", "does not end on the mesh boundary");
  for (size_t i = 0; i < a.landmarks.size(); ++i) {
    const Landmark& l = a.landmarks[i];
    if ((surface_position(control, l.point) - l.position).norm() > tol)
      fail(source, "landmarks[" + std::to_string(i) + "] (" + l.name + ")",
           "stored position does not match its triangle and barycentrics on the control mesh");
  }
}

// ---------------------------------------------------------------- JSON

namespace {

json vec3(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }

// Top-level objects one key per line, landmarks one per line, everything
// else compact: readable in a diff and small on disk.
std::string dump_pretty(const json& j) {
  std::ostringstream out;
  out << "{\n";
  size_t k = 0;
  for (auto it = j.begin(); it != j.end(); ++it, ++k) {
    out << "  " << json(it.key()).dump() << ": ";
    const json& v = it.value();
    if (v.is_array() && !v.empty() && v.front().is_object()) {
      out << "[\n";
      for (size_t i = 0; i < v.size(); ++i) out << "    " << v[i].dump() << (i + 1 < v.size() ? ",\n" : "\n");
      out << "  ]";
    } else if (v.is_object() && !v.empty()) {
      out << "{\n";
      size_t m = 0;
      for (auto jt = v.begin(); jt != v.end(); ++jt, ++m)
        out << "    " << json(jt.key()).dump() << ": " << jt.value().dump() << (m + 1 < v.size() ? ",\n" : "\n");
      out << "  }";
    } else {
      out << v.dump();
    }
    out << (k + 1 < j.size() ? ",\n" : "\n");
  }
  out << "}\n";
  return out.str();
}

// Strict readers: every access names the key in the error.
struct Reader {
  const std::string& source;

  const json& get(const json& obj, const char* key, const std::string& where) const {
    auto it = obj.find(key);
    if (it == obj.end()) fail(source, where.empty() ? key : where + "." + key, "missing");
    return *it;
  }
  void only_keys(const json& obj, std::initializer_list<const char*> allowed, const std::string& where) const {
    if (!obj.is_object()) fail(source, where, "must be an object");
    for (auto it = obj.begin(); it != obj.end(); ++it) {
      bool ok = false;
      for (const char* a : allowed) ok = ok || it.key() == a;
      if (!ok) fail(source, where.empty() ? it.key() : where + "." + it.key(), "unknown key");
    }
  }
  int integer(const json& v, const std::string& where) const {
    if (!v.is_number_integer()) fail(source, where, "must be an integer");
    const auto x = v.get<std::int64_t>();
    if (x < std::numeric_limits<int>::min() || x > std::numeric_limits<int>::max()) fail(source, where, "out of range");
    return static_cast<int>(x);
  }
  double number(const json& v, const std::string& where) const {
    if (!v.is_number()) fail(source, where, "must be a number");
    const double x = v.get<double>();
    if (!std::isfinite(x)) fail(source, where, "must be finite");
    return x;
  }
  std::string string(const json& v, const std::string& where) const {
    if (!v.is_string()) fail(source, where, "must be a string");
    return v.get<std::string>();
  }
  bool boolean(const json& v, const std::string& where) const {
    if (!v.is_boolean()) fail(source, where, "must be true or false");
    return v.get<bool>();
  }
  Eigen::Vector3d vec3(const json& v, const std::string& where) const {
    if (!v.is_array() || v.size() != 3) fail(source, where, "must be an array of 3 numbers");
    return {number(v[0], where), number(v[1], where), number(v[2], where)};
  }
  std::vector<int> ints(const json& v, const std::string& where) const {
    if (!v.is_array()) fail(source, where, "must be an array of integers");
    std::vector<int> out;
    out.reserve(v.size());
    for (size_t i = 0; i < v.size(); ++i) out.push_back(integer(v[i], where + "[" + std::to_string(i) + "]"));
    return out;
  }
  std::vector<std::string> strings(const json& v, const std::string& where) const {
    if (!v.is_array()) fail(source, where, "must be an array of names");
    std::vector<std::string> out;
    for (size_t i = 0; i < v.size(); ++i) out.push_back(string(v[i], where + "[" + std::to_string(i) + "]"));
    return out;
  }
};

Side parse_side(const std::string& s, const std::string& source, const std::string& where) {
  if (s == "midline") return Side::Midline;
  if (s == "left") return Side::Left;
  if (s == "right") return Side::Right;
  fail(source, where, "side must be midline, left or right, not '" + s + "'");
}

}  // namespace

std::string annotations_to_json(const Annotations& a) {
  json j;
  j["schema"] = kAnnotationsSchema;
  j["version"] = kAnnotationsVersion;
  j["units"] = a.units;
  j["mesh"] = {{"vertices", a.num_vertices}, {"faces", a.num_faces}};
  json lms = json::array();
  for (const Landmark& l : a.landmarks) {
    lms.push_back({{"name", l.name},
                   {"id", l.id},
                   {"side", side_name(l.side)},
                   {"mirror", l.mirror},
                   {"face", l.point.face},
                   {"bary", vec3(l.point.bary)},
                   {"ict_vertex", l.ict_vertex},
                   {"vertex", l.vertex},
                   {"position", vec3(l.position)}});
  }
  j["landmarks"] = lms;
  json sets = json::object();
  for (const LandmarkSet& s : a.landmark_sets) sets[s.name] = s.landmarks;
  j["landmark_sets"] = sets;
  json boxes = json::array();
  for (const FeatureBox& b : a.feature_boxes) {
    json axes = json::array();
    for (int k = 0; k < 3; ++k) axes.push_back(vec3(b.axes.col(k)));
    boxes.push_back({{"name", b.name},
                     {"center", vec3(b.center)},
                     {"axes", axes},
                     {"half_extent", vec3(b.half_extent)},
                     {"landmarks", b.landmarks}});
  }
  j["feature_boxes"] = boxes;
  // Binding edges grouped by (group, virtual) in first-appearance order.
  json groups = json::array();
  std::vector<std::pair<std::string, bool>> keys;
  for (const BindingEdge& e : a.binding_edges)
    if (std::find(keys.begin(), keys.end(), std::make_pair(e.group, e.is_virtual)) == keys.end())
      keys.push_back({e.group, e.is_virtual});
  for (const auto& k : keys) {
    json edges = json::array();
    for (const BindingEdge& e : a.binding_edges)
      if (e.group == k.first && e.is_virtual == k.second) edges.push_back(json::array({e.a, e.b}));
    groups.push_back({{"group", k.first}, {"virtual", k.second}, {"edges", edges}});
  }
  j["binding_edges"] = groups;
  j["constrained_vertices"] = a.constrained_vertices;
  j["symmetry"] = {{"plane", "x = 0"}, {"mirror", a.mirror}};
  json regions = json::object();
  for (const Region& r : a.regions) regions[r.name] = r.vertices;
  j["regions"] = regions;
  j["texture_seam"] = a.texture_seam;
  json planes = json::array();
  for (const ClipPlane& p : a.clip_planes)
    planes.push_back({{"name", p.name}, {"point", vec3(p.point)}, {"normal", vec3(p.normal)}});
  j["clip_planes"] = planes;
  j["ict_correspondence"] = {{"stored", false},
                             {"ict_skin_vertices", a.ict_skin_vertices},
                             {"method", "closest point on the control mesh, computed on request"}};
  return dump_pretty(j);
}

Annotations parse_annotations(const std::string& text, const std::string& source) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {
    throw InvalidInput(source + ": not valid JSON (" + e.what() + ")");
  }
  const Reader r{source};
  r.only_keys(j,
              {"schema", "version", "units", "mesh", "landmarks", "landmark_sets", "feature_boxes", "binding_edges",
               "constrained_vertices", "symmetry", "regions", "texture_seam", "clip_planes", "ict_correspondence"},
              "");
  if (r.string(r.get(j, "schema", ""), "schema") != kAnnotationsSchema)
    fail(source, "schema", std::string("must be \"") + kAnnotationsSchema + "\"");
  const int version = r.integer(r.get(j, "version", ""), "version");
  if (version != kAnnotationsVersion)
    fail(source, "version", "version " + std::to_string(version) + " is not supported (this build reads version " +
                                std::to_string(kAnnotationsVersion) + ")");
  Annotations a;
  a.units = r.string(r.get(j, "units", ""), "units");
  const json& mesh = r.get(j, "mesh", "");
  r.only_keys(mesh, {"vertices", "faces"}, "mesh");
  a.num_vertices = r.integer(r.get(mesh, "vertices", "mesh"), "mesh.vertices");
  a.num_faces = r.integer(r.get(mesh, "faces", "mesh"), "mesh.faces");

  const json& lms = r.get(j, "landmarks", "");
  if (!lms.is_array()) fail(source, "landmarks", "must be an array");
  for (size_t i = 0; i < lms.size(); ++i) {
    const std::string w = "landmarks[" + std::to_string(i) + "]";
    const json& o = lms[i];
    r.only_keys(o, {"name", "id", "side", "mirror", "face", "bary", "ict_vertex", "vertex", "position"}, w);
    Landmark l;
    l.name = r.string(r.get(o, "name", w), w + ".name");
    const std::string wn = w + " (" + l.name + ")";
    l.id = r.integer(r.get(o, "id", wn), wn + ".id");
    l.side = parse_side(r.string(r.get(o, "side", wn), wn + ".side"), source, wn + ".side");
    l.mirror = r.string(r.get(o, "mirror", wn), wn + ".mirror");
    l.point.face = r.integer(r.get(o, "face", wn), wn + ".face");
    l.point.bary = r.vec3(r.get(o, "bary", wn), wn + ".bary");
    l.ict_vertex = r.integer(r.get(o, "ict_vertex", wn), wn + ".ict_vertex");
    l.vertex = r.integer(r.get(o, "vertex", wn), wn + ".vertex");
    l.position = r.vec3(r.get(o, "position", wn), wn + ".position");
    a.landmarks.push_back(std::move(l));
  }
  const json& sets = r.get(j, "landmark_sets", "");
  if (!sets.is_object()) fail(source, "landmark_sets", "must be an object");
  for (auto it = sets.begin(); it != sets.end(); ++it)
    a.landmark_sets.push_back({it.key(), r.strings(it.value(), "landmark_sets." + it.key())});

  const json& boxes = r.get(j, "feature_boxes", "");
  if (!boxes.is_array()) fail(source, "feature_boxes", "must be an array");
  for (size_t i = 0; i < boxes.size(); ++i) {
    const std::string w = "feature_boxes[" + std::to_string(i) + "]";
    const json& o = boxes[i];
    r.only_keys(o, {"name", "center", "axes", "half_extent", "landmarks"}, w);
    FeatureBox b;
    b.name = r.string(r.get(o, "name", w), w + ".name");
    b.center = r.vec3(r.get(o, "center", w), w + ".center");
    const json& axes = r.get(o, "axes", w);
    if (!axes.is_array() || axes.size() != 3) fail(source, w + ".axes", "must be 3 axis vectors");
    for (int k = 0; k < 3; ++k) b.axes.col(k) = r.vec3(axes[k], w + ".axes[" + std::to_string(k) + "]");
    b.half_extent = r.vec3(r.get(o, "half_extent", w), w + ".half_extent");
    b.landmarks = r.strings(r.get(o, "landmarks", w), w + ".landmarks");
    a.feature_boxes.push_back(std::move(b));
  }

  const json& groups = r.get(j, "binding_edges", "");
  if (!groups.is_array()) fail(source, "binding_edges", "must be an array");
  for (size_t i = 0; i < groups.size(); ++i) {
    const std::string w = "binding_edges[" + std::to_string(i) + "]";
    const json& o = groups[i];
    r.only_keys(o, {"group", "virtual", "edges"}, w);
    const std::string group = r.string(r.get(o, "group", w), w + ".group");
    const bool is_virtual = r.boolean(r.get(o, "virtual", w), w + ".virtual");
    const json& edges = r.get(o, "edges", w);
    if (!edges.is_array()) fail(source, w + ".edges", "must be an array of [a, b] pairs");
    for (size_t k = 0; k < edges.size(); ++k) {
      const std::string we = w + ".edges[" + std::to_string(k) + "]";
      const std::vector<int> ab = r.ints(edges[k], we);
      if (ab.size() != 2) fail(source, we, "must be a pair [a, b]");
      a.binding_edges.push_back({ab[0], ab[1], is_virtual, group});
    }
  }
  a.constrained_vertices = r.ints(r.get(j, "constrained_vertices", ""), "constrained_vertices");
  const json& sym = r.get(j, "symmetry", "");
  r.only_keys(sym, {"plane", "mirror"}, "symmetry");
  if (r.string(r.get(sym, "plane", "symmetry"), "symmetry.plane") != "x = 0")
    fail(source, "symmetry.plane", "only the plane \"x = 0\" is supported");
  a.mirror = r.ints(r.get(sym, "mirror", "symmetry"), "symmetry.mirror");
  const json& regions = r.get(j, "regions", "");
  if (!regions.is_object()) fail(source, "regions", "must be an object");
  for (auto it = regions.begin(); it != regions.end(); ++it)
    a.regions.push_back({it.key(), r.ints(it.value(), "regions." + it.key())});
  a.texture_seam = r.ints(r.get(j, "texture_seam", ""), "texture_seam");
  const json& planes = r.get(j, "clip_planes", "");
  if (!planes.is_array()) fail(source, "clip_planes", "must be an array");
  for (size_t i = 0; i < planes.size(); ++i) {
    const std::string w = "clip_planes[" + std::to_string(i) + "]";
    r.only_keys(planes[i], {"name", "point", "normal"}, w);
    ClipPlane p;
    p.name = r.string(r.get(planes[i], "name", w), w + ".name");
    p.point = r.vec3(r.get(planes[i], "point", w), w + ".point");
    p.normal = r.vec3(r.get(planes[i], "normal", w), w + ".normal");
    a.clip_planes.push_back(std::move(p));
  }
  const json& ict = r.get(j, "ict_correspondence", "");
  r.only_keys(ict, {"stored", "ict_skin_vertices", "method"}, "ict_correspondence");
  if (r.boolean(r.get(ict, "stored", "ict_correspondence"), "ict_correspondence.stored"))
    fail(source, "ict_correspondence.stored", "stored correspondences are not part of version 1");
  a.ict_skin_vertices = r.integer(r.get(ict, "ict_skin_vertices", "ict_correspondence"),
                                  "ict_correspondence.ict_skin_vertices");

  validate_annotations(a, source);
  return a;
}

Annotations load_annotations(const std::filesystem::path& path) {
  return parse_annotations(io::read_file_bytes(path), io::display_name(path));
}

void save_annotations(const Annotations& a, const std::filesystem::path& path) {
  validate_annotations(a, io::display_name(path));
  io::write_file_atomic(path, annotations_to_json(a));
}

}  // namespace headforge::generic
