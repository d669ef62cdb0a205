// The ICT source parts: skin with ICT indices, eyeballs, landmarks, units.
#include <gtest/gtest.h>

#include "headforge/core/errors.h"
#include "headforge/core/topology.h"
#include "headforge/generic/ict_source.h"
#include "helpers.h"

namespace {

using namespace headforge;
using namespace headforge::generic;

TEST(IctSource, SkinEyeballsLandmarks) {
  HEADFORGE_REQUIRE_DATA(obj, "ict/generic_neutral_mesh.obj");
  const IctHead head = load_ict_head(obj.parent_path());
  EXPECT_EQ(head.skin.num_vertices(), kIctSkinEnd);
  EXPECT_EQ(head.eyeballs.num_vertices(), kIctEyeballEnd - kIctEyeballBegin);
  ASSERT_EQ(head.landmarks68.size(), 68u);
  EXPECT_EQ(head.landmarks68[8], 966);  // chin (Multi-PIE 8) per vertex_indices.json

  // The skin is one manifold surface with the four openings: two eyes, the
  // mouth and the neck (ICT's layout; 158 polygons joining the skin to the
  // mouth and eye sockets are not part of it).
  const Topology topo = build_topology(head.skin);
  EXPECT_TRUE(topo.nonmanifold_edges.empty());
  EXPECT_TRUE(topo.nonmanifold_vertices.empty());
  EXPECT_EQ(topo.boundary_loops.size(), 4u);
  EXPECT_EQ(topo.num_components, 1);

  // Millimetres: the chin lies 75.7 mm below the ICT origin (ICT: -7.57 cm);
  // 0.1 mm covers the rounding of the quoted value.
  EXPECT_NEAR(head.skin.V(966, 1), -75.7, 0.1);
  // The skin is symmetric about x = 0: its x range is balanced (tolerance:
  // the coordinates are written with 6 significant digits in the file).
  EXPECT_NEAR(head.skin.V.col(0).maxCoeff(), -head.skin.V.col(0).minCoeff(), 1e-3);
  // The eyeballs sit in the eye openings: one per side, in front of the ears.
  EXPECT_GT(head.eyeballs.V.col(0).maxCoeff(), 20.0);
  EXPECT_LT(head.eyeballs.V.col(0).minCoeff(), -20.0);
}

TEST(IctSource, SkinInIctUnits) {
  HEADFORGE_REQUIRE_DATA(obj, "ict/generic_neutral_mesh.obj");
  const TriMesh skin = read_ict_skin(obj);
  const IctHead head = load_ict_head(obj.parent_path());
  // The same part as the head's skin: same vertices, same faces in the same
  // order (22,288 triangles: the count the subdivision tests check), in cm.
  ASSERT_EQ(skin.num_vertices(), kIctSkinEnd);
  EXPECT_EQ(skin.num_faces(), 22288);
  ASSERT_EQ(skin.F.rows(), head.skin.F.rows());
  EXPECT_TRUE(skin.F == head.skin.F);
  // The head's skin is the file's value times 10, the same product as here:
  // no difference at all.
  EXPECT_EQ((skin.V * kIctToMillimetres - head.skin.V).cwiseAbs().maxCoeff(), 0.0);
  // Fewer vertices than the skin: not an ICT mesh.
  TriMesh small;
  small.V = skin.V.topRows(100);
  EXPECT_THROW(ict_skin(small), InvalidInput);
}

TEST(IctSource, RejectsMissingAndMalformedInput) {
  headforge::test::TempDir dir;
  EXPECT_THROW(load_ict_head(dir.path()), IoError);
  headforge::test::write_text(dir / "vertex_indices.json", "{\"idx_to_landmark_verts\": [1, 2, 3]}");
  EXPECT_THROW(read_ict_landmarks68(dir / "vertex_indices.json"), InvalidInput);
  headforge::test::write_text(dir / "vertex_indices.json", "{not json");
  EXPECT_THROW(read_ict_landmarks68(dir / "vertex_indices.json"), InvalidInput);
  TriMesh small = headforge::test::tetrahedron();
  EXPECT_THROW(ict_head_from_mesh(small, std::vector<int>(68, 0)), InvalidInput);
}

}  // namespace
