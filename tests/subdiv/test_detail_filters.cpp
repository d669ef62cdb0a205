// The scan-surface detail target, and the two detail filters of the
// hierarchy build (too-long offsets rejected, lone spikes replaced).
#include <gtest/gtest.h>

#include <cmath>

#include "headforge/core/errors.h"
#include "headforge/subdiv/hierarchy.h"
#include "headforge/subdiv/surface_target.h"
#include "subdiv/fixtures.h"

namespace headforge::subdiv {
namespace {

TEST(SurfaceTarget, NearestCrossingOfTheNormalLine) {
  // Icosphere of 5 splits: 20,480 triangles; the chord surface lies inside
  // the unit sphere by at most the sagitta of an edge (edge ≈ 0.033, sagitta
  // = edge² / 8 ≈ 1.4e-4), so radial offsets are exact to 2e-4.
  const TriMesh sphere = test::icosphere(5);
  SurfaceTarget::Options o;
  o.max_distance = 0.5;
  const SurfaceTarget target(sphere, o);
  const Eigen::Vector3d dir = Eigen::Vector3d(1, 2, 3).normalized();
  // From inside (0.8) and outside (1.3) along the radius: offsets +0.2, −0.3.
  EXPECT_NEAR(*target.offset(0.8 * dir, dir), 0.2, 2e-4);
  EXPECT_NEAR(*target.offset(1.3 * dir, dir), -0.3, 2e-4);
  // The normal pointing inwards gives the same crossing with the sign flipped.
  EXPECT_NEAR(*target.offset(0.8 * dir, -dir), -0.2, 2e-4);
  // Beyond the search distance: no data.
  EXPECT_FALSE(target.offset(1.8 * dir, dir).has_value());
  // A line tangent to the sphere only grazes it (angle 90° to the normals of
  // the triangles it crosses): rejected.
  const Eigen::Vector3d t = dir.unitOrthogonal();
  EXPECT_FALSE(target.offset(1.0 * dir + 0.05 * t, t).has_value());
  TriMesh empty;
  EXPECT_THROW(SurfaceTarget(empty, o), InvalidInput);
  o.max_angle_degrees = 0.0;
  EXPECT_THROW(SurfaceTarget(sphere, o), InvalidInput);
}

// Zero everywhere except a spike of height h at points within r of `at`.
class SpikeTarget : public DetailTarget {
 public:
  SpikeTarget(Eigen::Vector3d at, double r, double h) : at_(at), r_(r), h_(h) {}
  std::optional<double> offset(const Eigen::Vector3d& p, const Eigen::Vector3d&) const override {
    return (p - at_).norm() < r_ ? h_ : 0.0;
  }

 private:
  Eigen::Vector3d at_;
  double r_, h_;
};

TEST(DetailFilters, LoneSpikeIsReplacedByTheNeighboursMedian) {
  const TriMesh g = test::grid(9);  // spacing 1/8 = 0.125
  HierarchyEvaluator ev(g.F, g.num_vertices(), 1);
  // The new vertex in the middle of the first interior horizontal edge of the
  // centre: (0.5 + 0.0625, 0.5). A spike of 0.02 there: below the length
  // bound (0.5 × 0.125) but 0.16 of the edge away from its neighbours' 0.
  const Eigen::Vector3d at(0.5625, 0.5, 0.0);
  const SpikeTarget target(at, 1e-3, 0.02);
  HierarchyOptions o;
  o.levels = 1;
  o.detail_spike_ratio = 0.0;
  HierarchyBuildResult raw = build_hierarchy(ev, g, target, o);
  EXPECT_NEAR(raw.hierarchy.details[0].cwiseAbs().maxCoeff(), 0.02, 1e-12);
  o.detail_spike_ratio = 0.1;
  const HierarchyBuildResult r = build_hierarchy(ev, g, target, o);
  EXPECT_EQ(r.stats[1].despiked, 1);
  EXPECT_EQ(r.hierarchy.details[0].cwiseAbs().maxCoeff(), 0.0);
  // A spike within the ratio is kept.
  o.detail_spike_ratio = 0.25;
  EXPECT_EQ(build_hierarchy(ev, g, target, o).stats[1].despiked, 0);
}

// Data only within r of `at` (offset h), none elsewhere: a stray point in a
// hole of the scan.
class IslandTarget : public DetailTarget {
 public:
  IslandTarget(Eigen::Vector3d at, double r, double h) : at_(at), r_(r), h_(h) {}
  std::optional<double> offset(const Eigen::Vector3d& p, const Eigen::Vector3d&) const override {
    if ((p - at_).norm() < r_) return h_;
    return std::nullopt;
  }

 private:
  Eigen::Vector3d at_;
  double r_, h_;
};

TEST(DetailFilters, LoneMeasurementAmidNoDataIsDropped) {
  const TriMesh g = test::grid(9);
  HierarchyEvaluator ev(g.F, g.num_vertices(), 1);
  // One new vertex, (0.5625, 0.5), has data (0.01, a fifth of the length
  // bound); none of its neighbours does. Alone it would raise a pyramid.
  const IslandTarget target(Eigen::Vector3d(0.5625, 0.5, 0.0), 1e-3, 0.01);
  HierarchyOptions o;
  o.levels = 1;
  o.detail_spike_ratio = 0.0;
  EXPECT_NEAR(build_hierarchy(ev, g, target, o).hierarchy.details[0].cwiseAbs().maxCoeff(), 0.01, 1e-12);
  o.detail_spike_ratio = HierarchyOptions{}.detail_spike_ratio;
  const HierarchyBuildResult r = build_hierarchy(ev, g, target, o);
  EXPECT_EQ(r.stats[1].isolated, 1);
  EXPECT_EQ(r.stats[1].measured, 0);
  EXPECT_EQ(r.hierarchy.details[0].cwiseAbs().maxCoeff(), 0.0);
  // Data over the half x < 0.5 (a hole's straight edge): every measured
  // vertex there has measured neighbours, so none is dropped.
  const IslandTarget half(Eigen::Vector3d(-10.0, 0.5, 0.0), 10.5, 0.01);
  const HierarchyBuildResult rh = build_hierarchy(ev, g, half, o);
  EXPECT_EQ(rh.stats[1].isolated, 0);
  EXPECT_GT(rh.stats[1].measured, 50);
}

TEST(DetailFilters, OffsetsLongerThanTheRatioOfTheSplitEdgeAreRejected) {
  const TriMesh g = test::grid(9);
  HierarchyEvaluator ev(g.F, g.num_vertices(), 1);
  // Every vertex wants 0.1; the split edges are 0.125 (axis) or 0.177
  // (diagonal) long, so with ratio 0.6 axis edges (bound 0.075) are
  // rejected and diagonals (bound 0.106) kept.
  const SpikeTarget target(Eigen::Vector3d::Zero(), 10.0, 0.1);
  HierarchyOptions o;
  o.levels = 1;
  o.detail_spike_ratio = 0.0;
  o.max_detail_edge_ratio = 0.6;
  const HierarchyBuildResult r = build_hierarchy(ev, g, target, o);
  const auto& t = ev.subdivider().topology(0);
  int axis = 0, kept = 0;
  for (int e = 0; e < t.num_edges(); ++e) {
    const double len = (g.V.row(t.edges[e][0]) - g.V.row(t.edges[e][1])).norm();
    const double d = r.hierarchy.details[0](e);
    if (len < 0.13) {
      ++axis;
      EXPECT_EQ(d, 0.0);
    } else {
      ++kept;
      EXPECT_NEAR(d, 0.1, 1e-12);
    }
  }
  EXPECT_EQ(r.stats[1].rejected, axis);
  EXPECT_GT(kept, 0);
  o.max_detail_edge_ratio = -1.0;
  EXPECT_THROW(build_hierarchy(ev, g, target, o), InvalidInput);
}


// Offsets by side: `fold` where x > 0.3, `bump` where x < −0.3, 0 between.
class SidesTarget : public DetailTarget {
 public:
  SidesTarget(double fold, double bump) : fold_(fold), bump_(bump) {}
  std::optional<double> offset(const Eigen::Vector3d& p, const Eigen::Vector3d&) const override {
    return p.x() > 0.3 ? fold_ : p.x() < -0.3 ? bump_ : 0.0;
  }

 private:
  double fold_, bump_;
};

// Faces of `faces` whose normal on V points against their normal on W.
int flipped_faces(const RowMatX3i& faces, const RowMatX3d& W, const RowMatX3d& V) {
  int n = 0;
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    auto normal = [&](const RowMatX3d& X) {
      const Eigen::RowVector3d a = X.row(faces(f, 0));
      return Eigen::RowVector3d((X.row(faces(f, 1)) - a).cross(X.row(faces(f, 2)) - a));
    };
    n += normal(W).dot(normal(V)) < 0.0;
  }
  return n;
}

TEST(DetailFilters, DetailsThatFoldTheLevelAreReduced) {
  // The unit icosphere, one level: offsets of −1.5 on the side x > 0.3 push
  // those new vertices through the centre (every face there turns over);
  // +0.05 on the side x < −0.3 folds nothing and must stay.
  const TriMesh sphere = test::icosphere(2);
  HierarchyEvaluator ev(sphere.F, sphere.num_vertices(), 1);
  HierarchyOptions o;
  o.levels = 1;
  o.max_detail_edge_ratio = 0.0;  // the other filters off: only the unfolding acts
  o.detail_spike_ratio = 0.0;
  const RowMatX3d W = build_hierarchy(ev, sphere, SidesTarget(0.0, 0.0), o).levels[1];
  const RowMatX3i& faces = ev.subdivider().faces(1);
  const SidesTarget target(-1.5, 0.05);
  o.unfold_rounds = 0;
  const HierarchyBuildResult raw = build_hierarchy(ev, sphere, target, o);
  o.unfold_rounds = HierarchyOptions{}.unfold_rounds;
  const HierarchyBuildResult r = build_hierarchy(ev, sphere, target, o);
  const int before = flipped_faces(faces, W, raw.levels[1]), after = flipped_faces(faces, W, r.levels[1]);
  std::printf("flipped faces: %d without unfolding, %d with (%d details reduced)\n", before, after, r.stats[1].unfolded);
  // Measured: 348 faces turned over without the unfolding, 0 with it (168
  // details reduced).
  EXPECT_GT(before, 50);
  EXPECT_EQ(after, 0);
  EXPECT_GT(r.stats[1].unfolded, 0);
  EXPECT_EQ(r.stats[1].folded_after, after);
  // The bump side is untouched, and no detail grows.
  for (Eigen::Index e = 0; e < r.hierarchy.details[0].size(); ++e) {
    EXPECT_LE(std::abs(r.hierarchy.details[0](e)), std::abs(raw.hierarchy.details[0](e)));
    if (raw.hierarchy.details[0](e) > 0.0) {
      EXPECT_EQ(r.hierarchy.details[0](e), 0.05);
    }
  }
  o.unfold_rounds = -1;
  EXPECT_THROW(build_hierarchy(ev, sphere, target, o), InvalidInput);
}

}  // namespace
}  // namespace headforge::subdiv
