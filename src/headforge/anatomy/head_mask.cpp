#include "headforge/anatomy/head_mask.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "headforge/core/errors.h"

namespace headforge::anatomy {
namespace {

using Mask = std::vector<std::uint8_t>;

struct Grid {
  int nx, ny, nz;
  size_t at(int i, int j, int k) const {
    return static_cast<size_t>(i) + static_cast<size_t>(nx) * (static_cast<size_t>(j) + static_cast<size_t>(ny) * k);
  }
  size_t size() const { return static_cast<size_t>(nx) * ny * nz; }
};

// 1-D erosion (take_min) or dilation along `axis` by a segment of half-width r.
Mask filter_axis(const Mask& in, const Grid& g, int axis, int r, bool take_min) {
  if (r <= 0) return in;
  Mask out(in.size());
  const int n[3] = {g.nx, g.ny, g.nz};
  const size_t stride[3] = {1, static_cast<size_t>(g.nx), static_cast<size_t>(g.nx) * g.ny};
  const int len = n[axis];
  const int a1 = axis == 0 ? 1 : 0, a2 = axis == 2 ? 1 : 2;
#pragma omp parallel for schedule(static)
  for (int q = 0; q < n[a2]; ++q)
    for (int p = 0; p < n[a1]; ++p) {
      const size_t base = stride[a1] * p + stride[a2] * q;
      // Running count of set voxels in the window [x − r, x + r] (outside the grid: unset).
      int count = 0;
      for (int x = 0; x < std::min(r, len); ++x) count += in[base + stride[axis] * x];
      for (int x = 0; x < len; ++x) {
        if (x + r < len) count += in[base + stride[axis] * (x + r)];
        if (x - r - 1 >= 0) count -= in[base + stride[axis] * (x - r - 1)];
        const int window = std::min(len - 1, x + r) - std::max(0, x - r) + 1;
        out[base + stride[axis] * x] = take_min ? (count == 2 * r + 1 && window == 2 * r + 1) : (count > 0);
      }
    }
  return out;
}

Mask morph(const Mask& in, const Grid& g, const int r[3], bool erode) {
  Mask m = in;
  for (int axis = 0; axis < 3; ++axis) m = filter_axis(m, g, axis, r[axis], erode);
  return m;
}

int radius_voxels(double mm, double spacing) { return std::max(0, static_cast<int>(std::lround(mm / spacing))); }

}  // namespace

OuterSkinResult outer_skin(const Volume& volume, const TriMesh& skin, const OuterSkinOptions& options) {
  validate_volume(volume, "CT volume");
  if (!std::isfinite(options.threshold)) throw InvalidInput("outer skin: the tissue threshold must be finite");
  if (!(options.opening_mm >= 0 && options.reconstruct_mm >= 0 && options.margin_mm >= 0 && options.depth_mm >= 0))
    throw InvalidInput("outer skin: the opening, margin and depth must not be negative");
  const Grid g{volume.dims[0], volume.dims[1], volume.dims[2]};
  Mask m(g.size());
  long long above = 0;
  for (size_t v = 0; v < g.size(); ++v) {
    m[v] = volume.data[v] > options.threshold ? 1 : 0;
    above += m[v];
  }
  if (above == 0) throw ProcessingError("outer skin: no voxel lies above the tissue threshold");

  const Mask tissue = m;
  // 2. In-plane opening (the first two voxel axes span a slice).
  const int ro[3] = {radius_voxels(options.opening_mm, volume.spacing[0]),
                     radius_voxels(options.opening_mm, volume.spacing[1]), 0};
  m = morph(morph(m, g, ro, true), g, ro, false);

  // 3. Largest 6-connected component.
  std::vector<int> label(g.size(), -1);
  std::vector<size_t> stack;
  int best = -1;
  long long best_size = 0;
  int labels = 0;
  for (size_t s = 0; s < g.size(); ++s) {
    if (!m[s] || label[s] >= 0) continue;
    const int c = labels++;
    long long size = 0;
    stack.assign(1, s);
    label[s] = c;
    while (!stack.empty()) {
      const size_t v = stack.back();
      stack.pop_back();
      ++size;
      const int i = static_cast<int>(v % g.nx), j = static_cast<int>((v / g.nx) % g.ny),
                k = static_cast<int>(v / (static_cast<size_t>(g.nx) * g.ny));
      const int di[6] = {-1, 1, 0, 0, 0, 0}, dj[6] = {0, 0, -1, 1, 0, 0}, dk[6] = {0, 0, 0, 0, -1, 1};
      for (int e = 0; e < 6; ++e) {
        const int a = i + di[e], b = j + dj[e], d = k + dk[e];
        if (a < 0 || b < 0 || d < 0 || a >= g.nx || b >= g.ny || d >= g.nz) continue;
        const size_t w = g.at(a, b, d);
        if (m[w] && label[w] < 0) {
          label[w] = c;
          stack.push_back(w);
        }
      }
    }
    if (size > best_size) {
      best_size = size;
      best = c;
    }
  }
  if (best < 0) throw ProcessingError("outer skin: the opening removed every tissue voxel");
  for (size_t v = 0; v < g.size(); ++v) m[v] = label[v] == best ? 1 : 0;
  label.clear();
  label.shrink_to_fit();

  // 3b. Reconstruction: the head grows back into the tissue by up to
  // reconstruct_mm in-plane (one 3×3 dilation within the tissue per step),
  // restoring what the opening cut off the head's own narrow parts.
  const int steps = radius_voxels(options.reconstruct_mm, std::min(volume.spacing[0], volume.spacing[1]));
  {
    // Breadth-first, one ring of in-plane 8-neighbours per step.
    const auto grow = [&](size_t v, std::vector<size_t>& next) {
      const int i = static_cast<int>(v % g.nx), j = static_cast<int>((v / g.nx) % g.ny),
                k = static_cast<int>(v / (static_cast<size_t>(g.nx) * g.ny));
      for (int dj = -1; dj <= 1; ++dj)
        for (int di = -1; di <= 1; ++di) {
          const int a = i + di, b = j + dj;
          if ((di == 0 && dj == 0) || a < 0 || b < 0 || a >= g.nx || b >= g.ny) continue;
          const size_t w = g.at(a, b, k);
          if (tissue[w] && !m[w]) {
            m[w] = 2;  // grown (the seeding pass below must not grow from it)
            next.push_back(w);
          }
        }
    };
    std::vector<size_t> front, next;
    if (steps > 0)
      for (size_t v = 0; v < g.size(); ++v)
        if (m[v] == 1) grow(v, front);
    for (int s = 1; s < steps && !front.empty(); ++s) {
      next.clear();
      for (size_t v : front) grow(v, next);
      front.swap(next);
    }
    for (std::uint8_t& x : m) x = x ? 1 : 0;
  }

  // 4. Fill the holes of each slice: background not reachable from the slice border.
#pragma omp parallel for schedule(dynamic, 1)
  for (int k = 0; k < g.nz; ++k) {
    std::vector<std::uint8_t> outside(static_cast<size_t>(g.nx) * g.ny, 0);
    std::vector<int> st;
    const auto push = [&](int i, int j) {
      const size_t p = static_cast<size_t>(i) + static_cast<size_t>(g.nx) * j;
      if (!outside[p] && !m[g.at(i, j, k)]) {
        outside[p] = 1;
        st.push_back(static_cast<int>(p));
      }
    };
    for (int i = 0; i < g.nx; ++i) {
      push(i, 0);
      push(i, g.ny - 1);
    }
    for (int j = 0; j < g.ny; ++j) {
      push(0, j);
      push(g.nx - 1, j);
    }
    while (!st.empty()) {
      const int p = st.back();
      st.pop_back();
      const int i = p % g.nx, j = p / g.nx;
      if (i > 0) push(i - 1, j);
      if (i + 1 < g.nx) push(i + 1, j);
      if (j > 0) push(i, j - 1);
      if (j + 1 < g.ny) push(i, j + 1);
    }
    for (int j = 0; j < g.ny; ++j)
      for (int i = 0; i < g.nx; ++i)
        if (!outside[static_cast<size_t>(i) + static_cast<size_t>(g.nx) * j]) m[g.at(i, j, k)] = 1;
  }

  OuterSkinResult r;
  for (std::uint8_t x : m) r.head_voxels += x;

  // 5. Near the head but not deep inside it.
  int rm[3], rd[3];
  for (int a = 0; a < 3; ++a) {
    rm[a] = radius_voxels(options.margin_mm, volume.spacing[a]);
    rd[a] = radius_voxels(options.depth_mm, volume.spacing[a]);
  }
  const Mask near = morph(m, g, rm, false);
  const Mask deep = morph(m, g, rd, true);
  r.outer.assign(static_cast<size_t>(skin.num_vertices()), 0);
  for (int v = 0; v < skin.num_vertices(); ++v) {
    const Eigen::Vector3d x = volume.physical_to_index(skin.V.row(v).transpose());
    const int i = std::clamp(static_cast<int>(std::lround(x[0])), 0, g.nx - 1);
    const int j = std::clamp(static_cast<int>(std::lround(x[1])), 0, g.ny - 1);
    const int k = std::clamp(static_cast<int>(std::lround(x[2])), 0, g.nz - 1);
    const size_t p = g.at(i, j, k);
    if (near[p] && !deep[p]) {
      r.outer[static_cast<size_t>(v)] = 1;
      ++r.outer_count;
    }
  }
  return r;
}

}  // namespace headforge::anatomy
