// A mesh scan's details come from its triangles, and the control vertices
// are displaced onto the data as well as the newer vertices.
#include <gtest/gtest.h>

#include <filesystem>

#include "headforge/core/geometry.h"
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

// Over the finest level's vertices inside the clipping planes: beyond them
// (the neck's back, where the generic reaches past the tilted neck plane)
// the fit has no data by design.
Split distances(const FitResult& r, const TriMesh& scan, int nv0) {
  const TriMesh finest = subdiv::hierarchy_level_mesh(r.hierarchy.hierarchy, r.hierarchy.hierarchy.levels());
  const MeshIndex index(scan);
  const ClosestPoints cp = index.closest_points(finest.V);
  Split s;
  int control = 0, newer = 0;
  const int n = static_cast<int>(finest.V.rows());
  for (int v = 0; v < n; ++v) {
    if (!kept_by_planes(r.initial.final_scan_planes, finest.V.row(v).transpose())) continue;
    (v < nv0 ? s.control : s.newer) += cp.distance[v];
    ++(v < nv0 ? control : newer);
  }
  s.control /= std::max(1, control);
  s.newer /= std::max(1, newer);
  return s;
}

// The Lee Perry-Smith scan as headforge fit takes it (its vertices the
// points, its triangles the detail target) and the generic model.
struct MeshScanCase {
  TriMesh mesh;
  PointCloud scan;
  generic::GenericHead head;
  FitModel model;
  FitOptions options;
};

MeshScanCase mesh_scan_case(const std::filesystem::path& path, bool with_normals) {
  MeshScanCase c;
  io::ReadOptions ro;
  ro.read_materials = false;
  c.mesh = io::read_mesh(path, ro);
  c.scan.P = c.mesh.V;
  if (with_normals && c.mesh.N.rows() == c.mesh.V.rows()) c.scan.N = c.mesh.N;  // as headforge fit does
  c.head = generic::load_generic_head();
  c.model = fit_model_from(c.head);
  c.options.scan_faces = c.mesh.F;
  return c;
}

TEST(MeshScanDetails, ControlVerticesLandOnTheScanSurface) {
  HEADFORGE_REQUIRE_DATA(path, "scans/lee_perry_smith/LeePerrySmith.obj");
  const MeshScanCase c = mesh_scan_case(path, false);
  const TriMesh& mesh = c.mesh;
  const PointCloud& scan = c.scan;
  const FitModel& model = c.model;
  FitOptions o = c.options;
  o.levels = 1;
  const FitResult r = fit_scan(model, scan, o);
  const Split with = distances(r, mesh, model.control.num_vertices());
  // Measured (1 level, scan diagonal 12.8, vertices inside the clipping
  // planes): mean distance of the control vertices 0.0004 against 0.0010
  // for the newer ones; without control details 0.0089 against 0.0016 (over
  // all vertices, before the bust's triangles were left out of the target:
  // 0.0006 / 0.0014 and 0.0129 / 0.0023).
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

// The ear region's faces on a level: the faces descending from control
// faces whose three corners the annotations' "ears" region holds (face g of
// level L descends from control face g / 4^L).
std::vector<char> ear_faces(const generic::GenericHead& head, int level) {
  const generic::Region* ears = head.annotations.find_region("ears");
  EXPECT_NE(ears, nullptr);
  std::vector<char> in(static_cast<size_t>(head.control.num_vertices()), 0);
  if (ears)
    for (int v : ears->vertices) in[static_cast<size_t>(v)] = 1;
  const int per = 1 << (2 * level);
  std::vector<char> mask(static_cast<size_t>(head.control.num_faces()) * static_cast<size_t>(per), 0);
  for (int f = 0; f < head.control.num_faces(); ++f) {
    const bool e = in[head.control.F(f, 0)] && in[head.control.F(f, 1)] && in[head.control.F(f, 2)];
    for (int k = 0; k < per; ++k) mask[static_cast<size_t>(f) * per + k] = e;
  }
  return mask;
}

TEST(MeshScanDetails, EarsFollowTheScanWithoutCrumpling) {
  HEADFORGE_REQUIRE_DATA(path, "scans/lee_perry_smith/LeePerrySmith.obj");
  const MeshScanCase c = mesh_scan_case(path, true);
  const std::vector<char> mask = ear_faces(c.head, c.options.levels);
  auto ears_of = [&](const FitResult& r) {
    TriMesh finest;
    finest.V = r.hierarchy.levels.back();
    finest.F = r.hierarchy.faces;
    return normal_turning(finest, mask);
  };
  const FitResult r = fit_scan(c.model, c.scan, c.options);
  const NormalTurning after = ears_of(r);
  std::printf("ears at level %d: mean turn %.2f deg, p95 %.2f, folded %d of %d edges; subdivision stage mean %.5f\n",
              c.options.levels, after.mean_degrees, after.p95_degrees, after.folded, after.edges, r.stages.back().mean);
  // The smooth surface of the fitted control mesh subdivided without
  // details turns by 4.3° on average over these edges and has no fold; the
  // generic head's own ear 3.7°. Measured with the ear boxes fitted to
  // convergence: 7.3° and 111 folded of 42,376 edges (what remains is at the
  // scan's creases: the inner rim of the helix, the lobe); before
  // (point-to-point, 12 iterations, the ears left behind the scan's): 9.6°
  // and 539 folded. The bounds sit a third of the way from the better value
  // to the worse.
  EXPECT_LT(after.mean_degrees, 8.2);
  EXPECT_LT(after.folded, 280);
  if (test::sanitized_build()) return;
  FitOptions thesis = c.options;
  thesis.local.point_to_plane = false;
  thesis.local.max_iterations = 12;
  // ... and global fitting as it was then: the points holding their feet
  // tangentially, the local fit's shape kept, stopping as early as it may
  // (with the tangential release global fitting straightens these ears too:
  // 7.6°, 174 folded).
  thesis.global.tangential_release_steps = 0;
  thesis.global.min_iterations = 3;
  thesis.generic_shape_share = 0.0;
  const FitResult rb = fit_scan(c.model, c.scan, thesis);
  const NormalTurning before = ears_of(rb);
  std::printf("with point-to-point local fitting, 12 iterations: mean turn %.2f deg, folded %d; subdivision %.5f\n",
              before.mean_degrees, before.folded, rb.stages.back().mean);
  EXPECT_GT(before.mean_degrees, after.mean_degrees + 1.0);
  EXPECT_GT(before.folded, 2 * after.folded);
  // The whole scan is followed about as closely (subdivision-stage mean
  // distance over the bust, where the ears are a small part: 0.0643 before,
  // 0.0662 after, +2.9%, most of it the tangential release, which lets the
  // surface slide where the landmarks and the smoothness put it; with the
  // facial landmark detector, as headforge fit runs, the distance is lower
  // than before it: 0.0651 → 0.0646): within 4%.
  EXPECT_LT(r.stages.back().mean, 1.04 * rb.stages.back().mean);
}


// The mannequin's scan goes on below the neck (the bust), which the
// clipping planes cut away for fitting. Its triangles there are not a
// detail target either: the normal lines of the neck's open edge would
// reach the bust and fold the edge out onto it (flaps beyond the neck
// plane at the finest level, as headforge demo once showed).
TEST(MeshScanDetails, NeckEdgeStaysInsideTheClippingPlanes) {
  HEADFORGE_REQUIRE_CGAL_DEMO(path, "data/meshes/mannequin-devil.off");
  const MeshScanCase c = mesh_scan_case(path, false);
  const FitResult r = fit_scan(c.model, c.scan, c.options);  // 3 levels, as headforge fit runs
  const TriMesh finest = subdiv::hierarchy_level_mesh(r.hierarchy.hierarchy, r.hierarchy.hierarchy.levels());
  ASSERT_FALSE(r.initial.final_scan_planes.empty());
  // How far a mesh reaches beyond each plane (0 inside).
  auto beyond = [&](const RowMatX3d& V, const ClipPlane& p) {
    double worst = 0.0;
    for (Eigen::Index v = 0; v < V.rows(); ++v)
      worst = std::max(worst, -(p.head<3>().dot(V.row(v).transpose()) + p.w()) / p.head<3>().norm());
    return worst;
  };
  const double diag = bounding_box(c.scan.P).diagonal();
  double grown = 0.0;  // the most the finest level reaches beyond a plane further than the control mesh does
  for (const ClipPlane& p : r.initial.final_scan_planes) {
    std::printf("beyond a clipping plane (%% of the diagonal %.2f): control %.3f%%, finest level %.3f%%\n", diag,
                100.0 * beyond(r.control.V, p) / diag, 100.0 * beyond(finest.V, p) / diag);
    grown = std::max(grown, beyond(finest.V, p) - beyond(r.control.V, p));
  }
  // Measured: the control mesh's open edge lies 8.02% beyond the tilted neck
  // plane at its back; the finest level reaches 0.001% further, against
  // 1.31% (0.76 scan units, the flaps) with the bust's triangles as detail
  // target. 0.5% of the diagonal is far below the flaps and above the
  // butterfly's own overshoot at an open edge.
  EXPECT_LT(grown, 0.005 * diag);
}

}  // namespace
}  // namespace headforge::fit
