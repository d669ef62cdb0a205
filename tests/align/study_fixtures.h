#pragma once
// A smooth closed test surface without symmetries that a registration could
// confuse: an ellipsoid with a bump (so no rotation maps it onto itself).
#include <cmath>
#include <vector>

#include "headforge/core/mesh.h"

namespace headforge::test {

/// UV ellipsoid with radii (a, b, c), `stacks` × `slices`, closed and
/// outward, plus a Gaussian bump of height `bump` at the +Z pole's side.
inline TriMesh bumped_ellipsoid(int stacks = 32, int slices = 64, double a = 1.0, double b = 1.3, double c = 0.8,
                                double bump = 0.15) {
  TriMesh m;
  const int nv = 2 + (stacks - 1) * slices;
  m.V.resize(nv, 3);
  auto put = [&](int i, double th, double ph) {
    Eigen::Vector3d p(a * std::sin(th) * std::cos(ph), b * std::sin(th) * std::sin(ph), c * std::cos(th));
    const Eigen::Vector3d centre(0.3, 0.2, 0.7);
    p *= 1.0 + bump * std::exp(-(p - centre).squaredNorm() / 0.1);
    m.V.row(i) = p.transpose();
  };
  put(0, 0.0, 0.0);
  put(nv - 1, M_PI, 0.0);
  for (int i = 1; i < stacks; ++i)
    for (int j = 0; j < slices; ++j) put(1 + (i - 1) * slices + j, M_PI * i / stacks, 2 * M_PI * j / slices);
  std::vector<Eigen::Vector3i> F;
  auto id = [&](int i, int j) { return 1 + (i - 1) * slices + (j % slices); };
  for (int j = 0; j < slices; ++j) F.emplace_back(0, id(1, j), id(1, j + 1));
  for (int i = 1; i + 1 < stacks; ++i)
    for (int j = 0; j < slices; ++j) {
      F.emplace_back(id(i, j), id(i + 1, j), id(i + 1, j + 1));
      F.emplace_back(id(i, j), id(i + 1, j + 1), id(i, j + 1));
    }
  for (int j = 0; j < slices; ++j) F.emplace_back(nv - 1, id(stacks - 1, j + 1), id(stacks - 1, j));
  m.F.resize(static_cast<int>(F.size()), 3);
  for (size_t f = 0; f < F.size(); ++f) m.F.row(static_cast<int>(f)) = F[f].transpose();
  return m;
}

}  // namespace headforge::test
