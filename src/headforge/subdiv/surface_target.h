#pragma once
// Detail target (c): a triangulated scan surface. When the scan comes as a
// mesh (a retopologised or reconstructed scan, an isosurface), its triangles
// say where the surface is between the samples, which a point cloud target
// can only estimate from the points near each normal line. The offset is the
// nearest intersection of the normal line p + t n with the surface within
// |t| ≤ max_distance (rays along +n and −n over the BVH of core/mesh_index.h),
// accepted only where the surface crosses the line at a steep enough angle
// (|n · n_hit| ≥ cos(max_angle)): a grazing hit is another part of the
// surface seen edge-on, not the surface this vertex samples. Holes in the
// scan mesh give no data (detail 0), as for the point cloud target.
#include <optional>

#include "headforge/core/mesh.h"
#include "headforge/core/mesh_index.h"
#include "headforge/subdiv/hierarchy.h"

namespace headforge::subdiv {

class SurfaceTarget : public DetailTarget {
 public:
  struct Options {
    double max_distance = 1.0;     ///< search half-length along the normal (> 0)
    double max_angle_degrees = 70; ///< largest angle between n and the hit triangle's normal line
  };
  /// Builds the ray BVH over the scan surface. Throws InvalidInput for a mesh
  /// without faces, non-finite coordinates or invalid options.
  SurfaceTarget(const TriMesh& surface, const Options& options);
  std::optional<double> offset(const Eigen::Vector3d& p, const Eigen::Vector3d& n) const override;

 private:
  MeshIndex index_;
  RowMatX3d face_normals_;
  Options options_;
};

}  // namespace headforge::subdiv
