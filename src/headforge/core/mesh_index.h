#pragma once
// Closest-point and ray queries on a triangle mesh, over an Embree 3 BVH.
//
// Precision: the mesh is kept in double; every reported number (distance,
// point, barycentrics, ray parameter t) comes from an exact double-precision
// test against the double triangle (core/triangle_queries.h: Ericson's region
// method for closest points, the watertight test of Woop et al. 2013 for
// rays). Embree's float BVHs only select candidates, conservatively:
//  - closest point: Embree's triangle BVH over a float copy of the vertices
//    (relative to the mesh centre); the search radius is widened by the
//    float rounding of the vertices and of the query plus a relative 1e-6 of
//    the mesh size, so no candidate is missed;
//  - rays: a second BVH, built on the first ray query, over per-triangle
//    bounds rounded outward and padded by a relative 1e-6; the ray segment is
//    clipped to the mesh's box in double and widened by the same margin, and
//    the hit decision is the double watertight test (no gaps at shared edges).
//
// Performance: batches of 4096 or more queries run in Morton order (see
// core/morton.h) and closest-point batches seed each search with the previous
// answer; results are identical to the single queries.
//
// Degenerate triangles (height over the longest edge below 1e-13 of that
// edge, which includes zero area and repeated corners) are skipped by every
// query: they never appear in a result. Their neighbours usually cover the
// same points.
//
// Barycentric coordinates (b0, b1, b2) weight the face's corners
// F(f,0), F(f,1), F(f,2): point = b0 V(F(f,0)) + b1 V(F(f,1)) + b2 V(F(f,2)).
//
// Threads: const queries may run concurrently from any number of threads;
// batched queries parallelise with OpenMP (`threads` = 0: the OpenMP default).
// update_positions() must not run concurrently with queries.
//
// Throws InvalidInput for a mesh without faces, indices out of range,
// non-finite coordinates, non-finite queries or zero ray directions;
// ProcessingError if Embree fails (device creation, out of memory).
#include <Eigen/Core>
#include <limits>
#include <memory>
#include <vector>

#include "headforge/core/mesh.h"

struct RTCDeviceTy;

namespace headforge {

/// A shared Embree device (the library instance holding its thread pool).
/// Copies share the same device (reference counted). Create one and pass it
/// to several MeshIndex objects to avoid one thread pool per index.
class EmbreeDevice {
 public:
  struct Options {
    /// Threads Embree may use to build BVHs; 0 = all hardware threads.
    int build_threads = 0;
  };
  EmbreeDevice() : EmbreeDevice(Options{}) {}
  explicit EmbreeDevice(const Options& options);
  ~EmbreeDevice();
  EmbreeDevice(const EmbreeDevice& other);
  EmbreeDevice& operator=(const EmbreeDevice& other);
  EmbreeDevice(EmbreeDevice&& other) noexcept;
  EmbreeDevice& operator=(EmbreeDevice&& other) noexcept;

  /// The RTCDevice handle (for code that talks to Embree directly).
  RTCDeviceTy* handle() const { return device_; }

 private:
  RTCDeviceTy* device_ = nullptr;
};

/// Closest point on the mesh to one query point.
struct ClosestPoint {
  int face = -1;                                   ///< triangle id, -1 when none was found
  Eigen::Vector3d bary = Eigen::Vector3d::Zero();  ///< barycentrics for F(face, 0..2)
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  double distance = std::numeric_limits<double>::infinity();  ///< Euclidean (not squared)
  bool found() const { return face >= 0; }
};

/// Closest points of many queries (#Q rows). Rows without a result (beyond
/// the maximum distance) have face = -1, distance = +inf, bary = point = 0.
struct ClosestPoints {
  Eigen::VectorXi face;
  RowMatX3d bary;
  RowMatX3d point;
  Eigen::VectorXd distance;
  int num_found = 0;
};

/// A ray o + t d, t in [tnear, tfar]; t is in units of |d| (d need not be unit).
struct Ray {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  Eigen::Vector3d direction = Eigen::Vector3d::UnitZ();
  double tnear = 0.0;
  double tfar = std::numeric_limits<double>::infinity();
};

/// The segment of every ray in a batch (t in [tnear, tfar]).
struct RaySegment {
  double tnear = 0.0;
  double tfar = std::numeric_limits<double>::infinity();
};

/// One ray–triangle intersection.
struct RayHit {
  int face = -1;                                   ///< triangle id, -1 for a miss
  double t = std::numeric_limits<double>::infinity();
  Eigen::Vector3d bary = Eigen::Vector3d::Zero();  ///< barycentrics for F(face, 0..2)
  Eigen::Vector3d point = Eigen::Vector3d::Zero(); ///< hit point from the barycentrics
  /// The ray arrives on the triangle's front side: direction · n < 0 for the
  /// counter-clockwise normal n = (v1 − v0) × (v2 − v0).
  bool front_facing = false;
  bool hit() const { return face >= 0; }
};

/// First hits of many rays (#R rows); misses have face = -1 and t = +inf.
struct RayHits {
  Eigen::VectorXi face;
  Eigen::VectorXd t;
  RowMatX3d bary;
  RowMatX3d point;
  Eigen::Matrix<bool, Eigen::Dynamic, 1> front_facing;
  int num_hits = 0;
};

/// All hits of many rays: the hits of ray r are hits[offsets[r] .. offsets[r+1]-1],
/// sorted by t.
struct AllRayHits {
  std::vector<int> offsets;
  std::vector<RayHit> hits;
  int count(int r) const { return offsets[r + 1] - offsets[r]; }
};

/// How a MeshIndex builds its BVH.
struct MeshIndexOptions {
  /// The positions will change through update_positions() (e.g. inside a
  /// fitting loop): build a BVH that is refitted on update instead of
  /// rebuilt. Queries on it are somewhat slower than on the default
  /// high-quality static build.
  bool dynamic = false;
  /// Build the closest-point BVH on the first closest-point query instead of
  /// in the constructor (like the ray BVH). For indices used for rays only
  /// (e.g. a range map cast on a large skull), which then never build it.
  bool lazy_closest_point = false;
};

/// BVH over the triangles of a mesh. Movable, not copyable. Keeps its own
/// double copy of the vertex positions and faces.
class MeshIndex {
 public:
  using Options = MeshIndexOptions;

  /// Builds the index with its own Embree device.
  explicit MeshIndex(const TriMesh& mesh) : MeshIndex(mesh.V, mesh.F, Options{}) {}
  MeshIndex(const TriMesh& mesh, const Options& options) : MeshIndex(mesh.V, mesh.F, options) {}
  /// V #V×3 positions, F #F×3 triangles (F ≥ 1).
  MeshIndex(const RowMatX3d& V, const RowMatX3i& F, const Options& options = {});
  /// Builds on a shared device.
  MeshIndex(const RowMatX3d& V, const RowMatX3i& F, const Options& options, const EmbreeDevice& device);
  ~MeshIndex();
  MeshIndex(MeshIndex&&) noexcept;
  MeshIndex& operator=(MeshIndex&&) noexcept;
  MeshIndex(const MeshIndex&) = delete;
  MeshIndex& operator=(const MeshIndex&) = delete;

  int num_vertices() const;
  int num_faces() const;
  /// Number of faces skipped as degenerate.
  int num_degenerate_faces() const;
  const RowMatX3d& vertices() const;
  const RowMatX3i& faces() const;

  /// Moves the vertices (same count, same faces) and updates the BVH: a refit
  /// when built with Options::dynamic, a full rebuild otherwise.
  void update_positions(const RowMatX3d& V);

  // ---- closest point ----

  /// The closest point of the mesh to q, if one lies within max_distance
  /// (inclusive). Without a bound, the result is always found.
  ClosestPoint closest_point(const Eigen::Vector3d& q,
                             double max_distance = std::numeric_limits<double>::infinity()) const;

  /// closest_point() for every row of `queries` (#Q×3).
  ClosestPoints closest_points(const RowMatX3d& queries,
                               double max_distance = std::numeric_limits<double>::infinity(),
                               int threads = 0) const;

  // ---- rays ----

  /// Builds the ray BVH now (it is otherwise built on the first ray query),
  /// e.g. to time the build and the queries separately.
  void prepare_ray_queries() const;

  /// The nearest intersection with t in [tnear, tfar], or a miss.
  RayHit first_hit(const Ray& ray) const;

  /// Every intersection with t in [tnear, tfar], sorted by t. A ray through
  /// an edge or vertex shared by several triangles is reported once (the
  /// coincident hits, which have a zero barycentric coordinate and a shared
  /// vertex, are merged into the one with the lowest face id), so counting
  /// hits along a ray crossing a closed surface gives its crossing parity.
  /// A ray lying in a triangle's plane does not hit that triangle.
  std::vector<RayHit> all_hits(const Ray& ray) const;

  /// first_hit() for ray i = (origins.row(i), directions.row(i)), #R×3 each.
  RayHits first_hits(const RowMatX3d& origins, const RowMatX3d& directions, const RaySegment& segment = {},
                     int threads = 0) const;

  /// all_hits() for every ray of a batch.
  AllRayHits all_hits(const RowMatX3d& origins, const RowMatX3d& directions, const RaySegment& segment = {},
                      int threads = 0) const;

  /// Opaque state (public only so that the Embree callbacks can name it).
  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace headforge
