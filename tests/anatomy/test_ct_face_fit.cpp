// Flags carried through subdivision levels; landmark values by barycentrics.
#include "headforge/anatomy/ct_face_fit.h"

#include <gtest/gtest.h>

#include "headforge/core/errors.h"
#include "headforge/core/topology.h"
#include "headforge/subdiv/hierarchy.h"
#include "helpers.h"

namespace headforge::anatomy {
namespace {

TEST(RefineVertexFlags, EdgeVerticesBetweenTwoFlaggedOnesAreFlagged) {
  const TriMesh control = test::grid(4);  // 16 vertices, 18 triangles
  subdiv::Hierarchy h;
  h.V0 = control.V;
  h.F0 = control.F;
  std::vector<TriMesh> levels{subdiv::hierarchy_level_mesh(h, 0)};
  for (int l = 0; l < 2; ++l) {
    h.details.push_back(Eigen::VectorXd::Zero(static_cast<Eigen::Index>(build_topology(levels.back()).edges.size())));
    levels.push_back(subdiv::hierarchy_level_mesh(h, l + 1));
  }
  // Flag the first row of the grid (vertices 0..3, three edges along it).
  std::vector<std::uint8_t> coarse(16, 0);
  for (int v = 0; v < 4; ++v) coarse[v] = 1;
  const std::vector<std::uint8_t> fine = refine_vertex_flags(levels, coarse);
  ASSERT_EQ(static_cast<int>(fine.size()), levels.back().num_vertices());
  // The flagged row stays a row of flagged vertices: 4 + 3 at level 1,
  // 7 + 6 = 13 at level 2, and nothing else is flagged (no two flagged
  // vertices off the row share an edge).
  int count = 0;
  for (std::uint8_t f : fine) count += f;
  EXPECT_EQ(count, 13);
  // ... all on the boundary the row lies on (positions move under the
  // boundary rules, so this is checked on the topology).
  const Topology topo = build_topology(levels.back());
  for (int v = 0; v < levels.back().num_vertices(); ++v)
    if (fine[v]) {
      EXPECT_TRUE(topo.vertex_is_boundary[v]) << v;
    }
  EXPECT_THROW(refine_vertex_flags(levels, std::vector<std::uint8_t>(3, 0)), InvalidInput);
}

TEST(ValueAt, InterpolatesByBarycentrics) {
  const TriMesh m = test::grid(2);
  Eigen::VectorXd t(4);
  t << 1, 2, 3, 4;
  FaceLandmark lm;
  lm.name = "x";
  lm.face = 0;
  lm.bary = Eigen::Vector3d(0.2, 0.3, 0.5);
  const double expected = 0.2 * t[m.F(0, 0)] + 0.3 * t[m.F(0, 1)] + 0.5 * t[m.F(0, 2)];
  EXPECT_DOUBLE_EQ(value_at(m, t, lm), expected);
  lm.face = 7;
  EXPECT_THROW(value_at(m, t, lm), InvalidInput);
}

}  // namespace
}  // namespace headforge::anatomy
