// Spatial queries against brute force on random inputs (fixed seeds).
#include <algorithm>
#include <map>
#include <cmath>
#include <numeric>
#include <random>
#include <vector>

#include "headforge/core/errors.h"
#include "headforge/core/morton.h"
#include "headforge/core/spatial.h"
#include "headforge/io/mesh_io.h"
#include "helpers.h"

namespace headforge {
namespace {

RowMatX3d random_points(int n, unsigned seed, double lo = -1.0, double hi = 1.0) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(lo, hi);
  RowMatX3d P(n, 3);
  for (int i = 0; i < n; ++i) P.row(i) << u(rng), u(rng), u(rng);
  return P;
}

// Same arithmetic as the index (dx*dx + dy*dy + dz*dz, left to right), so
// distances compare exactly.
double sq_dist(const double* a, const double* b) {
  const double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
  return dx * dx + dy * dy + dz * dz;
}

std::vector<std::pair<double, int>> brute_sorted(const RowMatX3d& P, const Eigen::Vector3d& q) {
  std::vector<std::pair<double, int>> all(P.rows());
  for (int i = 0; i < P.rows(); ++i) all[i] = {sq_dist(P.row(i).data(), q.data()), i};
  std::sort(all.begin(), all.end());
  return all;
}

// ---------------------------------------------------------------- PointIndex

TEST(PointIndex, KnnMatchesBruteForceExactly) {
  const RowMatX3d P = random_points(3000, 11);
  const RowMatX3d Q = random_points(300, 12, -1.2, 1.2);
  const PointIndex index(P);
  ASSERT_EQ(index.size(), 3000);
  for (int k : {1, 8, 64}) {
    const KnnResult r = index.knn(Q, k, 2);
    ASSERT_EQ(r.indices.rows(), Q.rows());
    ASSERT_EQ(r.indices.cols(), k);
    for (int q = 0; q < Q.rows(); ++q) {
      const auto ref = brute_sorted(P, Q.row(q).transpose());
      for (int j = 0; j < k; ++j) {
        EXPECT_EQ(r.indices(q, j), ref[j].second) << "query " << q << " rank " << j;
        EXPECT_EQ(r.sq_distances(q, j), ref[j].first);
      }
    }
  }
}

TEST(PointIndex, SingleAndBatchedAgree) {
  const RowMatX3d P = random_points(2000, 21);
  const RowMatX3d Q = random_points(100, 22);
  const PointIndex index(P);
  const KnnResult batched1 = index.knn(Q, 5, 1);
  const KnnResult batched2 = index.knn(Q, 5, 2);
  EXPECT_EQ(batched1.indices, batched2.indices);
  std::vector<int> idx;
  std::vector<double> d2;
  Eigen::VectorXi nn;
  Eigen::VectorXd nd2;
  index.nearest(Q, nn, nd2, 2);
  for (int q = 0; q < Q.rows(); ++q) {
    index.knn(Q.row(q).transpose(), 5, idx, d2);
    ASSERT_EQ(idx.size(), 5u);
    for (int j = 0; j < 5; ++j) {
      EXPECT_EQ(idx[j], batched1.indices(q, j));
      EXPECT_EQ(d2[j], batched1.sq_distances(q, j));
    }
    const NearestPoint n = index.nearest(Q.row(q).transpose());
    EXPECT_EQ(n.index, idx[0]);
    EXPECT_EQ(n.sq_distance, d2[0]);
    EXPECT_EQ(nn[q], idx[0]);
    EXPECT_EQ(nd2[q], d2[0]);
  }
}

TEST(PointIndex, KLargerThanPointCountReturnsAllPoints) {
  const RowMatX3d P = random_points(5, 31);
  const PointIndex index(P);
  std::vector<int> idx;
  std::vector<double> d2;
  index.knn(Eigen::Vector3d(0.1, 0.2, 0.3), 10, idx, d2);
  ASSERT_EQ(idx.size(), 5u);
  std::vector<int> sorted = idx;
  std::sort(sorted.begin(), sorted.end());
  EXPECT_EQ(sorted, (std::vector<int>{0, 1, 2, 3, 4}));
  EXPECT_TRUE(std::is_sorted(d2.begin(), d2.end()));
  const KnnResult r = index.knn(random_points(3, 32), 10);
  EXPECT_EQ(r.indices.cols(), 5);
}

TEST(PointIndex, RadiusSetsMatchBruteForceExactly) {
  const RowMatX3d P = random_points(4000, 41);
  const RowMatX3d Q = random_points(200, 42);
  const PointIndex index(P);
  for (double rad : {0.0, 0.05, 0.2, 0.6}) {
    const RadiusResult r = index.radius(Q, rad, 2);
    ASSERT_EQ(r.offsets.size(), static_cast<size_t>(Q.rows()) + 1);
    for (int q = 0; q < Q.rows(); ++q) {
      std::vector<std::pair<double, int>> ref;
      for (const auto& e : brute_sorted(P, Q.row(q).transpose()))
        if (e.first <= rad * rad) ref.push_back(e);
      ASSERT_EQ(r.count(q), static_cast<int>(ref.size())) << "radius " << rad << " query " << q;
      for (int j = 0; j < r.count(q); ++j) {
        EXPECT_EQ(r.indices[r.offsets[q] + j], ref[j].second);
        EXPECT_EQ(r.sq_distances[r.offsets[q] + j], ref[j].first);
      }
      std::vector<int> idx;
      std::vector<double> d2;
      index.radius(Q.row(q).transpose(), rad, idx, d2);
      ASSERT_EQ(idx.size(), ref.size());
      for (size_t j = 0; j < idx.size(); ++j) EXPECT_EQ(idx[j], ref[j].second);
    }
  }
}

TEST(PointIndex, RadiusIsInclusiveAndHandlesTies) {
  // Integer grid: the 6 axis neighbours of an interior grid point lie at
  // distance exactly 1, the 12 edge neighbours at exactly sqrt(2).
  RowMatX3d P(125, 3);
  for (int i = 0, n = 0; i < 5; ++i)
    for (int j = 0; j < 5; ++j)
      for (int k = 0; k < 5; ++k) P.row(n++) << i, j, k;
  const PointIndex index(P);
  std::vector<int> idx;
  std::vector<double> d2;
  index.radius(Eigen::Vector3d(2, 2, 2), 1.0, idx, d2);
  EXPECT_EQ(idx.size(), 7u);  // itself + 6
  index.knn(Eigen::Vector3d(2, 2, 2), 7, idx, d2);
  EXPECT_EQ(d2[0], 0.0);
  for (int j = 1; j < 7; ++j) EXPECT_EQ(d2[j], 1.0);
  index.radius(Eigen::Vector3d(2, 2, 2), 0.999, idx, d2);
  EXPECT_EQ(idx.size(), 1u);
  index.radius(Eigen::Vector3d(2, 2, 2), 0.0, idx, d2);
  ASSERT_EQ(idx.size(), 1u);
  EXPECT_EQ(idx[0], 62);
}

TEST(PointIndex, FlatAndClusteredPoints) {
  // All points on the plane z = 0 and in two tight clusters: no spread in one
  // axis and very uneven density.
  std::mt19937_64 rng(51);
  std::normal_distribution<double> g(0.0, 1e-3);
  RowMatX3d P(2000, 3);
  for (int i = 0; i < 2000; ++i) P.row(i) << (i % 2 ? 1.0 : -1.0) + g(rng), g(rng), 0.0;
  const PointIndex index(P);
  const RowMatX3d Q = random_points(50, 52);
  const KnnResult r = index.knn(Q, 3);
  for (int q = 0; q < Q.rows(); ++q) {
    const auto ref = brute_sorted(P, Q.row(q).transpose());
    for (int j = 0; j < 3; ++j) EXPECT_EQ(r.indices(q, j), ref[j].second);
  }
}

TEST(PointIndex, InvalidInputThrows) {
  EXPECT_THROW(PointIndex(RowMatX3d(0, 3)), InvalidInput);
  RowMatX3d bad = random_points(10, 61);
  bad(3, 1) = std::nan("");
  EXPECT_THROW(PointIndex{bad}, InvalidInput);
  const PointIndex index(random_points(10, 62));
  std::vector<int> idx;
  std::vector<double> d2;
  EXPECT_THROW(index.knn(Eigen::Vector3d::Zero(), 0, idx, d2), InvalidInput);
  EXPECT_THROW(index.radius(Eigen::Vector3d::Zero(), -1.0, idx, d2), InvalidInput);
  EXPECT_THROW(index.nearest(Eigen::Vector3d(0, std::numeric_limits<double>::infinity(), 0)), InvalidInput);
  RowMatX3d q = random_points(4, 63);
  q(2, 2) = std::nan("");
  EXPECT_THROW(index.knn(q, 2), InvalidInput);
}

TEST(PointIndex, MovedIndexStillWorks) {
  const RowMatX3d P = random_points(500, 71);
  PointIndex a(P);
  PointIndex b(std::move(a));
  PointIndex c(random_points(3, 72));
  c = std::move(b);
  const Eigen::Vector3d q(0.3, -0.2, 0.1);
  EXPECT_EQ(c.nearest(q).index, brute_sorted(P, q)[0].second);
}


// ---------------------------------------------------------------- meshes

// Icosphere refined `levels` times by midpoint subdivision, each vertex moved
// radially by a smooth bump: a closed, star-shaped, outward-oriented surface.
TriMesh bumpy_sphere(int levels, double bump = 0.15) {
  TriMesh m = test::geodesic_sphere(1.0, levels);
  for (int i = 0; i < m.V.rows(); ++i) {
    const Eigen::Vector3d u = m.V.row(i).transpose();
    m.V.row(i) *= 1.0 + bump * std::sin(3 * u.x()) * std::sin(4 * u.y() + 1) * std::sin(5 * u.z() + 2);
  }
  return m;
}

// Unrelated random triangles overlapping each other in the unit cube.
TriMesh triangle_soup(int n, unsigned seed) {
  TriMesh m;
  m.V = random_points(3 * n, seed, 0.0, 1.0);
  std::mt19937_64 rng(seed + 1);
  std::uniform_real_distribution<double> u(-0.15, 0.15);
  m.F.resize(n, 3);
  for (int f = 0; f < n; ++f) {
    // Keep triangles smallish: corners near the first one.
    for (int k = 1; k < 3; ++k)
      for (int i = 0; i < 3; ++i) m.V(3 * f + k, i) = m.V(3 * f, i) + u(rng);
    m.F.row(f) << 3 * f, 3 * f + 1, 3 * f + 2;
  }
  return m;
}

// Independent reference for the point–triangle distance: project onto the
// plane, accept if inside, else the nearest of the three edges.
double ref_point_triangle_distance(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                   const Eigen::Vector3d& c) {
  const Eigen::Vector3d n = (b - a).cross(c - a).normalized();
  const Eigen::Vector3d proj = p - n * n.dot(p - a);
  const Eigen::Vector3d e0 = b - a, e1 = c - a, w = proj - a;
  const double d00 = e0.dot(e0), d01 = e0.dot(e1), d11 = e1.dot(e1), d20 = w.dot(e0), d21 = w.dot(e1);
  const double det = d00 * d11 - d01 * d01;
  const double v = (d11 * d20 - d01 * d21) / det, t = (d00 * d21 - d01 * d20) / det;
  if (v >= 0 && t >= 0 && v + t <= 1) return std::abs(n.dot(p - a));
  auto seg = [&](const Eigen::Vector3d& s0, const Eigen::Vector3d& s1) {
    const Eigen::Vector3d e = s1 - s0;
    const double h = std::clamp((p - s0).dot(e) / e.squaredNorm(), 0.0, 1.0);
    return (p - (s0 + h * e)).norm();
  };
  return std::min({seg(a, b), seg(b, c), seg(c, a)});
}

bool is_degenerate(const TriMesh& m, int f) {
  const Eigen::Vector3d a = m.V.row(m.F(f, 0)), b = m.V.row(m.F(f, 1)), c = m.V.row(m.F(f, 2));
  return (b - a).cross(c - a).norm() <= 1e-12 * std::max({(b - a).squaredNorm(), (c - b).squaredNorm(), (a - c).squaredNorm()});
}

struct RefClosest {
  double distance = std::numeric_limits<double>::infinity();
  int face = -1;
};

RefClosest brute_closest(const TriMesh& m, const Eigen::Vector3d& q) {
  RefClosest r;
  for (int f = 0; f < m.F.rows(); ++f) {
    if (is_degenerate(m, f)) continue;
    const double d = ref_point_triangle_distance(q, m.V.row(m.F(f, 0)), m.V.row(m.F(f, 1)), m.V.row(m.F(f, 2)));
    if (d < r.distance) r = {d, f};
  }
  return r;
}

double face_distance(const TriMesh& m, int f, const Eigen::Vector3d& q) {
  return ref_point_triangle_distance(q, m.V.row(m.F(f, 0)), m.V.row(m.F(f, 1)), m.V.row(m.F(f, 2)));
}

// Queries near the surface: random points on random faces, offset along the
// face normal by N(0, sigma).
RowMatX3d near_surface_queries(const TriMesh& m, int n, double sigma, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> pick(0, m.num_faces() - 1);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> g(0.0, sigma);
  RowMatX3d Q(n, 3);
  for (int i = 0; i < n; ++i) {
    const int f = pick(rng);
    double r1 = u(rng), r2 = u(rng);
    if (r1 + r2 > 1) r1 = 1 - r1, r2 = 1 - r2;
    const Eigen::Vector3d a = m.V.row(m.F(f, 0)), b = m.V.row(m.F(f, 1)), c = m.V.row(m.F(f, 2));
    const Eigen::Vector3d n = (b - a).cross(c - a).normalized();
    Q.row(i) = (a + r1 * (b - a) + r2 * (c - a) + g(rng) * n).transpose();
  }
  return Q;
}

void expect_closest_matches_brute(const TriMesh& m, const MeshIndex& index, const RowMatX3d& Q, double scale) {
  const ClosestPoints cp = index.closest_points(Q, std::numeric_limits<double>::infinity(), 2);
  ASSERT_EQ(cp.num_found, Q.rows());
  for (int i = 0; i < Q.rows(); ++i) {
    const Eigen::Vector3d q = Q.row(i).transpose();
    const RefClosest ref = brute_closest(m, q);
    const int f = cp.face[i];
    ASSERT_GE(f, 0);
    const double d = cp.distance[i];
    const double tol = 1e-12 * std::max(ref.distance, 1e-3 * scale);
    EXPECT_NEAR(d, ref.distance, tol) << "query " << i;
    // The reported face attains the minimum, the point is at the reported
    // distance, and the barycentrics rebuild the point.
    EXPECT_NEAR(face_distance(m, f, q), ref.distance, tol) << "query " << i;
    EXPECT_NEAR((cp.point.row(i).transpose() - q).norm(), d, tol);
    const Eigen::Vector3d b = cp.bary.row(i).transpose();
    EXPECT_NEAR(b.sum(), 1.0, 1e-14);
    EXPECT_GE(b.minCoeff(), 0.0);
    const Eigen::Vector3d rebuilt = b[0] * m.V.row(m.F(f, 0)).transpose() + b[1] * m.V.row(m.F(f, 1)).transpose() +
                                    b[2] * m.V.row(m.F(f, 2)).transpose();
    EXPECT_LE((rebuilt - cp.point.row(i).transpose()).norm(), 1e-13 * scale);
  }
}

// ---------------------------------------------------------------- closest point

TEST(MeshIndexClosest, BumpySphereMatchesBruteForce) {
  const TriMesh m = bumpy_sphere(3);
  const MeshIndex index(m);
  EXPECT_EQ(index.num_faces(), 1280);
  EXPECT_EQ(index.num_degenerate_faces(), 0);
  expect_closest_matches_brute(m, index, near_surface_queries(m, 1500, 0.05, 101), 2.0);
  expect_closest_matches_brute(m, index, random_points(500, 102, -3.0, 3.0), 2.0);
}

TEST(MeshIndexClosest, TriangleSoupMatchesBruteForce) {
  const TriMesh m = triangle_soup(800, 111);
  const MeshIndex index(m);
  expect_closest_matches_brute(m, index, random_points(1500, 112, -0.2, 1.2), 1.0);
}

TEST(MeshIndexClosest, SingleMatchesBatchedAndThreadCounts) {
  const TriMesh m = bumpy_sphere(2);
  const MeshIndex index(m);
  const RowMatX3d Q = near_surface_queries(m, 400, 0.1, 121);
  const ClosestPoints one = index.closest_points(Q, std::numeric_limits<double>::infinity(), 1);
  const ClosestPoints two = index.closest_points(Q, std::numeric_limits<double>::infinity(), 2);
  EXPECT_EQ(one.face, two.face);
  EXPECT_EQ(one.distance, two.distance);
  for (int i = 0; i < Q.rows(); ++i) {
    const ClosestPoint c = index.closest_point(Q.row(i).transpose());
    EXPECT_EQ(c.face, one.face[i]);
    EXPECT_EQ(c.distance, one.distance[i]);
    EXPECT_EQ(c.point, one.point.row(i).transpose());
  }
}

TEST(MeshIndexClosest, MaxDistanceBoundsTheSearch) {
  const TriMesh m = bumpy_sphere(2);
  const MeshIndex index(m);
  const RowMatX3d Q = random_points(500, 131, -2.0, 2.0);
  const ClosestPoints all = index.closest_points(Q);
  const double bound = 0.3;
  const ClosestPoints near = index.closest_points(Q, bound);
  int expected = 0;
  for (int i = 0; i < Q.rows(); ++i) {
    if (all.distance[i] <= bound) {
      ++expected;
      EXPECT_EQ(near.face[i], all.face[i]);
      EXPECT_EQ(near.distance[i], all.distance[i]);
    } else {
      EXPECT_EQ(near.face[i], -1);
      EXPECT_TRUE(std::isinf(near.distance[i]));
    }
  }
  EXPECT_EQ(near.num_found, expected);
  EXPECT_GT(expected, 50);
  EXPECT_LT(expected, 450);
  // Inclusive bound: a query at exactly the bound is found.
  const ClosestPoint c = index.closest_point(Q.row(0).transpose(), all.distance[0]);
  EXPECT_EQ(c.face, all.face[0]);
  EXPECT_FALSE(index.closest_point(Q.row(0).transpose(), 0.0).found() && all.distance[0] > 0);
}

TEST(MeshIndexClosest, QueriesOnVerticesAndEdges) {
  const TriMesh m = test::grid(5);  // spacing 0.25 in the z = 0 plane
  const MeshIndex index(m);
  // On a vertex: exact point, distance 0, a unit barycentric.
  const ClosestPoint v = index.closest_point(Eigen::Vector3d(0.5, 0.25, 0.0));
  ASSERT_TRUE(v.found());
  EXPECT_EQ(v.distance, 0.0);
  EXPECT_EQ(v.point, Eigen::Vector3d(0.5, 0.25, 0.0));
  EXPECT_EQ(v.bary.maxCoeff(), 1.0);
  // On an edge: distance 0 and one zero barycentric.
  const ClosestPoint e = index.closest_point(Eigen::Vector3d(0.125, 0.0, 0.0));
  ASSERT_TRUE(e.found());
  EXPECT_EQ(e.distance, 0.0);
  EXPECT_EQ(e.bary.minCoeff(), 0.0);
  // Above the mesh: the foot of the perpendicular.
  const ClosestPoint a = index.closest_point(Eigen::Vector3d(0.3, 0.6, 0.7));
  EXPECT_NEAR(a.distance, 0.7, 1e-15);
  EXPECT_NEAR((a.point - Eigen::Vector3d(0.3, 0.6, 0.0)).norm(), 0.0, 1e-15);
  // Outside the boundary: the corner.
  const ClosestPoint o = index.closest_point(Eigen::Vector3d(-1.0, -1.0, 0.5));
  EXPECT_NEAR(o.distance, std::sqrt(2.25), 1e-15);
  EXPECT_EQ(o.point, Eigen::Vector3d(0, 0, 0));
}

TEST(MeshIndexClosest, FarQueriesAreExact) {
  const TriMesh m = bumpy_sphere(1);
  const MeshIndex index(m);
  for (double far : {1e4, 1e12, 1e35}) {
    const Eigen::Vector3d q(far, 0.5 * far, -0.25 * far);
    const ClosestPoint c = index.closest_point(q);
    ASSERT_TRUE(c.found());
    EXPECT_NEAR(c.distance, brute_closest(m, q).distance, 1e-12 * c.distance);
  }
}

TEST(MeshIndexClosest, DegenerateTrianglesAreSkipped) {
  TriMesh m = bumpy_sphere(2);
  const MeshIndex clean(m);
  // Add collapsed faces: a repeated index, three collinear points, and a
  // zero-area triangle floating away from the surface.
  const int nv = m.num_vertices();
  m.V.conservativeResize(nv + 6, 3);
  m.V.row(nv + 0) << 3, 0, 0;
  m.V.row(nv + 1) << 4, 0, 0;
  m.V.row(nv + 2) << 5, 0, 0;
  m.V.row(nv + 3) << 0, 3, 0;
  m.V.row(nv + 4) << 0, 3, 0;
  m.V.row(nv + 5) << 0, 3, 0;
  const int nf = m.num_faces();
  m.F.conservativeResize(nf + 4, 3);
  m.F.row(nf + 0) << 0, 0, 1;
  m.F.row(nf + 1) << nv, nv + 1, nv + 2;
  m.F.row(nf + 2) << nv + 3, nv + 4, nv + 5;
  m.F.row(nf + 3) << 5, 6, 5;
  const MeshIndex index(m);
  EXPECT_EQ(index.num_degenerate_faces(), 4);
  const RowMatX3d Q = random_points(300, 141, -4.0, 6.0);
  const ClosestPoints a = clean.closest_points(Q), b = index.closest_points(Q);
  EXPECT_EQ(a.face, b.face);
  EXPECT_EQ(a.distance, b.distance);
  // The same for rays.
  const RowMatX3d D = random_points(300, 142);
  const RayHits ra = clean.first_hits(Q, D), rb = index.first_hits(Q, D);
  EXPECT_EQ(ra.face, rb.face);
  // A mesh made only of degenerate faces finds nothing, without failing.
  TriMesh flat;
  flat.V = m.V.bottomRows(6);
  flat.F.resize(2, 3);
  flat.F << 0, 1, 2, 3, 4, 5;
  const MeshIndex none(flat);
  EXPECT_FALSE(none.closest_point(Eigen::Vector3d(0, 0, 0)).found());
  EXPECT_FALSE(none.first_hit(Ray{Eigen::Vector3d(4, -1, 0), Eigen::Vector3d(0, 1, 0)}).hit());
}

TEST(MeshIndexClosest, InvalidInputThrows) {
  EXPECT_THROW(MeshIndex(TriMesh{}), InvalidInput);
  TriMesh m = test::tetrahedron();
  m.F(2, 1) = 9;
  EXPECT_THROW(MeshIndex{m}, InvalidInput);
  m = test::tetrahedron();
  m.V(1, 1) = std::nan("");
  EXPECT_THROW(MeshIndex{m}, InvalidInput);
  const MeshIndex index(test::tetrahedron());
  EXPECT_THROW(index.closest_point(Eigen::Vector3d(std::nan(""), 0, 0)), InvalidInput);
  EXPECT_THROW(index.closest_point(Eigen::Vector3d(0, 0, 0), -1.0), InvalidInput);
  EXPECT_THROW(index.first_hit(Ray{Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0, 0, 0)}), InvalidInput);
  EXPECT_THROW(index.first_hits(RowMatX3d::Zero(2, 3), RowMatX3d::Ones(3, 3)), InvalidInput);
  MeshIndex moved_from(test::tetrahedron());
  EXPECT_THROW(moved_from.update_positions(RowMatX3d::Zero(3, 3)), InvalidInput);
}

// ---------------------------------------------------------------- rays

// Double-precision Möller–Trumbore, the textbook reference.
bool moller_trumbore(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& a,
                     const Eigen::Vector3d& b, const Eigen::Vector3d& c, double& t) {
  const Eigen::Vector3d e1 = b - a, e2 = c - a, p = d.cross(e2);
  const double det = e1.dot(p);
  if (det == 0.0) return false;
  const double inv = 1.0 / det;
  const Eigen::Vector3d s = o - a;
  const double u = s.dot(p) * inv;
  if (u < 0 || u > 1) return false;
  const Eigen::Vector3d qv = s.cross(e1);
  const double v = d.dot(qv) * inv;
  if (v < 0 || u + v > 1) return false;
  t = e2.dot(qv) * inv;
  return true;
}

std::vector<std::pair<double, int>> brute_hits(const TriMesh& m, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                                               double tnear, double tfar) {
  std::vector<std::pair<double, int>> hits;
  for (int f = 0; f < m.F.rows(); ++f) {
    if (is_degenerate(m, f)) continue;
    double t;
    if (moller_trumbore(o, d, m.V.row(m.F(f, 0)), m.V.row(m.F(f, 1)), m.V.row(m.F(f, 2)), t) && t >= tnear &&
        t <= tfar)
      hits.emplace_back(t, f);
  }
  std::sort(hits.begin(), hits.end());
  return hits;
}

void expect_rays_match_brute(const TriMesh& m, const MeshIndex& index, const RowMatX3d& O, const RowMatX3d& D,
                             const RaySegment& seg) {
  const RayHits first = index.first_hits(O, D, seg, 2);
  const AllRayHits all = index.all_hits(O, D, seg, 2);
  int hit_rays = 0;
  for (int i = 0; i < O.rows(); ++i) {
    const Eigen::Vector3d o = O.row(i).transpose(), d = D.row(i).transpose();
    const auto ref = brute_hits(m, o, d, seg.tnear, seg.tfar);
    ASSERT_EQ(all.count(i), static_cast<int>(ref.size())) << "ray " << i;
    if (ref.empty()) {
      EXPECT_EQ(first.face[i], -1);
      continue;
    }
    ++hit_rays;
    EXPECT_EQ(first.face[i], ref[0].second) << "ray " << i;
    EXPECT_NEAR(first.t[i], ref[0].first, 1e-12 * std::max(1.0, ref[0].first));
    const Eigen::Vector3d b = first.bary.row(i).transpose();
    const int f = first.face[i];
    const Eigen::Vector3d rebuilt = b[0] * m.V.row(m.F(f, 0)).transpose() + b[1] * m.V.row(m.F(f, 1)).transpose() +
                                    b[2] * m.V.row(m.F(f, 2)).transpose();
    EXPECT_LE((rebuilt - (o + first.t[i] * d)).norm(), 1e-12 * (1.0 + first.t[i] * d.norm()));
    const Eigen::Vector3d n = (m.V.row(m.F(f, 1)) - m.V.row(m.F(f, 0))).cross(m.V.row(m.F(f, 2)) - m.V.row(m.F(f, 0)));
    EXPECT_EQ(first.front_facing[i], d.dot(n) < 0);
    for (int j = 0; j < all.count(i); ++j) {
      const RayHit& h = all.hits[all.offsets[i] + j];
      EXPECT_EQ(h.face, ref[j].second);
      EXPECT_NEAR(h.t, ref[j].first, 1e-12 * std::max(1.0, ref[j].first));
    }
  }
  EXPECT_GT(hit_rays, O.rows() / 10);
}

TEST(MeshIndexRays, BumpySphereMatchesBruteForce) {
  const TriMesh m = bumpy_sphere(3);
  const MeshIndex index(m);
  // Rays from outside toward random targets inside, and rays from inside.
  const RowMatX3d O = random_points(800, 201, -3.0, 3.0);
  const RowMatX3d D = random_points(800, 202, -0.8, 0.8) - O;
  expect_rays_match_brute(m, index, O, D, {});
  const RowMatX3d Oin = random_points(400, 203, -0.3, 0.3);
  const RowMatX3d Din = random_points(400, 204);
  expect_rays_match_brute(m, index, Oin, Din, {});
  // A restricted segment.
  expect_rays_match_brute(m, index, O, D, RaySegment{0.2, 0.9});
}

TEST(MeshIndexRays, CrossingParityOnClosedSurface) {
  const TriMesh m = bumpy_sphere(3);
  const MeshIndex index(m);
  const RowMatX3d O = random_points(500, 211, -0.2, 0.2);  // inside
  const RowMatX3d D = random_points(500, 212);
  const AllRayHits all = index.all_hits(O, D);
  for (int i = 0; i < O.rows(); ++i) {
    ASSERT_EQ(all.count(i), 1) << "ray " << i;  // star-shaped: exactly one exit
    EXPECT_FALSE(all.hits[all.offsets[i]].front_facing);
  }
}

TEST(MeshIndexRays, TriangleSoupMatchesBruteForce) {
  const TriMesh m = triangle_soup(600, 221);
  const MeshIndex index(m);
  const RowMatX3d O = random_points(600, 222, -0.5, 1.5);
  const RowMatX3d D = random_points(600, 223, 0.2, 0.8) - O;
  expect_rays_match_brute(m, index, O, D, {});
}

TEST(MeshIndexRays, SharedEdgeAndVertexGiveOneHit) {
  const TriMesh m = test::grid(3);  // spacing 0.5; diagonals (0,0)-(0.5,0.5) etc.
  const MeshIndex index(m);
  // Through the midpoint of a diagonal shared by two triangles.
  Ray r{Eigen::Vector3d(0.25, 0.25, 1.0), Eigen::Vector3d(0, 0, -1)};
  auto hits = index.all_hits(r);
  ASSERT_EQ(hits.size(), 1u);
  EXPECT_EQ(hits[0].t, 1.0);
  EXPECT_TRUE(hits[0].front_facing);
  EXPECT_EQ(hits[0].bary.minCoeff(), 0.0);
  const RayHit first = index.first_hit(r);
  ASSERT_TRUE(first.hit());
  EXPECT_EQ(first.t, 1.0);
  // Through the centre vertex (valence 6).
  r.origin = Eigen::Vector3d(0.5, 0.5, -2.0);
  r.direction = Eigen::Vector3d(0, 0, 4);
  hits = index.all_hits(r);
  ASSERT_EQ(hits.size(), 1u);
  EXPECT_EQ(hits[0].t, 0.5);
  EXPECT_FALSE(hits[0].front_facing);
  EXPECT_EQ(hits[0].point, Eigen::Vector3d(0.5, 0.5, 0.0));
  // Through an axis-aligned interior edge.
  r.origin = Eigen::Vector3d(0.5, 0.75, 1.0);
  r.direction = Eigen::Vector3d(0, 0, -1);
  EXPECT_EQ(index.all_hits(r).size(), 1u);
  // In the plane, along an edge: coplanar triangles are not hit.
  r.origin = Eigen::Vector3d(-1.0, 0.5, 0.0);
  r.direction = Eigen::Vector3d(1, 0, 0);
  EXPECT_TRUE(index.all_hits(r).empty());
  EXPECT_FALSE(index.first_hit(r).hit());
}

TEST(MeshIndexRays, RayAlongACreaseEdge) {
  // Along the tetrahedron's edge (0,0,0)-(1,0,0): the two faces containing the
  // edge are coplanar with the ray, and the two others are met at one vertex
  // each: an entry at t = 1 and an exit at t = 2.
  const MeshIndex index(test::tetrahedron());
  const Ray r{Eigen::Vector3d(-1, 0, 0), Eigen::Vector3d(1, 0, 0)};
  const auto hits = index.all_hits(r);
  ASSERT_EQ(hits.size(), 2u);
  EXPECT_EQ(hits[0].t, 1.0);
  EXPECT_EQ(hits[1].t, 2.0);
}

TEST(MeshIndexRays, SegmentBoundsAreHonoured) {
  const TriMesh m = test::grid(3);
  const MeshIndex index(m);
  Ray r{Eigen::Vector3d(0.3, 0.6, 1.0), Eigen::Vector3d(0, 0, -1)};
  r.tfar = 0.999;
  EXPECT_FALSE(index.first_hit(r).hit());
  r.tfar = 1.0;
  EXPECT_TRUE(index.first_hit(r).hit());
  r.tnear = 1.0 + 1e-12;
  r.tfar = 5.0;
  EXPECT_FALSE(index.first_hit(r).hit());
  // Origin far away along the ray.
  const Ray far{Eigen::Vector3d(0.3, 0.6, 1e9), Eigen::Vector3d(0, 0, -1)};
  const RayHit h = index.first_hit(far);
  ASSERT_TRUE(h.hit());
  EXPECT_EQ(h.t, 1e9);
  EXPECT_NEAR((h.point - Eigen::Vector3d(0.3, 0.6, 0)).norm(), 0.0, 1e-15);
}

// ---------------------------------------------------------------- updates, lifetime

TEST(MeshIndexUpdate, UpdatedIndexEqualsFreshIndex) {
  TriMesh m = bumpy_sphere(2);
  for (bool dynamic : {false, true}) {
    MeshIndex index(m, MeshIndexOptions{dynamic});
    std::mt19937_64 rng(301);
    std::normal_distribution<double> g(0.0, 0.05);
    TriMesh moved = m;
    for (int step = 0; step < 3; ++step) {
      for (int i = 0; i < moved.V.rows(); ++i)
        for (int k = 0; k < 3; ++k) moved.V(i, k) += g(rng);
      moved.V.row(0) *= 1.5;  // one vertex far out: bounds must grow
      index.update_positions(moved.V);
      const MeshIndex fresh(moved);
      const RowMatX3d Q = random_points(400, 302 + step, -2.5, 2.5);
      const ClosestPoints a = index.closest_points(Q), b = fresh.closest_points(Q);
      EXPECT_EQ(a.face, b.face);
      EXPECT_EQ(a.distance, b.distance);
      const RowMatX3d D = random_points(400, 310 + step) ;
      const RayHits ra = index.first_hits(Q, D), rb = fresh.first_hits(Q, D);
      EXPECT_EQ(ra.face, rb.face);
      EXPECT_EQ(ra.t, rb.t);
    }
    expect_closest_matches_brute(moved, index, random_points(200, 320, -2.0, 2.0), 2.0);
  }
}

TEST(MeshIndexLifetime, MovesAndSharedDevice) {
  const TriMesh m = bumpy_sphere(1);
  const EmbreeDevice device(EmbreeDevice::Options{1});
  std::vector<MeshIndex> indices;
  indices.emplace_back(m.V, m.F, MeshIndexOptions{}, device);
  indices.emplace_back(test::tetrahedron().V, test::tetrahedron().F, MeshIndexOptions{}, device);
  MeshIndex moved(std::move(indices[0]));
  indices.clear();
  const Eigen::Vector3d q(0.1, 2.0, 0.3);
  EXPECT_NEAR(moved.closest_point(q).distance, brute_closest(m, q).distance, 1e-12);
  MeshIndex other(test::tetrahedron());
  other = std::move(moved);
  EXPECT_NEAR(other.closest_point(q).distance, brute_closest(m, q).distance, 1e-12);
  EXPECT_EQ(other.num_faces(), m.num_faces());
}


// ---------------------------------------------------------------- large batches

// Batches of 4096 or more run in Morton order with per-thread hints; the
// results must be those of the single queries, in the caller's order.
TEST(SpatialLargeBatches, EqualSingleQueries) {
  const TriMesh m = bumpy_sphere(3);
  const MeshIndex index(m);
  const RowMatX3d Q = near_surface_queries(m, 6000, 0.2, 401);
  const ClosestPoints cp = index.closest_points(Q, std::numeric_limits<double>::infinity(), 2);
  const ClosestPoints bounded = index.closest_points(Q, 0.1, 2);
  const RowMatX3d D = random_points(6000, 402);
  const RayHits rh = index.first_hits(Q, D, {}, 2);
  const AllRayHits ah = index.all_hits(Q, D, {}, 2);
  for (int i = 0; i < Q.rows(); ++i) {
    const Eigen::Vector3d q = Q.row(i).transpose();
    const ClosestPoint c = index.closest_point(q);
    ASSERT_EQ(cp.face[i], c.face) << i;
    ASSERT_EQ(cp.distance[i], c.distance) << i;
    ASSERT_EQ(cp.bary.row(i).transpose(), c.bary) << i;
    const ClosestPoint cb = index.closest_point(q, 0.1);
    ASSERT_EQ(bounded.face[i], cb.face) << i;
    const RayHit h = index.first_hit(Ray{q, D.row(i).transpose()});
    ASSERT_EQ(rh.face[i], h.face) << i;
    ASSERT_EQ(rh.t[i], h.t) << i;
    ASSERT_EQ(ah.count(i), static_cast<int>(index.all_hits(Ray{q, D.row(i).transpose()}).size())) << i;
  }
  // Spot-check against brute force too.
  for (int i = 0; i < Q.rows(); i += 97)
    EXPECT_NEAR(cp.distance[i], brute_closest(m, Q.row(i).transpose()).distance, 1e-12 * std::max(cp.distance[i], 2e-3));

  const RowMatX3d P = random_points(5000, 403);
  const PointIndex points(P);
  const RowMatX3d Qp = random_points(5000, 404);
  const KnnResult knn = points.knn(Qp, 4, 2);
  const RadiusResult rad = points.radius(Qp, 0.08, 2);
  Eigen::VectorXi nn;
  Eigen::VectorXd nd;
  points.nearest(Qp, nn, nd, 2);
  std::vector<int> idx;
  std::vector<double> d2;
  for (int i = 0; i < Qp.rows(); ++i) {
    points.knn(Qp.row(i).transpose(), 4, idx, d2);
    for (int j = 0; j < 4; ++j) ASSERT_EQ(knn.indices(i, j), idx[j]) << i;
    ASSERT_EQ(nn[i], idx[0]);
    points.radius(Qp.row(i).transpose(), 0.08, idx, d2);
    ASSERT_EQ(rad.count(i), static_cast<int>(idx.size())) << i;
    for (size_t j = 0; j < idx.size(); ++j) ASSERT_EQ(rad.indices[rad.offsets[i] + j], idx[j]);
  }
}

TEST(MortonOrder, IsAPermutationAndCoherent) {
  const RowMatX3d P = random_points(20000, 411);
  const std::vector<int> order = morton_order(P);
  std::vector<int> sorted = order;
  std::sort(sorted.begin(), sorted.end());
  std::vector<int> iota(P.rows());
  std::iota(iota.begin(), iota.end(), 0);
  EXPECT_EQ(sorted, iota);
  // Consecutive points along the curve are much closer than random pairs
  // (mean random distance in the cube [-1,1]^3 is about 1.3).
  double step = 0;
  for (size_t j = 1; j < order.size(); ++j) step += (P.row(order[j]) - P.row(order[j - 1])).norm();
  EXPECT_LT(step / (order.size() - 1), 0.2);
  EXPECT_TRUE(morton_order(RowMatX3d(0, 3)).empty());
  EXPECT_EQ(morton_order(RowMatX3d::Ones(3, 3)).size(), 3u);
}


// ---------------------------------------------------------------- real data

TEST(SpatialRealData, IctHeadClosestPointsAndRaysMatchBruteForce) {
  HEADFORGE_REQUIRE_DATA(path, "ict/generic_neutral_mesh.obj");
  const TriMesh m = io::read_mesh(path);
  ASSERT_EQ(m.num_vertices(), 26719);
  ASSERT_EQ(m.num_faces(), 52220);  // quads and triangles, triangulated
  const MeshIndex index(m);
  const double diag = bounding_box(m.V).diagonal();  // about 47 cm

  // Queries near the skin and teeth (cm): as in the benchmark.
  const int n = test::sanitized_build() ? 40 : 300;
  const RowMatX3d Q = near_surface_queries(m, n, 0.5, 7);
  expect_closest_matches_brute(m, index, Q, diag);

  // Every vertex of a non-degenerate face is its own closest point.
  std::vector<char> used(m.num_vertices(), 0);
  for (int f = 0; f < m.num_faces(); ++f)
    if (!is_degenerate(m, f))
      for (int k = 0; k < 3; ++k) used[m.F(f, k)] = 1;
  const ClosestPoints at_vertices = index.closest_points(m.V, std::numeric_limits<double>::infinity(), 2);
  for (int v = 0; v < m.num_vertices(); ++v)
    if (used[v]) {
      ASSERT_EQ(at_vertices.distance[v], 0.0) << "vertex " << v;
    }

  // Rays from around the head toward points near its centre.
  const Eigen::Vector3d c = bounding_box(m.V).center();
  const RowMatX3d dirs = random_points(n, 8);
  RowMatX3d O(n, 3), D(n, 3);
  for (int i = 0; i < n; ++i) {
    O.row(i) = c.transpose() + 40.0 * dirs.row(i).normalized();
    D.row(i) = (c.transpose() + 3.0 * random_points(1, 9 + i).row(0)) - O.row(i);
  }
  expect_rays_match_brute(m, index, O, D, {});
}

}  // namespace
}  // namespace headforge
