// Modified Butterfly subdivision: interpolation, cubic reproduction, rule
// consistency, convergence without flips or self-intersections, creases, and
// agreement with OpenMesh 9's ModifiedButterflyT.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <random>

#include "headforge/core/build_paths.h"
#include "headforge/core/errors.h"
#include "headforge/core/geometry.h"
#include "headforge/generic/ict_source.h"
#include "headforge/io/mesh_io.h"
#include "headforge/subdiv/butterfly.h"
#include "subdiv/fixtures.h"

namespace headforge::subdiv {
namespace {

using test::count_self_intersections;
using test::count_flipped_children;

double cubic(double x, double y) {
  return 0.7 - y + x * x + 0.3 * x * x * x - 0.2 * x * x * y + 0.5 * x * y * y + 0.1 * y * y * y - 0.4 * x * y;
}

TEST(Butterfly, InterpolatesAndKeepsNumbering) {
  const TriMesh m = test::irregular_closed_mesh();
  ButterflySubdivider s(m.F, m.num_vertices(), 3);
  RowMatX3d V = m.V;
  for (int i = 0; i < 3; ++i) {
    RowMatX3d next;
    s.step(i, V, next);
    ASSERT_EQ(next.rows(), s.num_vertices(i + 1));
    EXPECT_EQ(next.rows(), s.num_vertices(i) + s.topology(i).num_edges());
    EXPECT_EQ(s.faces(i + 1).rows(), 4 * s.faces(i).rows());
    // Old vertices are kept bit for bit.
    EXPECT_EQ((next.topRows(V.rows()) - V).cwiseAbs().maxCoeff(), 0.0);
    V = next;
  }
  // The finest level is again a closed manifold with consistent orientation,
  // and every new vertex is adjacent to both ends of its parent edge.
  const Topology t3 = build_topology(s.faces(3), s.num_vertices(3));
  EXPECT_TRUE(t3.is_closed_manifold());
  EXPECT_EQ(t3.inconsistently_oriented_edges, 0);
  const int nv2 = s.num_vertices(2);
  for (int v = nv2; v < s.num_vertices(3); v += 97) {
    const auto pe = s.parent_edge(3, v);
    EXPECT_GE(t3.find_edge(v, pe[0]), 0);
    EXPECT_GE(t3.find_edge(v, pe[1]), 0);
  }
}

TEST(Butterfly, StencilsArePartitionsOfUnity) {
  // Every rule (regular, K = 3..8, averaged, boundary four-point with
  // ghosts, reflected wings, tension) must be affine invariant.
  const TriMesh closed = test::irregular_closed_mesh();
  const TriMesh open = test::cut_open(closed, 0.4);
  for (const TriMesh* m : {&closed, &open})
    for (double w : {0.0, 0.03, -0.02}) {
      ButterflyOptions o;
      o.tension = w;
      ButterflySubdivider s(m->F, m->num_vertices(), 2, o);
      for (int i = 0; i < 2; ++i) {
        const SparseRows& st = s.level(i).stencils;
        double worst = 0.0;
        for (int r = 0; r < st.rows(); ++r) {
          double sum = 0.0;
          for (int k = st.offsets[r]; k < st.offsets[r + 1]; ++k) sum += st.weights[k];
          worst = std::max(worst, std::abs(sum - 1.0));
        }
        EXPECT_LT(worst, 1e-14) << "w = " << w << " level " << i;
      }
    }
}

double quartic(double x, double y) { return cubic(x, y) + 2.0 * x * x * x * x - x * x * y * y; }

/// Largest height error of new vertices (levels 1 and 2) whose stencils reach
/// only vertices that are themselves exact, on a regular grid displaced by
/// `height`; also returns the in-plane error and the number checked.
template <class Height>
std::array<double, 3> grid_reproduction_error(Height height, double w) {
  const int n = 14;
  TriMesh g = test::grid(n);
  for (int v = 0; v < g.num_vertices(); ++v) g.V(v, 2) = height(g.V(v, 0), g.V(v, 1));
  ButterflyOptions o;
  o.tension = w;
  ButterflySubdivider s(g.F, g.num_vertices(), 2, o);
  RowMatX3d V = g.V;
  std::vector<char> exact(g.num_vertices(), 1);
  double worst = 0.0, worst_xy = 0.0;
  int checked = 0;
  for (int i = 0; i < 2; ++i) {
    const LevelTopology& t = s.topology(i);
    const SparseRows& st = s.level(i).stencils;
    RowMatX3d next;
    s.step(i, V, next);
    std::vector<char> next_exact(next.rows(), 0);
    std::copy(exact.begin(), exact.end(), next_exact.begin());
    for (int e = 0; e < t.num_edges(); ++e) {
      const int a = t.edges[e][0], b = t.edges[e][1];
      if (t.cut_count[a] || t.cut_count[b]) continue;  // the border rule is only affine
      bool ok = true;
      for (int k = st.offsets[e]; k < st.offsets[e + 1]; ++k) ok &= exact[st.cols[k]] != 0;
      if (!ok) continue;
      next_exact[t.num_vertices + e] = 1;
      const Eigen::RowVector3d p = next.row(t.num_vertices + e);
      const Eigen::RowVector3d mid = 0.5 * (V.row(a) + V.row(b));
      worst_xy = std::max(worst_xy, (p.head<2>() - mid.head<2>()).norm());
      worst = std::max(worst, std::abs(p(2) - height(p(0), p(1))));
      ++checked;
    }
    V = next;
    exact = next_exact;
  }
  return {worst, worst_xy, static_cast<double>(checked)};
}

TEST(Butterfly, ReproducesCubicsOnRegularGridAwayFromBorder) {
  // A regular grid displaced by a cubic height field: the butterfly
  // reproduces cubic polynomials (the tension term is a fourth difference,
  // so this holds for any w), so every new vertex whose stencil reaches only
  // exact vertices lies exactly on the height field.
  for (double w : {0.0, 0.05}) {
    const auto c = grid_reproduction_error(cubic, w);
    EXPECT_GT(c[2], 300);
    EXPECT_LT(c[0], 1e-13) << "cubic not reproduced, w = " << w;
    EXPECT_LT(c[1], 1e-14) << "linear precision, w = " << w;
    // The check is sharp: a quartic is not reproduced.
    EXPECT_GT(grid_reproduction_error(quartic, w)[0], 1e-5) << "w = " << w;
  }
}

TEST(Butterfly, PlanarMeshesStayPlanarWithBoundaries) {
  TriMesh g = test::grid(9);
  ButterflyOptions o;
  o.tension = 0.02;
  const TriMesh r = butterfly_subdivide(g, 3, o);
  EXPECT_EQ(r.V.col(2).cwiseAbs().maxCoeff(), 0.0);
  // Straight borders stay straight away from the corners (the four-point
  // rule reproduces lines; at a 90° corner the curve rounds off).
  int on_border = 0;
  for (int v = 0; v < r.num_vertices(); ++v)
    if (r.V(v, 0) > 0.3 && r.V(v, 0) < 0.7 && std::abs(r.V(v, 1)) < 0.01) {
      EXPECT_EQ(r.V(v, 1), 0.0);
      ++on_border;
    }
  EXPECT_GE(on_border, 24);
}

TEST(Butterfly, IcosahedronConvergesWithoutFlipsOrSelfIntersections) {
  const TriMesh ico = test::icosahedron();
  ButterflySubdivider s(ico.F, ico.num_vertices(), 4);
  RowMatX3d V = ico.V;
  double prev_move = 0.0;
  for (int i = 0; i < 4; ++i) {
    RowMatX3d next;
    s.step(i, V, next);
    const double min_cosine = test::child_parent_normal_cosines(s, i, V, next).minCoeff();
    EXPECT_GT(min_cosine, 0.5) << "a child face turned against its parent at level " << i + 1;
    TriMesh fine{};
    fine.V = next;
    fine.F = s.faces(i + 1);
    EXPECT_EQ(count_self_intersections(fine), 0) << "level " << i + 1;
    // Convergence: new vertices move off their parent edge's midpoint by an
    // amount that shrinks geometrically (about 1/4 per level on smooth parts).
    const LevelTopology& t = s.topology(i);
    double move = 0.0;
    for (int e = 0; e < t.num_edges(); ++e)
      move = std::max(move,
                      (next.row(t.num_vertices + e) - 0.5 * (V.row(t.edges[e][0]) + V.row(t.edges[e][1]))).norm());
    if (i > 0) {
      EXPECT_LT(move, 0.55 * prev_move) << "level " << i + 1;
    }
    prev_move = move;
    // Stays close to the unit sphere the icosahedron is inscribed in.
    const Eigen::VectorXd r = next.rowwise().norm();
    EXPECT_GT(r.minCoeff(), 0.79);
    EXPECT_LT(r.maxCoeff(), 1.01);
    V = next;
  }
}

TEST(Butterfly, IrregularMeshHasNoFlipsOrSelfIntersectionsUpToLevel4) {
  const TriMesh m = test::irregular_closed_mesh();
  ButterflySubdivider s(m.F, m.num_vertices(), 4);
  RowMatX3d V = m.V;
  for (int i = 0; i < 4; ++i) {
    RowMatX3d next;
    s.step(i, V, next);
    EXPECT_EQ(count_flipped_children(s, i, V, next), 0) << "level " << i + 1;
    if (i < 3) {
      TriMesh fine{};
      fine.V = next;
      fine.F = s.faces(i + 1);
      EXPECT_EQ(count_self_intersections(fine), 0) << "level " << i + 1;  // level 4 below (slow)
    }
    V = next;
  }
  if (!test::sanitized_build()) {
    TriMesh l4{};
    l4.V = V;
    l4.F = s.faces(4);
    EXPECT_EQ(count_self_intersections(l4), 0) << "level 4";
  }
}

TEST(Butterfly, CreaseCurvesFollowTheFourPointRule) {
  // Mark a closed loop of edges on a sphere as a crease: its refinement must
  // be the 1-D four-point curve of the loop's vertices.
  const TriMesh m = test::icosphere(2);
  const Topology topo = build_topology(m);
  // The loop: the boundary of the two-ring disc around vertex 0, found as
  // the cycle of edges that separate disc faces from the other faces.
  std::vector<char> in_disc(m.num_vertices(), 0);
  in_disc[0] = 1;
  for (const int* p = topo.ring_begin(0); p != topo.ring_end(0); ++p) in_disc[*p] = 1;
  std::vector<char> face_in(m.num_faces(), 0);
  for (int f = 0; f < m.num_faces(); ++f) {
    bool touches = false;
    for (int k = 0; k < 3; ++k) touches |= in_disc[m.F(f, k)] != 0;
    face_in[f] = touches;
  }
  std::unordered_map<int, int> next_on_loop;  // oriented boundary of the disc faces
  for (int e = 0; e < static_cast<int>(topo.edges.size()); ++e) {
    const int f0 = topo.edge_faces[e][0], f1 = topo.edge_faces[e][1];
    if (face_in[f0] == face_in[f1]) continue;
    const int fin = face_in[f0] ? f0 : f1;
    for (int k = 0; k < 3; ++k)
      if (topo.face_edges(fin, k) == e) next_on_loop[m.F(fin, k)] = m.F(fin, (k + 1) % 3);
  }
  std::vector<int> loop;
  int cur = next_on_loop.begin()->first;
  const int start = cur;
  for (size_t guard = 0; guard <= next_on_loop.size(); ++guard) {
    loop.push_back(cur);
    cur = next_on_loop.at(cur);
    if (cur == start) break;
  }
  ASSERT_EQ(loop.size(), next_on_loop.size());
  ASSERT_GE(loop.size(), 8u);
  ButterflyOptions o;
  for (size_t i = 0; i < loop.size(); ++i) o.creases.push_back({loop[i], loop[(i + 1) % loop.size()]});
  ButterflySubdivider s(m.F, m.num_vertices(), 3, o);
  RowMatX3d V = s.subdivide(m.V);

  // Reference: the periodic four-point scheme on the loop polygon.
  std::vector<Eigen::RowVector3d> curve;
  for (int v : loop) curve.push_back(m.V.row(v));
  std::vector<int> ids = loop;  // our vertex index of each curve point
  for (int level = 0; level < 3; ++level) {
    const LevelTopology& t = s.topology(level);
    std::vector<Eigen::RowVector3d> c2;
    std::vector<int> ids2;
    const int n = static_cast<int>(curve.size());
    for (int i = 0; i < n; ++i) {
      c2.push_back(curve[i]);
      ids2.push_back(ids[i]);
      const Eigen::RowVector3d p = 9.0 / 16.0 * (curve[i] + curve[(i + 1) % n]) -
                                   1.0 / 16.0 * (curve[(i + n - 1) % n] + curve[(i + 2) % n]);
      c2.push_back(p);
      int e = -1;
      for (int k = 0; k < t.num_edges() && e < 0; ++k)
        if ((t.edges[k][0] == ids[i] && t.edges[k][1] == ids[(i + 1) % n]) ||
            (t.edges[k][1] == ids[i] && t.edges[k][0] == ids[(i + 1) % n]))
          e = k;
      ASSERT_GE(e, 0);
      ids2.push_back(t.num_vertices + e);
    }
    curve = c2;
    ids = ids2;
  }
  double worst = 0.0;
  for (size_t i = 0; i < curve.size(); ++i) worst = std::max(worst, (V.row(ids[i]) - curve[i]).norm());
  EXPECT_LT(worst, 1e-14);
  // And the crease makes a difference to the surface next to it.
  const RowMatX3d smooth = ButterflySubdivider(m.F, m.num_vertices(), 3).subdivide(m.V);
  EXPECT_GT((smooth - V).rowwise().norm().maxCoeff(), 1e-3);
}

TEST(Butterfly, RejectsNonManifoldInput) {
  TriMesh m;
  m.V.resize(5, 3);
  m.V.setRandom();
  m.F.resize(3, 3);
  m.F << 0, 1, 2, 1, 0, 3, 0, 1, 4;  // edge (0,1) in three faces
  EXPECT_THROW(ButterflySubdivider(m.F, 5, 1), InvalidInput);
  m.F.resize(2, 3);
  m.F << 0, 1, 2, 0, 1, 3;  // inconsistent orientation
  EXPECT_THROW(ButterflySubdivider(m.F, 5, 1), InvalidInput);
  m.F.resize(1, 3);
  m.F << 0, 1, 1;
  EXPECT_THROW(ButterflySubdivider(m.F, 5, 1), InvalidInput);
  ButterflyOptions o;
  o.creases = {{2, 4}};
  m.F << 0, 1, 2;
  EXPECT_THROW(ButterflySubdivider(m.F, 5, 1, o), InvalidInput);
  EXPECT_THROW(ButterflySubdivider(m.F, 5, -1), InvalidInput);
}

TEST(Butterfly, StepOperatorMatchesStencils) {
  const TriMesh m = test::irregular_closed_mesh();
  ButterflySubdivider s(m.F, m.num_vertices(), 2);
  const auto S0 = s.step_operator(0);
  RowMatX3d a;
  s.step(0, m.V, a);
  const RowMatX3d b = S0 * m.V;
  EXPECT_LT((a - b).cwiseAbs().maxCoeff(), 1e-15);
  // Any number of columns goes through the same operator.
  Eigen::MatrixXd values(m.num_vertices(), 5);
  values.setRandom();
  EXPECT_LT((s.step(0, values) - Eigen::MatrixXd(S0 * values)).cwiseAbs().maxCoeff(), 1e-14);
}

// ---- the one-shot path (butterfly_subdivide) against the precomputed levels ----

TEST(Butterfly, LevelZeroNumberingIsTheCoreTopologys) {
  // Level-0 edge e is edge e of core/topology.h (the hierarchy files and
  // parent_edge rely on this numbering), with the same valences.
  for (const TriMesh& m : {test::irregular_closed_mesh(), test::cut_open(test::irregular_closed_mesh(), 0.4)}) {
    const LevelTopology t = build_level_topology(m.F, m.num_vertices());
    const Topology core = build_topology(m);
    ASSERT_EQ(t.edges, core.edges);
    for (int f = 0; f < m.num_faces(); ++f)
      for (int k = 0; k < 3; ++k) EXPECT_EQ(t.halfedge_edge[3 * f + k], core.face_edges(f, k));
    for (int v = 0; v < m.num_vertices(); ++v) {
      EXPECT_EQ(t.valence[v], core.valence(v));
      EXPECT_EQ(t.is_boundary_vertex(v), core.vertex_is_boundary[v] != 0);
    }
    for (int h = 0; h < 3 * m.num_faces(); ++h) {
      if (t.twin[h] < 0) continue;
      EXPECT_EQ(t.twin[t.twin[h]], h);
      EXPECT_EQ(t.from(t.twin[h]), t.to(h));
    }
  }
}

TEST(Butterfly, OneShotEqualsThePrecomputedLevels) {
  // butterfly_subdivide evaluates the rules straight from the connectivity
  // (no stencil rows) and refines the connectivity in place; it must give
  // the faces of ButterflySubdivider exactly and the same positions up to
  // the order of summation: the weights are the same, terms of a repeated
  // vertex are added one by one instead of merged first, which moves a
  // coordinate by a few ulps of the mesh's extent (bound: 1e-14 of the
  // bounding-box diagonal).
  const TriMesh closed = test::irregular_closed_mesh();
  std::vector<std::pair<TriMesh, ButterflyOptions>> cases;
  cases.push_back({closed, {}});
  cases.push_back({test::cut_open(closed, 0.4), {}});
  ButterflyOptions tensioned;
  tensioned.tension = 0.03;
  cases.push_back({test::grid(7), tensioned});
  cases.push_back({test::cut_open(test::icosphere(1), 0.2), tensioned});
  ButterflyOptions creased;
  const Topology ct = build_topology(closed);
  for (int e = 0; e < static_cast<int>(ct.edges.size()); e += 7) creased.creases.push_back(ct.edges[e]);
  cases.push_back({closed, creased});
  const auto head = headforge::core::source_dir() / "assets" / "generic_head" / "control_mesh.ply";
  if (std::filesystem::exists(head)) cases.push_back({io::read_mesh(head), {}});
  for (size_t c = 0; c < cases.size(); ++c) {
    const TriMesh& m = cases[c].first;
    const ButterflyOptions& o = cases[c].second;
    const double diag = bounding_box(m.V).diagonal();
    for (int levels = 0; levels <= 3; ++levels) {
      const TriMesh one = butterfly_subdivide(m, levels, o);
      const ButterflySubdivider s(m.F, m.num_vertices(), levels, o);
      ASSERT_EQ(one.F, s.faces(levels)) << "case " << c << " levels " << levels;
      const RowMatX3d V = s.subdivide(m.V);
      ASSERT_EQ(one.V.rows(), V.rows());
      EXPECT_LE((one.V - V).cwiseAbs().maxCoeff(), 1e-14 * diag) << "case " << c << " levels " << levels;
      EXPECT_EQ((one.V.topRows(m.num_vertices()) - m.V).cwiseAbs().maxCoeff(), 0.0);  // interpolation
    }
  }
}

TEST(Butterfly, OneShotCarriesAttributesWithThePositionRules) {
  TriMesh m = test::cut_open(test::irregular_closed_mesh(), 0.4);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  m.C.resize(m.num_vertices(), 3);
  for (int i = 0; i < m.C.size(); ++i) m.C.data()[i] = u(rng);
  Eigen::VectorXd q(m.num_vertices());
  for (int i = 0; i < q.size(); ++i) q[i] = u(rng);
  m.vertex_scalars["quality"] = q;
  m.UV = m.V.leftCols(2);  // a planar layout over the same connectivity
  m.FUV = m.F;
  const SubdividedMesh r = butterfly_subdivide_with_attributes(m, 2);
  const ButterflySubdivider s(m.F, m.num_vertices(), 2);
  Eigen::MatrixXd C = m.C, Q = q, UV = m.UV;
  for (int i = 0; i < 2; ++i) {
    C = s.step(i, C);
    Q = s.step(i, Q);
    UV = s.step(i, UV);
  }
  // Same rules, summation order aside (see OneShotEqualsThePrecomputedLevels);
  // values are O(1) here.
  EXPECT_LE((r.mesh.C - C.cwiseMax(0.0).cwiseMin(1.0)).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_LE((r.mesh.vertex_scalars.at("quality") - Q.col(0)).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_TRUE(r.texcoords_kept);
  EXPECT_EQ(r.mesh.FUV, s.faces(2));
  EXPECT_LE((r.mesh.UV - UV).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_LE((r.mesh.V - s.subdivide(m.V)).cwiseAbs().maxCoeff(), 1e-14 * bounding_box(m.V).diagonal());
}

TEST(Butterfly, OneShotRejectsWhatTheSubdividerRejects) {
  TriMesh m;
  m.V.setRandom(5, 3);
  auto both_throw = [&](const ButterflyOptions& o = {}) {
    EXPECT_THROW(butterfly_subdivide(m, 2, o), InvalidInput);
    EXPECT_THROW(ButterflySubdivider(m.F, m.num_vertices(), 2, o), InvalidInput);
  };
  m.F.resize(3, 3);
  m.F << 0, 1, 2, 1, 0, 3, 0, 1, 4;  // edge (0,1) in three faces
  both_throw();
  m.F.resize(2, 3);
  m.F << 0, 1, 2, 0, 1, 3;  // inconsistent orientation
  both_throw();
  m.F << 0, 1, 2, 0, 3, 4;  // two fans at vertex 0
  both_throw();
  m.F.resize(1, 3);
  m.F << 0, 1, 5;  // index out of range
  both_throw();
  m.F << 0, 1, 1;
  both_throw();
  ButterflyOptions o;
  o.creases = {{2, 4}};
  m.F << 0, 1, 2;
  both_throw(o);
  o.tension = std::nan("");
  o.creases.clear();
  both_throw(o);
  EXPECT_THROW(butterfly_subdivide(m, -1), InvalidInput);
  // Isolated vertices are carried through.
  const TriMesh r = butterfly_subdivide(m, 2);
  EXPECT_EQ(r.num_vertices(), 5 + 3 + 9);
  EXPECT_EQ(r.V.row(4), m.V.row(4));
}

// ---- agreement with OpenMesh 9 ModifiedButterflyT ----

void expect_matches_openmesh(const TriMesh& m, int levels, double tol_rel) {
  ButterflySubdivider s(m.F, m.num_vertices(), levels);
  const std::vector<RowMatX3d> om = test::openmesh_butterfly_levels(m, s, levels);
  const double diag = bounding_box(m.V).diagonal();
  RowMatX3d V = m.V;
  for (int i = 0; i < levels; ++i) {
    RowMatX3d next;
    s.step(i, V, next);
    ASSERT_EQ(om[i].rows(), next.rows());
    ASSERT_FALSE(om[i].hasNaN()) << "a vertex could not be matched at level " << i + 1;
    const double err = (om[i] - next).rowwise().norm().maxCoeff();
    EXPECT_LT(err, tol_rel * diag) << "level " << i + 1;
    V = next;
  }
}

TEST(ButterflyVsOpenMesh, Icosahedron) { expect_matches_openmesh(test::icosahedron(), 3, 1e-10); }
TEST(ButterflyVsOpenMesh, Tetrahedron) { expect_matches_openmesh(test::tetrahedron(), 3, 1e-10); }
TEST(ButterflyVsOpenMesh, Octahedron) { expect_matches_openmesh(test::octahedron(), 3, 1e-10); }

TEST(ButterflyVsOpenMesh, ClosedMeshWithValences3To8) {
  const TriMesh m = test::irregular_closed_mesh();
  const auto val = test::valences_present(m);
  for (int k : {3, 4, 5, 6, 7, 8}) EXPECT_TRUE(val.count(k)) << "fixture lacks valence " << k;
  expect_matches_openmesh(m, 3, 1e-10);
}

TEST(ButterflyVsOpenMesh, OpenMeshesAgreeIncludingBoundaries) {
  // Our rule for edges touching the border (four-point on the border,
  // K-stencil of an interior extraordinary end, else the butterfly with
  // parallelogram-completed wings) is the one OpenMesh implements, so open
  // meshes agree too, boundary vertices included.
  expect_matches_openmesh(test::cut_open(test::irregular_closed_mesh(), 0.5), 3, 1e-10);
  expect_matches_openmesh(test::cut_open(test::icosphere(1), 0.2), 3, 1e-10);
  expect_matches_openmesh(test::grid(7), 3, 1e-10);
}

TEST(ButterflyVsOpenMesh, OneShotLevel3) {
  // The one-shot path against OpenMesh directly (not through the stencils).
  for (const TriMesh& m : {test::irregular_closed_mesh(), test::cut_open(test::icosphere(1), 0.2)}) {
    const ButterflySubdivider s(m.F, m.num_vertices(), 3);  // for OpenMesh's vertex order only
    const RowMatX3d om = test::openmesh_butterfly_levels(m, s, 3).back();
    const TriMesh one = butterfly_subdivide(m, 3);
    ASSERT_EQ(om.rows(), one.V.rows());
    ASSERT_FALSE(om.hasNaN());
    EXPECT_LT((om - one.V).rowwise().norm().maxCoeff(), 1e-10 * bounding_box(m.V).diagonal());
  }
}

TEST(ButterflyVsOpenMesh, IctSkinIncludingItsBoundary) {
  // The real head surface the project mostly runs on: open (212 boundary
  // edges), irregular valences. Built from our double arrays directly.
  HEADFORGE_REQUIRE_DATA(path, "ict/generic_neutral_mesh.obj");
  const TriMesh skin = generic::read_ict_skin(path);
  ASSERT_EQ(skin.num_faces(), 22288);
  expect_matches_openmesh(skin, test::sanitized_build() ? 2 : 3, 1e-10);
}

}  // namespace
}  // namespace headforge::subdiv

namespace headforge::subdiv {
namespace {

// The mesh headforge subdivides most: the generic head control mesh
// (assets/generic_head, open at the neck). Levels 1–4 must neither flip a
// child face against its parent nor introduce self-intersections.
TEST(Butterfly, GenericHeadRefinesWithoutFlipsOrSelfIntersections) {
  const auto path = headforge::core::source_dir() / "assets" / "generic_head" / "control_mesh.ply";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "generic head asset not found: " << path;
  const TriMesh m = io::read_mesh(path);
  const int levels = test::sanitized_build() ? 2 : 4;
  ButterflySubdivider s(m.F, m.num_vertices(), levels);
  RowMatX3d V = m.V;
  for (int i = 0; i < levels; ++i) {
    RowMatX3d next;
    s.step(i, V, next);
    EXPECT_EQ(count_flipped_children(s, i, V, next), 0) << "level " << i + 1;
    TriMesh fine{};
    fine.V = next;
    fine.F = s.faces(i + 1);
    EXPECT_EQ(count_self_intersections(fine), 0) << "level " << i + 1;
    V = next;
  }
}

}  // namespace
}  // namespace headforge::subdiv
