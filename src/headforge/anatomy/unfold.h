#pragma once
// Unfolding a surface where it folds over itself.
//
// A vertex fan is folded when no direction lies on the outer side of all its
// triangles (fan_direction finds none): a spike, or a crease where fitting or
// snapping put neighbouring vertices on the same sheet from both sides.
// Wedges over a folded fan cannot all be valid (soft_tissue.h), so the face
// mesh is unfolded before prisms are built.
//
// unfold_surface works in two phases:
//  1. Laplacian smoothing of the folded vertices and their one-rings, halfway
//     to the ring mean per round. It removes most folds, but on a flat
//     fold-over (a vertex pushed past the ring it should lie inside, the ring
//     itself sound) the ring mean can stay outside the ring's kernel and the
//     ring keeps moving with the vertex.
//  2. Kernel placement for the fans still folded: seen along an axis (the
//     ring's vector area, or the vertex normal before unfolding), the fan is
//     unfolded exactly when the vertex's projection lies inside the kernel of
//     the projected ring polygon (every fan triangle then has a positive
//     projected area, so the axis is on the outer side of all of them). The
//     vertex moves across the axis, its height along it kept, to the kernel's
//     Chebyshev centre (the point farthest from the ring's edge lines, a
//     three-variable linear programme solved by enumerating its vertices).
//     A move is kept only when it unfolds more fans among the vertex and its
//     ring than it folds. Where no axis gives a kernel (the ring itself is
//     tangled), one smoothing round of the ring is made and placement tried
//     again.
#include <Eigen/Core>
#include <vector>

#include "headforge/core/mesh.h"

namespace headforge::anatomy {

/// A direction on the outer side of every triangle around vertex v (unit
/// face normals `face_normals`), with every n_f · d ≥ `margin`: starting from
/// their normalised sum, a perceptron pass adds the normal of the worst
/// triangle (at most 100 passes); if that does not converge, the direction
/// that maximises the smallest n_f · d is found exactly (the centre of the
/// smallest spherical cap around the normals, enumerated over the one, two
/// or three normals that fix it). Returns false when even that one falls
/// short of the margin (the fan folds over itself); `d` is then that best
/// direction.
bool fan_direction(const RowMatX3d& face_normals, const std::vector<int>& vertex_face_offsets,
                   const std::vector<int>& vertex_faces, int v, Eigen::Vector3d& d, double margin = 1e-3);

/// The Chebyshev centre of the kernel of a polygon in the plane (vertices
/// counter-clockwise, rows of `polygon`): the point of the kernel farthest
/// from the lines of all the polygon's edges, and that distance. Returns a
/// clearance ≤ 0 when the kernel is empty (or the polygon is not
/// counter-clockwise); `centre` is then unspecified.
double kernel_centre(const Eigen::Matrix<double, Eigen::Dynamic, 2>& polygon, Eigen::Vector2d& centre);

struct UnfoldOptions {
  /// Phase 1: Laplacian rounds of the folded vertices and their one-rings.
  int smoothing_rounds = 50;
  /// Phase 2: rounds of kernel placement over the fans phase 1 left folded
  /// (a round that places nothing smooths the rings of the remaining folds once).
  int placement_rounds = 30;
  /// The kernel centre must clear the ring's edge lines by this fraction of
  /// the ring's mean edge length (a placement closer to an edge leaves a
  /// sliver triangle the fan test's margin may still reject).
  double min_clearance = 0.02;
};

struct UnfoldResult {
  int folded_before = 0, folded_after = 0;  ///< vertices whose fan has no outer direction
  int folded_after_smoothing = 0;           ///< after phase 1
  int vertices_moved = 0, iterations = 0;   ///< iterations: phase-1 rounds
  int vertices_placed = 0, placement_rounds = 0;
  /// Of the fans still folded at the end, those whose ring has no kernel
  /// along either axis (the rest had one, but placing the vertex there
  /// folded as many fans around it as it unfolded).
  int folded_without_kernel = 0;
  double max_move = 0;  ///< mesh units
};

/// Unfolds `face` in place (see the file comment); clears its normals when a
/// vertex moved.
UnfoldResult unfold_surface(TriMesh& face, const UnfoldOptions& options = {});

}  // namespace headforge::anatomy
