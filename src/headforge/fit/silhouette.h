#pragma once
// Binary silhouettes of meshes and point clouds in the three axis-aligned
// orthographic views, rendered in software on the CPU (seed 000 §4.1 renders
// them with OpenGL and counts XOR pixels with glGetHistogram; here a
// scan-line-free edge-function rasteriser fills pixel masks directly).
//
// Views: view a (0, 1, 2) looks along world axis a. Its image axes are the
// two other axes in increasing order: view 0 (y, z), view 1 (x, z),
// view 2 (x, y). Pixel (i, j) of a view covers image coordinates
// [i, i+1) × [j, j+1) in pixel units and is stored at index j·res + i; a
// primitive covers the pixel when it contains the pixel centre (i+½, j+½).
//
// Clipping planes are 4-vectors (n, d): a point x is kept when n·x + d ≥ 0.
// Triangles are clipped exactly against the planes before rasterisation
// (Sutherland–Hodgman on the triangle), points are kept or dropped.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <vector>

#include "headforge/core/mesh.h"

namespace headforge::fit {

/// A clipping plane (n, d): x is kept when n·x + d ≥ 0.
using ClipPlane = Eigen::Vector4d;

/// True when x is kept by every plane.
bool kept_by_planes(const std::vector<ClipPlane>& planes, const Eigen::Vector3d& x);

/// The plane (n, d) expressed after the affine map x' = A x + b: the points
/// kept by the result are the images of the points kept by `plane`. The
/// normal part is normalised to unit length. A must be invertible.
ClipPlane transform_plane(const ClipPlane& plane, const Eigen::Matrix4d& transform);

/// One square pixel grid shared by the three views: pixel coordinates are
/// (x − origin) / pixel_size per world axis.
struct SilhouetteGrid {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  ///< world position of the grid's minimum corner
  double pixel_size = 1.0;                           ///< world units per pixel (> 0)
  int resolution = 64;                               ///< pixels per side of every view

  /// The grid centred on the box, with side `margin` × the box's largest
  /// extent divided into `resolution` pixels.
  static SilhouetteGrid around(const Aabb& box, int resolution, double margin);
};

/// The three views' masks (1 inside, 0 outside), each resolution² bytes.
struct Silhouettes {
  int resolution = 0;
  std::array<std::vector<std::uint8_t>, 3> mask;

  /// Allocates (or clears) the three masks.
  void reset(int res);
  /// Pixels inside the silhouette of one view.
  int count(int view) const;
};

/// Rasterises the triangles F of the mesh with vertex positions V (#V×3,
/// world units) into `out` (reset to the grid's resolution first), clipped
/// by `planes` (world frame).
void rasterize_mesh(const RowMatX3d& V, const RowMatX3i& F, const SilhouetteGrid& grid,
                    const std::vector<ClipPlane>& planes, Silhouettes& out);

/// Same, with V already in pixel coordinates ((x − origin)/pixel_size) and
/// the planes in pixel coordinates too (used inside optimisation loops).
void rasterize_mesh_pixels(const RowMatX3d& Vpix, const RowMatX3i& F, int resolution,
                           const std::vector<ClipPlane>& planes_pix, Silhouettes& out);

/// Splats points P (#P×3, world) as discs of radius radius(i) (world units;
/// a point always covers at least the pixel that contains it), skipping
/// points outside the planes. `radius` may be empty (single pixels).
void splat_points(const RowMatX3d& P, const Eigen::VectorXd& radius, const SilhouetteGrid& grid,
                  const std::vector<ClipPlane>& planes, Silhouettes& out);

/// Fills the background regions of each mask that are not 4-connected to the
/// image border (holes enclosed by the silhouette).
void fill_enclosed_holes(Silhouettes& s);

/// Number of pixels where exactly one of a and b is set, in one view.
int xor_count(const Silhouettes& a, const Silhouettes& b, int view);

/// The plane expressed in the pixel coordinates of the grid.
ClipPlane plane_in_pixels(const ClipPlane& plane, const SilhouetteGrid& grid);

}  // namespace headforge::fit
