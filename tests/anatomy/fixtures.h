#pragma once
// Synthetic volumes with known anatomy for the anatomy tests.
#include <algorithm>
#include <cmath>

#include "headforge/core/volume.h"

namespace headforge::test {

/// An axis-aligned n×n×n grid of voxels `spacing` mm apart, n =
/// ⌈extent_mm / spacing⌉, centred on the origin, all voxels 0.
inline Volume centred_cube(double extent_mm, double spacing) {
  Volume v;
  const int n = static_cast<int>(std::ceil(extent_mm / spacing));
  v.dims = {n, n, n};
  v.spacing = Eigen::Vector3d::Constant(spacing);
  v.origin = Eigen::Vector3d::Constant(-0.5 * spacing * (n - 1));
  v.data.resize(v.num_voxels());
  return v;
}

/// Skin at radius 80 mm, skull between 62 and 70 mm, brain inside: values
/// are linear in r across each interface (±2 mm), so marching cubes puts the
/// surfaces at the interface radii to second order in the voxel size.
inline Volume sphere_head(double spacing) {
  Volume v = centred_cube(180.0, spacing);
  const int n = v.dims[0];
  auto ramp = [](double r, double at, double inside, double outside) {
    const double s = std::clamp((r - at) / 4.0 + 0.5, 0.0, 1.0);
    return inside + (outside - inside) * s;
  };
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const double r = v.index_to_physical(Eigen::Vector3d(i, j, k)).norm();
        double value;
        if (r > 75)
          value = ramp(r, 80, 1000, 0);  // skin / air (iso 500 at r = 80)
        else if (r > 66)
          value = ramp(r, 70, 2000, 1000);  // bone / soft tissue (iso 1500 at r = 70)
        else
          value = ramp(r, 62, 1000, 2000);  // brain / bone (iso 1500 at r = 62)
        v.at(i, j, k) = static_cast<float>(value);
      }
  return v;
}

}  // namespace headforge::test
