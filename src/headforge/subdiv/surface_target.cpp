#include "headforge/subdiv/surface_target.h"

#include <cmath>

#include "headforge/core/errors.h"
#include "headforge/core/geometry.h"

namespace headforge::subdiv {

namespace {
const TriMesh& checked(const TriMesh& m, const SurfaceTarget::Options& o) {
  if (m.num_faces() == 0) throw InvalidInput("surface target: the scan surface has no faces");
  if (!m.V.allFinite()) throw InvalidInput("surface target: the scan surface has non-finite coordinates");
  if (!(o.max_distance > 0.0) || !std::isfinite(o.max_distance))
    throw InvalidInput("surface target: max_distance must be a positive number");
  if (!(o.max_angle_degrees > 0.0 && o.max_angle_degrees <= 90.0))
    throw InvalidInput("surface target: max_angle_degrees must lie in (0, 90]");
  return m;
}
}  // namespace

SurfaceTarget::SurfaceTarget(const TriMesh& surface, const Options& options)
    : index_(checked(surface, options).V, surface.F), face_normals_(face_normals(surface)), options_(options) {
  index_.prepare_ray_queries();  // built now: offset() runs concurrently
}

std::optional<double> SurfaceTarget::offset(const Eigen::Vector3d& p, const Eigen::Vector3d& n) const {
  const double cos_min = std::cos(options_.max_angle_degrees * M_PI / 180.0);
  Ray ray;
  ray.origin = p;
  ray.tfar = options_.max_distance;
  std::optional<double> best;
  for (const double sign : {1.0, -1.0}) {
    ray.direction = sign * n;
    const RayHit h = index_.first_hit(ray);
    if (!h.hit()) continue;
    if (std::abs(face_normals_.row(h.face).dot(n.transpose())) < cos_min) continue;
    const double t = sign * h.t;
    if (!best || std::abs(t) < std::abs(*best)) best = t;
  }
  return best;
}

}  // namespace headforge::subdiv
