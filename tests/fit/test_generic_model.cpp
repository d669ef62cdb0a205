// The generic head as the fit's model: which binding edges it uses, and why
// the under-chin group is left out (a bust with data under the chin).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "headforge/core/topology.h"
#include "headforge/fit/fit_scan.h"
#include "headforge/fit/generic_model.h"
#include "headforge/generic/generic_head.h"
#include "headforge/io/mesh_io.h"
#include "helpers.h"

namespace headforge::fit {
namespace {

std::vector<std::array<int, 2>> group_edges(const generic::GenericHead& head, const std::string& group) {
  std::vector<std::array<int, 2>> out;
  for (const auto& e : head.annotations.binding_edges)
    if (e.group == group) out.push_back({e.a, e.b});
  return out;
}

TEST(GenericModel, BindingEdgesOfTheChosenGroupsOnly) {
  const generic::GenericHead head = generic::load_generic_head();
  const FitModel all = fit_model_from(head, [] {
    GenericModelOptions o;
    o.binding_groups = {"lips", "behind_ear_left", "behind_ear_right", "nostrils", "under_chin"};
    return o;
  }());
  EXPECT_EQ(all.binding_edges.size(), head.annotations.binding_edges.size());
  const FitModel dflt = fit_model_from(head);
  EXPECT_EQ(dflt.binding_edges.size(), head.annotations.binding_edges.size() - group_edges(head, "under_chin").size());
  GenericModelOptions none;
  none.binding_groups.clear();
  EXPECT_TRUE(fit_model_from(head, none).binding_edges.empty());
}

// The stiff vertices are the annotations' eye region (caps and lid
// margins), nothing else; none when no region is asked for.
TEST(GenericModel, StiffVerticesAreTheEyeRegion) {
  const generic::GenericHead head = generic::load_generic_head();
  const generic::Region* eyes = head.annotations.find_region("eyes");
  ASSERT_NE(eyes, nullptr);
  const FitModel dflt = fit_model_from(head);
  EXPECT_EQ(dflt.stiff_vertices, eyes->vertices);
  EXPECT_FALSE(dflt.stiff_vertices.empty());
  GenericModelOptions none;
  none.stiff_regions.clear();
  EXPECT_TRUE(fit_model_from(head, none).stiff_vertices.empty());
}

// Mean length of the under-chin edges after the fit over their length after
// the initial alignment (the affine start shape).
double under_chin_shrink(const generic::GenericHead& head, const FitResult& r) {
  const auto edges = group_edges(head, "under_chin");
  TriMesh start = head.control;
  start.V = (head.control.V * r.initial.transform.topLeftCorner<3, 3>().transpose()).rowwise() +
            r.initial.transform.topRightCorner<3, 1>().transpose();
  double before = 0.0, after = 0.0;
  for (const auto& e : edges) {
    before += (start.V.row(e[0]) - start.V.row(e[1])).norm();
    after += (r.control.V.row(e[0]) - r.control.V.row(e[1])).norm();
  }
  return after / before;
}

TEST(GenericModel, VerticesNearOpeningsSkipTheOuterCut) {
  // An 11 × 11 grid with the two triangles of the cell at (5, 5) removed:
  // an opening of 4 vertices inside an outer boundary of 40.
  TriMesh m = test::grid(11);
  const int cell = 2 * (5 * 10 + 5);
  TriMesh holed = m;
  holed.F.resize(m.num_faces() - 2, 3);
  for (int f = 0, k = 0; f < m.num_faces(); ++f)
    if (f != cell && f != cell + 1) holed.F.row(k++) = m.F.row(f);
  std::vector<int> rim = vertices_near_openings(holed, 0);
  std::sort(rim.begin(), rim.end());
  EXPECT_EQ(rim, (std::vector<int>{5 * 11 + 5, 5 * 11 + 6, 6 * 11 + 5, 6 * 11 + 6}));
  // One ring more: the cell's 4 × 4 block of vertices less its corners
  // that no diagonal reaches (alternating diagonals: 12 or 14), and never
  // the outer boundary.
  const std::vector<int> ring1 = vertices_near_openings(holed, 1);
  EXPECT_GT(ring1.size(), 4u);
  EXPECT_LE(ring1.size(), 16u);
  for (int v : ring1) {
    const int i = v % 11, j = v / 11;
    EXPECT_TRUE(i >= 4 && i <= 7 && j >= 4 && j <= 7) << v;
  }
  // A mesh whose only boundary is its outer cut has no openings.
  EXPECT_TRUE(vertices_near_openings(m, 3).empty());
}

TEST(GenericModel, TheOuterCutIsTheLongestLoopNotTheOneWithMostEdges) {
  // A planar ring: an outer circle of radius 10 with 8 vertices around an
  // opening of radius 1 with 32 (4 inner vertices per outer edge). The
  // opening has 4 times the edges but a tenth of the perimeter (6.3 against
  // 61), as the ICT skin's mouth (74 edges, 10.6 cm) against its neck cut
  // (54 edges, 68.4 cm).
  constexpr int kOuter = 8, kInner = 32, kPer = kInner / kOuter;
  TriMesh ring;
  ring.V.resize(kOuter + kInner, 3);
  for (int j = 0; j < kOuter; ++j) {
    const double a = 2.0 * M_PI * j / kOuter;
    ring.V.row(j) << 10.0 * std::cos(a), 10.0 * std::sin(a), 0.0;
  }
  for (int i = 0; i < kInner; ++i) {
    const double a = 2.0 * M_PI * i / kInner;
    ring.V.row(kOuter + i) << std::cos(a), std::sin(a), 0.0;
  }
  std::vector<Eigen::Vector3i> faces;
  for (int j = 0; j < kOuter; ++j) {
    for (int k = 0; k < kPer; ++k)
      faces.emplace_back(j, kOuter + j * kPer + k, kOuter + (j * kPer + k + 1) % kInner);
    faces.emplace_back(j, kOuter + ((j + 1) * kPer) % kInner, (j + 1) % kOuter);
  }
  ring.F.resize(static_cast<int>(faces.size()), 3);
  for (size_t f = 0; f < faces.size(); ++f) ring.F.row(static_cast<int>(f)) = faces[f].transpose();
  ASSERT_EQ(build_topology(ring).boundary_loops.size(), 2u);
  std::vector<int> rim = vertices_near_openings(ring, 0);
  std::sort(rim.begin(), rim.end());
  std::vector<int> inner(kInner);
  for (int i = 0; i < kInner; ++i) inner[i] = kOuter + i;
  EXPECT_EQ(rim, inner);
}

TEST(GenericModel, JawLineKeepsItsShapeOnABust) {
  HEADFORGE_REQUIRE_DATA(path, "scans/lee_perry_smith/LeePerrySmith.obj");
  const PointCloud scan = io::read_point_cloud(path);
  const generic::GenericHead head = generic::load_generic_head();
  FitOptions o;
  o.levels = 0;
  const FitResult r = fit_scan(fit_model_from(head), scan, o);
  // Measured: 1.009 without the under-chin binding (the default), 0.058 with
  // it (the jaw line gathers into a point). At least 0.8 leaves room for a
  // chin that really is smaller than the generic's; below 0.5 is the collapse.
  const double kept = under_chin_shrink(head, r);
  EXPECT_GT(kept, 0.8);
  if (test::sanitized_build()) return;  // the comparison fit doubles the time
  // The collapse comes from the thesis's binding term |v_i − v_j|², which
  // pulls each edge's ends together; the default term keeps each edge's
  // start vector (with the under-chin group bound that way: 0.999).
  GenericModelOptions bound;
  bound.binding_groups.push_back("under_chin");
  FitOptions thesis = o;
  thesis.global.binding_term = BindingTerm::Length;
  const double shrunk = under_chin_shrink(head, fit_scan(fit_model_from(head, bound), scan, thesis));
  EXPECT_LT(shrunk, 0.5);
}

}  // namespace
}  // namespace headforge::fit
