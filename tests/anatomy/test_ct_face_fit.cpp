// Flags carried through subdivision levels; landmark values by barycentrics.
#include "headforge/anatomy/ct_face_fit.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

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

TEST(RegisterToFittedFace, RecoversASimilarityThroughTheLandmarks) {
  // The fitted face: an ellipsoid in the generic topology's stead (any mesh
  // works: the pairs come from triangles and barycentrics shared by both).
  CtFaceFitResult fit;
  fit.face = test::geodesic_sphere(80.0, 2);
  for (int v = 0; v < fit.face.num_vertices(); ++v) fit.face.V.row(v) = fit.face.V.row(v).cwiseProduct(Eigen::RowVector3d(0.8, 1.0, 1.2));
  for (int i = 0; i < 12; ++i) {
    FaceLandmark lm;
    lm.name = "l" + std::to_string(i);
    lm.face = (i * 37) % fit.face.num_faces();
    lm.bary = Eigen::Vector3d(0.2, 0.3, 0.5);
    for (int k = 0; k < 3; ++k) lm.position += lm.bary[k] * fit.face.V.row(fit.face.F(lm.face, k)).transpose();
    fit.landmarks.push_back(lm);
  }
  fit.landmarks.push_back(fit.landmarks[3]);  // a landmark on the same point twice counts once
  fit.landmarks.back().name = "again";
  // The given face: the same mesh moved by a similarity (scale 1.25, 30°
  // about a tilted axis, a shift).
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.5236, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  TriMesh given = fit.face;
  for (int v = 0; v < given.num_vertices(); ++v)
    given.V.row(v) = (1.25 * R * fit.face.V.row(v).transpose() + Eigen::Vector3d(40, -7, 12)).transpose();
  const align::RegistrationResult reg = register_to_fitted_face(given, fit);
  EXPECT_EQ(reg.residuals.size(), 12);
  // Exact data: the transform is recovered to rounding (1e-9 of the 200 mm size).
  EXPECT_NEAR(reg.scale, 0.8, 1e-9);
  const RowMatX3d back = align::transform_points(reg.transform, given.V);
  EXPECT_LT((back - fit.face.V).cwiseAbs().maxCoeff(), 1e-7);
  TriMesh other = test::geodesic_sphere(80.0, 1);
  EXPECT_THROW(register_to_fitted_face(other, fit), InvalidInput);
}

}  // namespace
}  // namespace headforge::anatomy
