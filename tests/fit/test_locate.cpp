// Reading generic points off a fitted hierarchy (fit/locate.h): control
// vertices stay vertices, points on a level without details lie on that
// level's surface where the flat control triangle put them, the descent is
// exact where the scheme reproduces the data (planes), and the CLI agrees
// with the library.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <fstream>
#include <random>

#include "headforge/core/errors.h"
#include "headforge/core/geometry.h"
#include "headforge/core/mesh_index.h"
#include "headforge/fit/fit_scan.h"
#include "headforge/fit/locate.h"
#include "headforge/generic/generic_head.h"
#include "headforge/io/mesh_io.h"
#include "headforge/generic/ict_source.h"
#include "headforge/subdiv/hierarchy_io.h"
#include "headforge/subdiv/surface_target.h"
#include "helpers.h"

namespace headforge::fit {
namespace {

/// A hierarchy of `control` with details measured against a sphere of
/// radius 1.05 (non-zero details on every level).
subdiv::Hierarchy sphere_hierarchy(const TriMesh& control, int levels) {
  subdiv::ImplicitTarget::Options o;
  o.max_distance = 0.5;
  const subdiv::ImplicitTarget target([](const Eigen::Vector3d& p) { return p.norm() - 1.05; }, o);
  subdiv::HierarchyOptions ho;
  ho.levels = levels;
  return subdiv::build_hierarchy(control, target, ho).hierarchy;
}

/// The same hierarchy with every detail set to zero.
subdiv::Hierarchy without_details(subdiv::Hierarchy h) {
  for (Eigen::VectorXd& d : h.details) d.setZero();
  return h;
}

std::vector<GenericPoint> random_points(const TriMesh& m, int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::vector<GenericPoint> pts;
  for (int i = 0; i < n; ++i) {
    double a = U(rng), b = U(rng);
    if (a + b > 1) {
      a = 1 - a;
      b = 1 - b;
    }
    pts.push_back({"p" + std::to_string(i), static_cast<int>(U(rng) * m.num_faces()) % m.num_faces(),
                   Eigen::Vector3d(1 - a - b, a, b)});
  }
  return pts;
}

TEST(Locate, ControlVertexStaysThatVertex) {
  const TriMesh ico = test::icosahedron();
  const subdiv::Hierarchy h = sphere_hierarchy(ico, 3);
  std::vector<GenericPoint> pts;
  for (int f = 0; f < ico.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) pts.push_back({"", f, Eigen::Vector3d::Unit(k)});
  const TriMesh L3 = subdiv::hierarchy_level_mesh(h, 3);
  const auto located = locate(h, pts, 3);
  for (size_t i = 0; i < pts.size(); ++i) {
    const int v = ico.F(pts[i].face, static_cast<int>(i % 3));
    // The child face keeps the vertex as a corner with barycentric 1 …
    const int corner = static_cast<int>(i % 3);
    EXPECT_EQ(L3.F(located[i].level_face, 0), v);
    EXPECT_EQ(located[i].level_bary, Eigen::Vector3d::UnitX()) << corner;
    // … and the scheme interpolates (no level-0 details): the control position.
    EXPECT_EQ(located[i].position, h.V0.row(v).transpose());
  }
}

TEST(Locate, PlanarControlMeshIsReproducedExactly) {
  // Butterfly subdivision reproduces linear data on a regular lattice (the
  // new vertices of a regular planar grid are the edge midpoints): with zero
  // details, a located point is where the flat control triangle put it, to
  // rounding. Near the grid's corners the boundary rule bends around the
  // corner; a new vertex depends on two rings of its level, so the levels
  // 1, 2, 3 reach at most 2 + 1 + 0.5 control rings in from the boundary:
  // faces 4 or more rings in are exact.
  TriMesh g = test::grid(13);
  g.V.col(2) = 0.3 * g.V.col(0) - 0.2 * g.V.col(1);  // a tilted plane
  subdiv::Hierarchy h;
  {
    subdiv::ImplicitTarget::Options o;
    o.max_distance = 0.1;
    const subdiv::ImplicitTarget none([](const Eigen::Vector3d&) { return 1.0; }, o);  // no root: details 0
    subdiv::HierarchyOptions ho;
    ho.levels = 3;
    h = subdiv::build_hierarchy(g, none, ho).hierarchy;
  }
  for (const Eigen::VectorXd& d : h.details) EXPECT_EQ(d.cwiseAbs().maxCoeff(), 0.0);
  std::vector<GenericPoint> pts;
  for (const GenericPoint& p : random_points(g, 3000, 3)) {
    bool inner = true;
    for (int k = 0; k < 3; ++k) {
      const int v = g.F(p.face, k), i = v % 13, j = v / 13;
      inner = inner && i >= 4 && i <= 8 && j >= 4 && j <= 8;
    }
    if (inner) pts.push_back(p);
  }
  ASSERT_GT(pts.size(), 100u);
  for (int level = 0; level <= 3; ++level) {
    const auto located = locate(h, pts, level);
    for (size_t i = 0; i < pts.size(); ++i) {
      const Eigen::Vector3d expect = pts[i].bary[0] * g.V.row(g.F(pts[i].face, 0)).transpose() +
                                     pts[i].bary[1] * g.V.row(g.F(pts[i].face, 1)).transpose() +
                                     pts[i].bary[2] * g.V.row(g.F(pts[i].face, 2)).transpose();
      // 1e-12: a few roundings of coordinates of order 1.
      EXPECT_LT((located[i].position - expect).norm(), 1e-12) << "level " << level;
    }
  }
}

TEST(Locate, EdgeMidpointIsTheNewVertex) {
  const TriMesh ico = test::icosahedron();
  const subdiv::Hierarchy h = sphere_hierarchy(ico, 2);
  const TriMesh L1 = subdiv::hierarchy_level_mesh(h, 1);
  const std::vector<GenericPoint> pts = {{"m", 4, Eigen::Vector3d(0.5, 0.5, 0.0)}};
  const auto q = locate(h, pts, 1)[0];
  // Midpoint of edge F(4,0)–F(4,1): corner 0 child with barycentrics (0, 1, 0),
  // i.e. the new vertex m_0 of that edge, displaced by its detail.
  EXPECT_EQ(q.level_face, 4 * 4 + 0);
  EXPECT_EQ(q.level_bary, Eigen::Vector3d::UnitY());
  EXPECT_GE(L1.F(q.level_face, 1), ico.num_vertices());
  EXPECT_EQ(q.position, L1.V.row(L1.F(q.level_face, 1)).transpose());
}

TEST(Locate, PointsLieOnTheLevelSurface) {
  // On a curved mesh with and without details, the located point is on the
  // level's surface (distance to the level mesh at rounding level) and at
  // the same relative place: the descent keeps the point inside its face.
  const TriMesh ico = test::icosahedron();
  const subdiv::Hierarchy with = sphere_hierarchy(ico, 3), without = without_details(with);
  const auto pts = random_points(ico, 300, 9);
  for (const subdiv::Hierarchy* h : {&with, &without}) {
    const MeshIndex index(subdiv::hierarchy_level_mesh(*h, 3));
    const auto located = locate(*h, pts, 3);
    for (const LocatedPoint& p : located) {
      EXPECT_LT(index.closest_point(p.position).distance, 1e-12);
      EXPECT_GE(p.level_bary.minCoeff(), 0.0);
      EXPECT_NEAR(p.level_bary.sum(), 1.0, 1e-12);
      EXPECT_EQ(p.level_face >> 6, p.face);  // 3 levels of 4 children: face · 64 + child
    }
  }
  // With sphere details the located points lie between the control
  // vertices' radius 1 (no level-0 details) and the target's 1.05; flat
  // level-3 triangles (edges ≈ 0.14) sag by less than 0.003 inside that.
  for (const LocatedPoint& p : locate(with, pts, 3)) {
    EXPECT_GT(p.position.norm(), 1.0 - 0.01);
    EXPECT_LT(p.position.norm(), 1.05 + 0.01);
  }
}

// ascend_to_control inverts descend_to_level: random control points taken
// down 1–4 levels and back land where they started (to rounding), and a
// level point taken up and down again stays on its face.
TEST(Locate, AscendInvertsDescend) {
  const TriMesh ico = test::icosahedron();
  std::vector<GenericPoint> pts = random_points(ico, 500, 21);
  // Corners, edge midpoints and points on edges, where closest points often
  // land (the descent's b_k = 1/2 case included).
  for (int f = 0; f < ico.num_faces(); ++f)
    for (const Eigen::Vector3d& b : {Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(0.5, 0.5, 0),
                                     Eigen::Vector3d(0, 0.5, 0.5), Eigen::Vector3d(0.25, 0, 0.75),
                                     Eigen::Vector3d(0.5, 0.25, 0.25)})
      pts.push_back({"e", f, b});
  for (int levels = 1; levels <= 4; ++levels) {
    double worst = 0.0;
    for (const GenericPoint& p : pts) {
      const auto [lf, lb] = descend_to_level(p.face, p.bary, levels);
      const auto [f, b] = ascend_to_control(lf, lb, levels);
      EXPECT_EQ(f, p.face);
      worst = std::max(worst, (b - p.bary).cwiseAbs().maxCoeff());
      const auto [lf2, lb2] = descend_to_level(f, b, levels);
      EXPECT_EQ(lf2, lf);
      EXPECT_LT((lb2 - lb).cwiseAbs().maxCoeff(), 1e-9);
    }
    EXPECT_LT(worst, 1e-12) << levels << " levels";
  }
  EXPECT_THROW(ascend_to_control(-1, Eigen::Vector3d(1, 0, 0), 1), InvalidInput);
}

// The ICT correspondence read off the generic's own hierarchy on the ICT
// neutral (ict_points_on_level) puts each ICT vertex, read back at the
// finest level with locate(), onto the neutral's vertex to within the
// distance of the vertex from that level's surface, which the control-level
// correspondence (closest points on the flat control triangles) does not.
TEST(Locate, IctPointsOnLevelLandOnTheNeutralVertices) {
  HEADFORGE_REQUIRE_DATA(ict_dir, "ict");
  const generic::GenericHead head = generic::load_generic_head();
  const generic::IctHead ict = generic::load_ict_head(ict_dir);
  const int levels = 2;
  const std::vector<GenericPoint> flat = ict_points(head.control, ict);
  const std::vector<GenericPoint> refined = ict_points_on_level(head.control, ict, levels);
  ASSERT_EQ(refined.size(), static_cast<size_t>(ict.skin.num_vertices()));
  // The same hierarchy the function builds, to read both back.
  subdiv::SurfaceTarget::Options so;
  so.max_distance = FitOptions{}.detail_max_distance * bounding_box(ict.skin.V).diagonal();
  subdiv::HierarchyOptions ho;
  ho.levels = levels;
  const subdiv::Hierarchy h = subdiv::build_hierarchy(head.control, subdiv::SurfaceTarget(ict.skin, so), ho).hierarchy;
  const auto on_flat = locate(h, flat), on_refined = locate(h, refined);
  // Over the ICT face vertices the control mesh represents (within 2 mm of it).
  const auto on_control = locate_on_control(head.control, flat);
  double e_flat = 0.0, e_refined = 0.0;
  int n = 0;
  constexpr int kIctFaceVertices = 9409;  // the ICT face part, vertices 0..9408
  for (int i = 0; i < kIctFaceVertices; ++i) {
    const Eigen::Vector3d t = ict.skin.V.row(i).transpose();
    if ((on_control[static_cast<size_t>(i)].position - t).norm() > 2.0) continue;
    e_flat += (on_flat[static_cast<size_t>(i)].position - t).norm();
    e_refined += (on_refined[static_cast<size_t>(i)].position - t).norm();
    ++n;
  }
  e_flat /= n;
  e_refined /= n;
  std::printf("ICT face vertices read at level %d of the generic on the neutral (%d vertices): flat %.3f mm, "
              "refined %.3f mm\n", levels, n, e_flat, e_refined);
  // Measured: flat 0.271 mm, refined 0.094 mm over 8,736 vertices (the rest
  // is how far the ICT vertices lie from level 2's surface). Half the flat
  // error fails if the points are not carried back to the right control
  // triangles.
  EXPECT_LT(e_refined, 0.5 * e_flat);
}

TEST(Locate, RejectsBadInput) {
  const TriMesh ico = test::icosahedron();
  const subdiv::Hierarchy h = sphere_hierarchy(ico, 1);
  EXPECT_THROW(locate(h, {{"x", 20, Eigen::Vector3d(1, 0, 0)}}), InvalidInput);
  EXPECT_THROW(locate(h, {{"x", 0, Eigen::Vector3d(1, 0, 0)}}, 2), InvalidInput);
  EXPECT_THROW(parse_generic_points("{\"points\": [{\"face\": 1, \"bary\": [0.5, 0.6, 0]}]}", "p.json"), InvalidInput);
  EXPECT_THROW(parse_generic_points("{\"points\": [{\"bary\": [1, 0, 0]}]}", "p.json"), InvalidInput);
  EXPECT_THROW(parse_generic_points("[]", "p.json"), InvalidInput);
  const auto ok = parse_generic_points("{\"points\": [{\"name\": \"a\", \"face\": 3, \"bary\": [0.25, 0.25, 0.5]}]}", "p");
  ASSERT_EQ(ok.size(), 1u);
  EXPECT_EQ(ok[0].name, "a");
  EXPECT_EQ(ok[0].face, 3);
}

TEST(LocateCli, AgreesWithTheLibrary) {
  const TriMesh ico = test::icosahedron();
  const subdiv::Hierarchy h = sphere_hierarchy(ico, 2);
  test::TempDir dir;
  subdiv::write_hierarchy(h, dir / "hierarchy.hfh");
  const auto pts = random_points(ico, 20, 4);
  test::write_text(dir / "points.json", generic_points_to_json(pts));
  const auto run = test::run_cli("locate " + dir.path().string() + " --points " + (dir / "points.json").string() +
                                 " -o " + (dir / "out.json").string() + " --level 1");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  std::ifstream in(dir / "out.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["level"], 1);
  const auto lib = locate(h, pts, 1);
  ASSERT_EQ(j["points"].size(), lib.size());
  for (size_t i = 0; i < lib.size(); ++i)
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(j["points"][i]["position"][k].get<double>(), lib[i].position[k], 1e-12);
  // Level beyond the hierarchy: bad input.
  EXPECT_EQ(test::run_cli("locate " + dir.path().string() + " --points " + (dir / "points.json").string() + " -o " +
                          (dir / "o2.json").string() + " --level 3")
                .exit_code,
            2);
  // A folder without a fit: bad input.
  test::TempDir empty;
  EXPECT_EQ(test::run_cli("locate " + empty.path().string() + " --points landmarks -o " + (dir / "o3.json").string())
                .exit_code,
            2);
}

// `locate --points ict` defines the ICT points on the level it reads
// (fit::ict_points_on_level): on the generic's own hierarchy on the ICT
// neutral the CLI gives the library's positions.
TEST(LocateCli, IctPointsOnTheLevelRead) {
  HEADFORGE_REQUIRE_DATA(ict_dir, "ict");
  const generic::GenericHead head = generic::load_generic_head();
  const generic::IctHead ict = generic::load_ict_head(ict_dir);
  subdiv::SurfaceTarget::Options so;
  so.max_distance = FitOptions{}.detail_max_distance * bounding_box(ict.skin.V).diagonal();
  subdiv::HierarchyOptions ho;
  ho.levels = 2;
  const subdiv::Hierarchy h = subdiv::build_hierarchy(head.control, subdiv::SurfaceTarget(ict.skin, so), ho).hierarchy;
  test::TempDir dir;
  subdiv::write_hierarchy(h, dir / "hierarchy.hfh");
  const auto run = test::run_cli("locate " + dir.path().string() + " --points ict --ict " + ict_dir.string() + " -o " +
                                 (dir / "out.json").string() + " --level 1");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  std::ifstream in(dir / "out.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  const auto lib = locate(h, ict_points_on_level(head.control, ict, 1), 1);
  ASSERT_EQ(j["points"].size(), lib.size());
  double worst = 0.0;
  for (size_t i = 0; i < lib.size(); ++i)
    for (int k = 0; k < 3; ++k)
      worst = std::max(worst, std::abs(j["points"][i]["position"][k].get<double>() - lib[i].position[k]));
  EXPECT_LT(worst, 1e-9);  // the JSON's number formatting
  // Without the ICT folder: bad input.
  EXPECT_EQ(test::run_cli("locate " + dir.path().string() + " --points ict -o " + (dir / "o.json").string()).exit_code, 2);
}

TEST(LocateCli, LandmarksOnTheUnfittedGenericHead) {
  // A "fit" that is the generic control mesh itself: every landmark comes
  // back at its annotated position.
  const generic::GenericHead head = generic::load_generic_head();
  test::TempDir dir;
  io::write_mesh(head.control, dir / "control.ply");
  const auto run =
      test::run_cli("locate " + dir.path().string() + " --points landmarks -o " + (dir / "out.json").string());
  ASSERT_EQ(run.exit_code, 0) << run.output;
  std::ifstream in(dir / "out.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  ASSERT_EQ(j["points"].size(), head.annotations.landmarks.size());
  for (size_t i = 0; i < head.annotations.landmarks.size(); ++i) {
    const generic::Landmark& l = head.annotations.landmarks[i];
    EXPECT_EQ(j["points"][i]["name"], l.name);
    // 1e-6 mm: the PLY writer's precision and the stored positions' rounding.
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(j["points"][i]["position"][k].get<double>(), l.position[k], 1e-6);
  }
}

}  // namespace
}  // namespace headforge::fit
