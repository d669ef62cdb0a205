// The outer skin: cavity walls and a touching support are left out.
#include "headforge/anatomy/head_mask.h"

#include <gtest/gtest.h>

#include <cmath>

#include "anatomy/fixtures.h"
#include "headforge/anatomy/marching_cubes.h"
#include "headforge/core/errors.h"
#include "helpers.h"

namespace headforge::anatomy {
namespace {

// A soft-tissue ball (radius 60 mm) with an air cavity (radius 20 mm) opened
// to the outside by a 5 mm channel along −y (a nostril), lying on a 2 mm
// thick slab at y = 60..62 mm that runs to the volume's borders (a table).
Volume ball_on_a_slab(double spacing) {
  Volume v = test::centred_cube(170.0, spacing);
  const int n = v.dims[0];
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const Eigen::Vector3d p = v.index_to_physical(Eigen::Vector3d(i, j, k));
        const double r = p.norm();
        const bool channel = p.y() < 0 && std::hypot(p.x(), p.z()) < 5.0;
        const bool tissue = (r < 60 && r > 20 && !channel) || (p.y() > 59 && p.y() < 62);
        v.at(i, j, k) = tissue ? 1000.0f : 0.0f;
      }
  return v;
}

TEST(OuterSkin, LeavesOutTheCavityAndTheSlab) {
  const double spacing = test::sanitized_build() ? 2.5 : 1.5;
  const Volume v = ball_on_a_slab(spacing);
  MarchingCubesOptions mo;
  mo.iso = 500;
  mo.largest_component = true;  // ball, cavity (through the channel) and slab are one surface
  const TriMesh skin = marching_cubes(v, mo).mesh;
  OuterSkinOptions o;
  o.threshold = 750;
  const OuterSkinResult r = outer_skin(v, skin, o);
  int cavity = 0, cavity_outer = 0, front = 0, front_outer = 0, slab_far = 0, slab_far_outer = 0;
  for (int i = 0; i < skin.num_vertices(); ++i) {
    const Eigen::Vector3d p = skin.V.row(i).transpose();
    const bool outer = r.outer[static_cast<size_t>(i)] != 0;
    const double rr = p.norm();
    // The cavity wall away from the slices the channel opens (|z| < 5 mm;
    // the 2-D hole filling cannot close those, and the 4 mm depth test
    // reaches 4 mm beyond them).
    if (std::abs(rr - 20) < 2 && std::abs(p.z()) > 12) {
      ++cavity;
      cavity_outer += outer;
    }
    // The ball's outside away from the slab and the channel's mouth.
    if (std::abs(rr - 60) < 2 && p.y() < 40 && std::hypot(p.x(), p.z()) > 8) {
      ++front;
      front_outer += outer;
    }
    // The slab farther than 20 mm from the ball (sideways).
    if (p.y() > 57 && std::hypot(p.x(), p.z()) > 40) {
      ++slab_far;
      slab_far_outer += outer;
    }
  }
  ASSERT_GT(cavity, 50);
  ASSERT_GT(front, 500);
  ASSERT_GT(slab_far, 500);
  EXPECT_EQ(cavity_outer, 0);
  EXPECT_EQ(front_outer, front);
  EXPECT_EQ(slab_far_outer, 0);
}

TEST(OuterSkin, RejectsAnEmptyVolume) {
  Volume v;
  v.dims = {4, 4, 4};
  v.data.assign(64, 0.0f);
  TriMesh skin;
  OuterSkinOptions o;
  o.threshold = 1.0;
  EXPECT_THROW(outer_skin(v, skin, o), ProcessingError);
}

}  // namespace
}  // namespace headforge::anatomy
