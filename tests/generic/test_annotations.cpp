// Annotations of the generic head: schema round trip and strict rejection on
// a tiny symmetric mesh; the geometric annotations on a mirror-symmetric
// stand-in made from the ICT skin (shared data) and on the committed asset.
#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <set>

#include "headforge/core/errors.h"
#include "headforge/core/mesh_index.h"
#include "headforge/core/point_index.h"
#include "headforge/core/topology.h"
#include "headforge/generic/annotate.h"
#include "headforge/generic/annotations.h"
#include "headforge/generic/generic_head.h"
#include "headforge/io/file_util.h"
#include "helpers.h"

namespace headforge::generic {
namespace {

using Vec3 = Eigen::Vector3d;

std::vector<int> mirror_by_reflection(const RowMatX3d& V) {
  const PointIndex index(V);
  std::vector<int> m(V.rows());
  for (int i = 0; i < V.rows(); ++i) {
    Vec3 r = V.row(i).transpose();
    r.x() = -r.x();
    m[i] = index.nearest(r).index;
  }
  return m;
}

// ------------------------------------------------------------------ schema

/// Hand-made annotations on the icosahedron (symmetric about x = 0).
struct TinyFixture {
  TriMesh mesh = test::icosahedron();
  Annotations a;
  TinyFixture() {
    a.num_vertices = mesh.num_vertices();
    a.num_faces = mesh.num_faces();
    a.mirror = mirror_by_reflection(mesh.V);
    const FaceLookup faces(mesh.F);
    // A left landmark inside face 0 and its mirror.
    Landmark l;
    l.name = "tip_left";
    l.id = 101;
    l.side = Side::Left;
    l.mirror = "tip_right";
    l.point = {0, Vec3(0.2, 0.3, 0.5)};
    l.ict_vertex = 7;
    l.vertex = mesh.F(0, 2);
    l.position = surface_position(mesh, l.point);
    Landmark r = l;
    r.name = "tip_right";
    r.id = 201;
    r.side = Side::Right;
    r.mirror = "tip_left";
    r.point = mirror_surface_point(mesh.F, a.mirror, faces, l.point);
    r.vertex = a.mirror[l.vertex];
    r.position = surface_position(mesh, r.point);
    a.landmarks = {l, r};
    a.landmark_sets = {{"tips", {"tip_left", "tip_right"}}};
    FeatureBox b;
    b.name = "all";
    b.center = Vec3::Zero();
    b.half_extent = Vec3::Constant(2.0);
    b.landmarks = {"tip_left"};
    a.feature_boxes = {b};
    const Topology topo = build_topology(mesh);
    a.binding_edges = {{topo.edges[0][0], topo.edges[0][1], false, "test"}};
    a.constrained_vertices = {0, 3};
    a.regions = {{"some", {1, 2, 5}}};
    a.clip_planes = {{"neck", Vec3(0, -0.5, 0), Vec3::UnitY()}};
    a.ict_skin_vertices = 11248;
  }
};

TEST(Annotations, MirrorSurfacePointIsTheReflection) {
  TinyFixture t;
  const Vec3 p = t.a.landmarks[0].position, q = t.a.landmarks[1].position;
  // The icosahedron is symmetric to rounding: 1e-12 covers double arithmetic on unit coordinates.
  EXPECT_NEAR(p.x(), -q.x(), 1e-12);
  EXPECT_NEAR(p.y(), q.y(), 1e-12);
  EXPECT_NEAR(p.z(), q.z(), 1e-12);
}

TEST(Annotations, JsonRoundTrip) {
  TinyFixture t;
  validate_annotations(t.a, t.mesh, "tiny");
  const std::string text = annotations_to_json(t.a);
  const Annotations b = parse_annotations(text, "tiny.json");
  ASSERT_EQ(b.landmarks.size(), 2u);
  EXPECT_EQ(b.landmarks[1].name, "tip_right");
  EXPECT_EQ(b.landmarks[1].id, 201);
  EXPECT_EQ(b.landmarks[1].side, Side::Right);
  EXPECT_EQ(b.landmarks[0].point.face, t.a.landmarks[0].point.face);
  // 17 significant digits give back the same doubles.
  EXPECT_EQ(b.landmarks[0].point.bary, t.a.landmarks[0].point.bary);
  EXPECT_EQ(b.landmarks[0].position, t.a.landmarks[0].position);
  EXPECT_EQ(b.mirror, t.a.mirror);
  EXPECT_EQ(b.regions[0].vertices, t.a.regions[0].vertices);
  EXPECT_EQ(b.binding_edges.size(), 1u);
  EXPECT_EQ(b.feature_boxes[0].half_extent, t.a.feature_boxes[0].half_extent);
  EXPECT_EQ(b.clip_planes[0].normal, Vec3::UnitY());
  EXPECT_EQ(b.ict_skin_vertices, 11248);
  EXPECT_EQ(annotations_to_json(b), text);
  validate_annotations(b, t.mesh, "tiny.json");

  test::TempDir dir;
  save_annotations(t.a, dir / "a.json");
  EXPECT_EQ(load_annotations(dir / "a.json").landmarks.size(), 2u);
}

/// Expects parse_annotations to reject `text` with a message naming the file and containing `what`.
void expect_rejected(const std::string& text, const std::string& what) {
  try {
    parse_annotations(text, "bad.json");
    ADD_FAILURE() << "accepted a file that should fail with '" << what << "'";
  } catch (const InvalidInput& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("bad.json"), std::string::npos) << msg;
    EXPECT_NE(msg.find(what), std::string::npos) << msg;
  }
}

std::string replace_once(std::string s, const std::string& from, const std::string& to) {
  const auto pos = s.find(from);
  EXPECT_NE(pos, std::string::npos) << from;
  if (pos != std::string::npos) s.replace(pos, from.size(), to);
  return s;
}

TEST(Annotations, MalformedFilesAreRejectedWithTheKey) {
  TinyFixture t;
  const std::string good = annotations_to_json(t.a);
  expect_rejected("{not json", "not valid JSON");
  expect_rejected(replace_once(good, "headforge.generic_head.annotations", "other"), "schema");
  expect_rejected(replace_once(good, "\"version\": 1", "\"version\": 2"), "version 2 is not supported");
  expect_rejected(replace_once(good, "\"units\"", "\"unit\""), "unit: unknown key");
  expect_rejected(replace_once(good, "\"face\":0", "\"face\":99"), "landmarks[0] (tip_left): triangle index 99");
  expect_rejected(replace_once(good, "\"bary\":[0.2", "\"bary\":[0.3"), "barycentric coordinates sum to");
  expect_rejected(replace_once(good, "\"mirror\":\"tip_right\"", "\"mirror\":\"nobody\""),
                  "mirror partner 'nobody' is not a landmark");
  expect_rejected(replace_once(good, "\"id\":201", "\"id\":202"), "right partner's id is not left id + 100");
  expect_rejected(replace_once(good, "\"id\":101", "\"id\":50"), "left feature id 50 not in 101..199");
  expect_rejected(replace_once(good, "\"some\": [1,2,5]", "\"some\": [1,5,2]"), "sorted and unique");
  expect_rejected(replace_once(good, "\"some\": [1,2,5]", "\"some\": [1,2,12]"), "vertex index 12 out of range");
  expect_rejected(replace_once(good, "\"normal\":[0.0,1.0,0.0]", "\"normal\":[0.0,2.0,0.0]"), "not a unit vector");
  expect_rejected(replace_once(good, "\"tips\": [\"tip_left\",\"tip_right\"]", "\"tips\": [\"tip_left\",\"x\"]"),
                  "unknown landmark 'x'");
  // A mirror map that is not an involution: swap two entries' targets.
  std::vector<int> m = t.a.mirror;
  Annotations bad = t.a;
  const int i = 0, j = m[0] == 1 ? 2 : 1;
  std::swap(bad.mirror[i], bad.mirror[j]);
  const std::string text = annotations_to_json(bad);
  expect_rejected(text, "is not an involution");
}

TEST(Annotations, ValidationAgainstTheMesh) {
  TinyFixture t;
  Annotations a = t.a;
  a.texture_seam = {0, 3};  // not an edge on the icosahedron
  const Topology topo = build_topology(t.mesh);
  ASSERT_LT(topo.find_edge(0, 3), 0);
  EXPECT_THROW(validate_annotations(a, t.mesh, "tiny"), InvalidInput);
  a = t.a;
  a.landmarks[0].position.x() += 0.1;
  EXPECT_THROW(validate_annotations(a, t.mesh, "tiny"), InvalidInput);
  a = t.a;
  a.binding_edges[0].is_virtual = true;  // a mesh edge marked virtual
  EXPECT_THROW(validate_annotations(a, t.mesh, "tiny"), InvalidInput);
  TriMesh other = t.mesh;
  other.V(0, 0) += 0.2;  // breaks the symmetry the mirror map claims
  EXPECT_THROW(validate_annotations(t.a, other, "tiny"), InvalidInput);
}

// ------------------------------------------------------------------ geometric checks

const Landmark& L(const Annotations& a, const std::string& name) {
  const Landmark* l = a.find_landmark(name);
  if (!l) throw std::runtime_error("missing landmark " + name);
  return *l;
}

/// Every property the annotations promise, on any control mesh.
void check_annotations(const TriMesh& mesh, const Annotations& a) {
  validate_annotations(a, mesh, "annotations");
  const double diag = bounding_box(mesh.V).diagonal();
  const Topology topo = build_topology(mesh);

  // Landmark counts: 68 + 14 per ear + 15 midline and 3 paired anatomical points.
  const LandmarkSet* mp = a.find_landmark_set("multipie68");
  ASSERT_NE(mp, nullptr);
  EXPECT_EQ(mp->landmarks.size(), 68u);
  EXPECT_EQ(a.find_landmark_set("ear14_left")->landmarks.size(), 14u);
  EXPECT_EQ(a.find_landmark_set("ear14_right")->landmarks.size(), 14u);
  EXPECT_GE(a.find_landmark_set("ear_left")->landmarks.size(), 3u);
  EXPECT_GE(a.find_landmark_set("ear_right")->landmarks.size(), 3u);
  EXPECT_EQ(a.find_landmark_set("nose")->landmarks.size(), 4u);
  EXPECT_EQ(a.find_landmark_set("mouth")->landmarks.size(), 4u);
  EXPECT_EQ(a.landmarks.size(), 68u + 28u + 15u + 6u);

  // On the mesh: the stored (face, bary) reproduce the position (validated
  // above) and the point lies on the surface. Mirror partners: the mesh is
  // symmetric to 1e-9 of its diagonal and partners share barycentrics on
  // mirror triangles, so 1e-8 of the diagonal bounds their mismatch.
  const MeshIndex index(mesh);
  for (const Landmark& l : a.landmarks) {
    EXPECT_LT(index.closest_point(l.position).distance, 1e-9 * diag) << l.name;
    const Landmark& m = L(a, l.mirror);
    Vec3 r = m.position;
    r.x() = -r.x();
    EXPECT_LT((r - l.position).norm(), 1e-8 * diag) << l.name << " / " << m.name;
    if (l.side == Side::Midline) {
      EXPECT_LT(std::abs(l.position.x()), 1e-8 * diag) << l.name;
    }
    if (l.side == Side::Left) {
      EXPECT_GT(l.position.x(), 0.0) << l.name;
    }
    EXPECT_LE((mesh.V.row(l.vertex).transpose() - l.position).norm(),
              (mesh.V.row(mesh.F(l.point.face, 0)).transpose() - l.position).norm() + 1e-12)
        << l.name;
  }

  // Anatomy (mm, ICT axes): the definitions put these points in this order.
  const auto y = [&](const char* n) { return L(a, n).position.y(); };
  const auto z = [&](const char* n) { return L(a, n).position.z(); };
  for (const Landmark& l : a.landmarks) EXPECT_LE(l.position.y(), y("vertex") + 1e-9) << l.name;
  for (const Landmark& l : a.landmarks) EXPECT_LE(l.position.z(), z("pronasale") + 1e-9) << l.name;
  for (const Landmark& l : a.landmarks) EXPECT_GE(l.position.z(), z("opisthocranion") - 1e-9) << l.name;
  EXPECT_GT(y("glabella"), y("nasion"));
  EXPECT_GT(y("nasion"), y("rhinion"));
  EXPECT_GT(y("rhinion"), y("pronasale"));
  EXPECT_GT(y("pronasale"), y("subnasale"));
  EXPECT_GT(y("subnasale"), y("mid_philtrum"));
  EXPECT_GT(y("mid_philtrum"), y("labrale_superius"));
  EXPECT_GT(y("labrale_superius"), y("stomion"));
  EXPECT_GT(y("stomion"), y("labrale_inferius"));
  EXPECT_GT(y("labrale_inferius"), y("mentolabial_sulcus"));
  EXPECT_GT(y("mentolabial_sulcus"), y("pogonion"));
  // Gnathion lies between pogonion and menton on the chin; carried to a
  // coarse control mesh the three keep their order to within 0.5 mm.
  EXPECT_GE(y("pogonion") + 0.5, y("gnathion"));
  EXPECT_GE(y("gnathion") + 0.5, y("menton"));
  // The deepest points lie behind the chord of their neighbours (in the y–z plane).
  const auto behind_chord = [&](const char* p, const char* a, const char* b) {
    const Eigen::Vector2d P(y(p), z(p)), A(y(a), z(a)), B(y(b), z(b));
    Eigen::Vector2d n(-(B - A).y(), (B - A).x());
    if (n.y() < 0) n = -n;
    return (P - A).dot(n) < 0;
  };
  EXPECT_TRUE(behind_chord("nasion", "glabella", "pronasale"));
  EXPECT_TRUE(behind_chord("subnasale", "labrale_superius", "pronasale"));
  EXPECT_TRUE(behind_chord("mentolabial_sulcus", "labrale_inferius", "pogonion"));
  // The preauricular point is in front of the tragus, the zygion in front of both, the ear behind the eye.
  EXPECT_GT(z("preauricular_left"), z("ear_left_10"));
  EXPECT_GT(z("zygion_left"), z("preauricular_left"));
  EXPECT_LT(z("ear_left_05"), z("ear_left_10"));
  EXPECT_GT(y("ear_left_02"), y("ear_left_12"));
  EXPECT_LT(y("ear_left_07"), y("ear_left_12"));

  // Boxes contain their landmarks (and the ears their whole ear region).
  for (const FeatureBox& b : a.feature_boxes)
    for (const std::string& n : b.landmarks) EXPECT_TRUE(b.contains(L(a, n).position)) << b.name << " " << n;
  for (const char* side : {"left", "right"})
    for (const std::string& n : a.find_landmark_set(std::string("ear14_") + side)->landmarks)
      EXPECT_TRUE(a.find_box(std::string("ear_") + side)->contains(L(a, n).position)) << n;
  EXPECT_EQ(a.feature_boxes.size(), 4u);

  // Binding edges: mesh edges behind both ears, virtual ones at the lips.
  std::map<std::string, int> groups;
  for (const BindingEdge& e : a.binding_edges) groups[e.group + (e.is_virtual ? "*" : "")]++;
  EXPECT_GT(groups["behind_ear_left"], 0);
  EXPECT_EQ(groups["behind_ear_left"], groups["behind_ear_right"]);
  EXPECT_GT(groups["lips*"], 0);
  EXPECT_FALSE(a.constrained_vertices.empty());
  for (const BindingEdge& e : a.binding_edges)
    if (e.is_virtual) {  // joins an upper-lip vertex with a lower-lip vertex
      const Vec3 p = mesh.V.row(e.a).transpose(), q = mesh.V.row(e.b).transpose();
      EXPECT_GT(std::abs(p.y() - q.y()), 0.0);
      EXPECT_LT((p - q).norm(), 20.0);  // mm: lips are at most this thick together
    }

  // Seam: connected (validated), from near the top of the head to the neck boundary, behind the ears.
  ASSERT_GE(a.texture_seam.size(), 2u);
  EXPECT_TRUE(topo.vertex_is_boundary[a.texture_seam.back()]);
  EXPECT_LT((mesh.V.row(a.texture_seam.front()).transpose() - L(a, "vertex").position).norm(), 0.05 * diag);
  for (int v : a.texture_seam) EXPECT_LT(mesh.V(v, 2), L(a, "vertex").position.z() + 0.05 * diag);

  // Regions: non-empty; face/scalp/ears/neck partition the mesh; the
  // sub-regions are disjoint and inside the face; all symmetric.
  std::map<std::string, std::set<int>> R;
  for (const char* n : {"face", "scalp", "ears", "neck", "forehead", "eyes", "nostrils", "lips", "lower_jaw"}) {
    const Region* r = a.find_region(n);
    ASSERT_NE(r, nullptr) << n;
    EXPECT_FALSE(r->vertices.empty()) << n;
    R[n] = std::set<int>(r->vertices.begin(), r->vertices.end());
    for (int v : r->vertices) EXPECT_EQ(std::count(r->vertices.begin(), r->vertices.end(), a.mirror[v]), 1) << n;
  }
  int covered = 0;
  for (int v = 0; v < mesh.num_vertices(); ++v) {
    const int k = int(R["face"].count(v) + R["scalp"].count(v) + R["ears"].count(v) + R["neck"].count(v));
    EXPECT_EQ(k, 1) << "vertex " << v;
    covered += k;
  }
  EXPECT_EQ(covered, mesh.num_vertices());
  const char* subs[] = {"forehead", "eyes", "nostrils", "lips", "lower_jaw"};
  for (const char* s : subs) {
    for (int v : R[s]) EXPECT_TRUE(R["face"].count(v)) << s << " vertex " << v << " outside the face";
    for (const char* t : subs) {
      if (std::string(s) >= t) continue;
      for (int v : R[s]) EXPECT_FALSE(R[t].count(v)) << s << " and " << t << " share vertex " << v;
    }
  }
  for (int i = 0; i < 14; ++i)
    EXPECT_TRUE(a.find_box("ear_left")->contains(L(a, a.find_landmark_set("ear14_left")->landmarks[i]).position));

  // Clip planes: the neck plane keeps the face and drops the lowest part of the mesh.
  const ClipPlane* neck = a.find_clip_plane("neck");
  const ClipPlane* back = a.find_clip_plane("back_of_head");
  ASSERT_TRUE(neck && back);
  EXPECT_TRUE(neck->keeps(L(a, "menton").position));
  EXPECT_FALSE(neck->keeps(Vec3(0, bounding_box(mesh.V).min.y(), 0)));
  EXPECT_TRUE(back->keeps(L(a, "pronasale").position));
  EXPECT_FALSE(back->keeps(L(a, "opisthocranion").position));
}

/// A mirror-symmetric stand-in for a control mesh: the left half of the ICT
/// skin and its reflection, cut below the chin.
TriMesh symmetric_ict(const TriMesh& skin, double cut_y, std::vector<int>& mirror) {
  const double eps = 1e-6 * bounding_box(skin.V).diagonal();
  const int n = skin.num_vertices();
  std::vector<int> left_id(n, -1), right_id(n, -1);
  std::vector<Vec3> pos;
  for (int v = 0; v < n; ++v)
    if (skin.V(v, 0) >= -eps) {
      left_id[v] = int(pos.size());
      Vec3 p = skin.V.row(v).transpose();
      if (std::abs(p.x()) <= eps) p.x() = 0.0;
      pos.push_back(p);
    }
  for (int v = 0; v < n; ++v)
    if (skin.V(v, 0) > eps) {
      right_id[v] = int(pos.size());
      Vec3 p = skin.V.row(v).transpose();
      p.x() = -p.x();
      pos.push_back(p);
    } else if (left_id[v] >= 0) {
      right_id[v] = left_id[v];
    }
  std::vector<Eigen::Vector3i> faces;
  for (int f = 0; f < skin.num_faces(); ++f) {
    bool left = true, low = false;
    for (int k = 0; k < 3; ++k) left = left && left_id[skin.F(f, k)] >= 0, low = low || skin.V(skin.F(f, k), 1) < cut_y;
    if (!left || low) continue;
    faces.emplace_back(left_id[skin.F(f, 0)], left_id[skin.F(f, 1)], left_id[skin.F(f, 2)]);
    faces.emplace_back(right_id[skin.F(f, 0)], right_id[skin.F(f, 2)], right_id[skin.F(f, 1)]);
  }
  // Compact away unused vertices.
  std::vector<int> used(pos.size(), -1);
  TriMesh m;
  std::vector<Vec3> kept;
  for (auto& f : faces)
    for (int k = 0; k < 3; ++k) {
      if (used[f(k)] < 0) used[f(k)] = int(kept.size()), kept.push_back(pos[f(k)]);
      f(k) = used[f(k)];
    }
  m.V.resize(kept.size(), 3);
  for (size_t i = 0; i < kept.size(); ++i) m.V.row(i) = kept[i].transpose();
  m.F.resize(faces.size(), 3);
  for (size_t i = 0; i < faces.size(); ++i) m.F.row(i) = faces[i].transpose();
  mirror = mirror_by_reflection(m.V);
  return m;
}

TEST(Annotate, SymmetricIctStandIn) {
  HEADFORGE_REQUIRE_DATA(ict_dir, "ict/generic_neutral_mesh.obj");
  const IctHead ict = load_ict_head(ict_dir.parent_path());
  std::vector<int> mirror;
  const TriMesh control = symmetric_ict(ict.skin, -110.0, mirror);
  const Annotations a = annotate_generic_head(control, mirror, ict);
  check_annotations(control, a);
  // The stand-in is the ICT skin itself: every landmark taken from an ICT
  // vertex lands on it (midline points are placed on x = 0 where the ICT
  // midline vertices lie). The right half of the stand-in is the reflected
  // left half, and the ICT file is mirror-symmetric only to about 0.006 mm,
  // hence 0.02 mm.
  for (const Landmark& l : a.landmarks) {
    if (l.name == "stomion") continue;  // placed between the two inner-lip midpoints
    ASSERT_GE(l.ict_vertex, 0) << l.name;
    EXPECT_LT((ict.skin.V.row(l.ict_vertex).transpose() - l.position).norm(), 0.02) << l.name;
  }
  // Round trip through the file format keeps everything.
  const Annotations b = parse_annotations(annotations_to_json(a), "standin.json");
  validate_annotations(b, control, "standin.json");
  EXPECT_EQ(annotations_to_json(b), annotations_to_json(a));
  // The per-vertex correspondence of the ICT skin is exact on the ICT itself
  // (above the cut): closest points of the vertices are the vertices, up to
  // the 0.006 mm asymmetry of the file on the right half.
  const std::vector<SurfacePoint> corr = ict_correspondence(control, ict);
  ASSERT_EQ(int(corr.size()), ict.skin.num_vertices());
  for (int v = 0; v < ict.skin.num_vertices(); v += 97) {
    if (ict.skin.V(v, 1) <= -100.0) continue;
    EXPECT_LT((surface_position(control, corr[v]) - ict.skin.V.row(v).transpose()).norm(), 0.02) << v;
  }
}

TEST(Annotate, RejectsABadMirrorMap) {
  TriMesh m = test::icosahedron();
  std::vector<int> mirror(m.num_vertices(), 0);
  IctHead ict;
  EXPECT_THROW(annotate_generic_head(m, mirror, ict), InvalidInput);
}

// ------------------------------------------------------------------ committed asset

TEST(GenericHeadAsset, LoadsAndHoldsEveryAnnotation) {
  const auto dir = default_generic_head_dir();
  if (!std::filesystem::exists(dir / kAnnotationsFile) || !std::filesystem::exists(dir / kControlMeshFile))
    GTEST_SKIP() << "no generic head asset in " << dir;
  const GenericHead head = load_generic_head(dir);
  check_annotations(head.control, head.annotations);
  EXPECT_EQ(landmark_position(head, "pronasale"), head.annotations.find_landmark("pronasale")->position);
  EXPECT_THROW(landmark_position(head, "no_such_point"), InvalidInput);
  const RowMatX3d P = landmark_positions(head.control, head.annotations,
                                         head.annotations.find_landmark_set("multipie68")->landmarks);
  EXPECT_EQ(P.rows(), 68);
  // The file stays small enough to review and diff.
  EXPECT_LT(std::filesystem::file_size(dir / kAnnotationsFile), 1000000u);
}

TEST(GenericHeadAsset, AnnotationsAgreeWithTheIctHead) {
  const auto dir = default_generic_head_dir();
  if (!std::filesystem::exists(dir / kAnnotationsFile)) GTEST_SKIP() << "no generic head asset in " << dir;
  HEADFORGE_REQUIRE_DATA(ict_dir, "ict/generic_neutral_mesh.obj");
  const IctHead ict = load_ict_head(ict_dir.parent_path());
  const GenericHead head = load_generic_head(dir);
  // Landmarks carried by closest points sit within the control mesh's
  // fidelity bound (6 mm max distance of ICT vertices to the control mesh)
  // of the ICT vertex they came from. The midline profile points are found
  // again on the control mesh's own midline by their definitions; on flat
  // stretches (back of the head, nasal dorsum) the coarse mesh moves such an
  // extreme by up to about one edge (12 mm on the scalp).
  const LandmarkSet* profile = nullptr;
  for (const auto& s : head.annotations.landmark_sets)
    if (s.name == "midline_profile") profile = &s;
  ASSERT_NE(profile, nullptr);
  for (const Landmark& l : head.annotations.landmarks) {
    if (l.ict_vertex < 0) continue;
    const bool refound = std::count(profile->landmarks.begin(), profile->landmarks.end(), l.name) > 0;
    EXPECT_LT((ict.skin.V.row(l.ict_vertex).transpose() - l.position).norm(), refound ? 12.0 : 6.0)
        << l.name << " at " << l.position.transpose() << ", ICT " << ict.skin.V.row(l.ict_vertex);
  }
  // Regenerating from the ICT data gives the committed file.
  const Annotations again = annotate_generic_head(head.control, head.annotations.mirror, ict);
  EXPECT_EQ(annotations_to_json(again), annotations_to_json(head.annotations));
}

TEST(GenericHeadAsset, MissingFolderIsAnIoError) {
  EXPECT_THROW(load_generic_head("/nonexistent/generic"), IoError);
}

TEST(ShowGeneric, WritesTheViews) {
  const auto dir = default_generic_head_dir();
  if (!std::filesystem::exists(dir / kAnnotationsFile)) GTEST_SKIP() << "no generic head asset in " << dir;
  test::TempDir out;
  const test::CliRun r = test::run_cli("show-generic --size 300 -o " + out.path().string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* f : {"front.png", "side_left.png", "back.png", "three_quarter_left.png", "ear_left.png",
                        "face_front.png", "legend.png"})
    EXPECT_TRUE(std::filesystem::exists(out / f)) << f;
  test::TempDir bad;
  test::write_text(bad / kControlMeshFile, "ply\nformat ascii 1.0\nelement vertex 0\nend_header\n");
  const test::CliRun r2 = test::run_cli("show-generic --generic " + bad.path().string() + " -o " + out.path().string());
  EXPECT_EQ(r2.exit_code, 2) << r2.output;
}

}  // namespace
}  // namespace headforge::generic
