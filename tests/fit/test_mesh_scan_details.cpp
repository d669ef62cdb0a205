// A mesh scan's details come from its triangles, and the control vertices
// are displaced onto the data as well as the newer vertices.
#include <gtest/gtest.h>

#include "headforge/core/mesh_index.h"
#include "headforge/fit/fit_scan.h"
#include "headforge/fit/generic_model.h"
#include "headforge/generic/generic_head.h"
#include "headforge/io/mesh_io.h"
#include "headforge/subdiv/hierarchy.h"
#include "helpers.h"

namespace headforge::fit {
namespace {

struct Split {
  double control = 0.0;  // mean distance of the control vertices (first #V0 rows) of the finest level
  double newer = 0.0;    // mean distance of the vertices introduced by the levels
};

Split distances(const FitResult& r, const TriMesh& scan, int nv0) {
  const TriMesh finest = subdiv::hierarchy_level_mesh(r.hierarchy.hierarchy, r.hierarchy.hierarchy.levels());
  const MeshIndex index(scan);
  const ClosestPoints cp = index.closest_points(finest.V);
  Split s;
  const int n = static_cast<int>(finest.V.rows());
  for (int v = 0; v < n; ++v) (v < nv0 ? s.control : s.newer) += cp.distance[v];
  s.control /= nv0;
  s.newer /= (n - nv0);
  return s;
}

TEST(MeshScanDetails, ControlVerticesLandOnTheScanSurface) {
  HEADFORGE_REQUIRE_DATA(path, "scans/lee_perry_smith/LeePerrySmith.obj");
  io::ReadOptions ro;
  ro.read_materials = false;
  const TriMesh mesh = io::read_mesh(path, ro);
  PointCloud scan;
  scan.P = mesh.V;
  const generic::GenericHead head = generic::load_generic_head();
  const FitModel model = fit_model_from(head);
  FitOptions o;
  o.levels = 1;
  o.scan_faces = mesh.F;
  const FitResult r = fit_scan(model, scan, o);
  const Split with = distances(r, mesh, model.control.num_vertices());
  // Measured (1 level, scan diagonal 12.8): mean distance of the control
  // vertices 0.0011 against 0.0030 for the newer ones; without control
  // details 0.0160 against 0.0074.
  // The control vertices are displaced onto the surface like the others
  // (they are not where normal lines reach into creases first).
  EXPECT_LT(with.control, with.newer);
  if (test::sanitized_build()) return;
  o.control_details = false;
  const Split without = distances(fit_scan(model, scan, o), mesh, model.control.num_vertices());
  // Without control details they stay at the global fit's residual: pits
  // or bumps at every control vertex.
  EXPECT_GT(without.control, 1.5 * without.newer);
  EXPECT_GT(without.control, 5.0 * with.control);
  std::printf("finest-level distance to the scan: control %.4f / newer %.4f (with control details), %.4f / %.4f "
              "(without)\n",
              with.control, with.newer, without.control, without.newer);
}

}  // namespace
}  // namespace headforge::fit
