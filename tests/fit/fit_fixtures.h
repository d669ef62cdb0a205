#pragma once
// Fixtures of the fitting tests: a simple range-scan imitation (area-weighted
// samples with Gaussian noise, outliers and scanner holes) and known
// placements. The ICT skin (generic stand-in and identities, in ICT cm) is
// generic::read_ict_skin.
#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include <vector>

#include "headforge/align/registration.h"
#include "headforge/core/geometry.h"
#include "headforge/generic/ict_source.h"
#include "headforge/io/mesh_io.h"
#include "helpers.h"

namespace headforge::test {

/// Which kinds of missing data the imitation scanner has.
struct ScanImitation {
  int points = 60000;
  double noise = 0.001;          ///< Gaussian σ as a fraction of the bounding-box diagonal
  double outliers = 0.005;       ///< fraction of points replaced by uniform outliers in the box
  bool hole_crown = true;        ///< hair-covered top of the head missing
  bool hole_chin = true;         ///< under the chin missing
  bool hole_behind_ears = true;  ///< shadowed regions behind the ears missing
  unsigned seed = 1;
};

/// Samples a head mesh in headforge's frame (+Y up, +Z face). Returns the
/// points (same frame) and, per point, the face it came from (−1 for an
/// outlier).
inline PointCloud imitate_scan(const TriMesh& mesh, const ScanImitation& s, std::vector<int>* source_face = nullptr) {
  std::mt19937 rng(s.seed);
  const Eigen::VectorXd area = face_areas(mesh);
  std::vector<double> cdf(area.size());
  double acc = 0.0;
  for (int f = 0; f < area.size(); ++f) cdf[f] = (acc += area[f]);
  const Aabb box = bounding_box(mesh.V);
  const double diag = box.diagonal();
  const Eigen::Vector3d ext = box.extent();
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::normal_distribution<double> N(0.0, s.noise * diag);
  auto missing = [&](const Eigen::Vector3d& p) {
    const Eigen::Vector3d q = (p - box.min).cwiseQuotient(ext);  // in [0,1]^3
    if (s.hole_crown && q.y() > 0.86 && q.z() < 0.7) return true;
    if (s.hole_chin && q.y() > 0.25 && q.y() < 0.42 && q.z() > 0.45 && q.z() < 0.75) return true;
    if (s.hole_behind_ears && q.y() > 0.45 && q.y() < 0.7 && q.z() > 0.2 && q.z() < 0.38 &&
        (q.x() < 0.12 || q.x() > 0.88))
      return true;
    return false;
  };
  PointCloud cloud;
  std::vector<Eigen::Vector3d> pts;
  std::vector<int> src;
  pts.reserve(s.points);
  const int n_out = static_cast<int>(std::round(s.outliers * s.points));
  while (static_cast<int>(pts.size()) < s.points - n_out) {
    const double r = U(rng) * acc;
    const int f = static_cast<int>(std::lower_bound(cdf.begin(), cdf.end(), r) - cdf.begin());
    double a = U(rng), b = U(rng);
    if (a + b > 1.0) {
      a = 1.0 - a;
      b = 1.0 - b;
    }
    const Eigen::Vector3d p = (1 - a - b) * mesh.V.row(mesh.F(f, 0)).transpose() +
                              a * mesh.V.row(mesh.F(f, 1)).transpose() + b * mesh.V.row(mesh.F(f, 2)).transpose();
    if (missing(p)) continue;
    pts.push_back(p + Eigen::Vector3d(N(rng), N(rng), N(rng)));
    src.push_back(f);
  }
  for (int i = 0; i < n_out; ++i) {
    pts.push_back(box.min + Eigen::Vector3d(U(rng), U(rng), U(rng)).cwiseProduct(ext));
    src.push_back(-1);
  }
  // Shuffle so that outliers are not all at the end.
  std::vector<int> order(pts.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  std::shuffle(order.begin(), order.end(), rng);
  cloud.P.resize(static_cast<int>(pts.size()), 3);
  if (source_face) source_face->resize(pts.size());
  for (size_t i = 0; i < order.size(); ++i) {
    cloud.P.row(static_cast<int>(i)) = pts[order[i]].transpose();
    if (source_face) (*source_face)[i] = src[order[i]];
  }
  return cloud;
}

/// x' = scale · R · x + t as a 4×4 matrix.
inline Eigen::Matrix4d similarity(double scale, const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
  M.topLeftCorner<3, 3>() = scale * R;
  M.topRightCorner<3, 1>() = t;
  return M;
}

inline RowMatX3d apply(const Eigen::Matrix4d& M, const RowMatX3d& P) { return align::transform_points(M, P); }

/// Angle (degrees) between two rotations.
inline double rotation_angle_deg(const Eigen::Matrix3d& A, const Eigen::Matrix3d& B) {
  const Eigen::AngleAxisd aa(A.transpose() * B);
  return std::abs(aa.angle()) * 180.0 / M_PI;
}

/// The rotation of the polar decomposition of an invertible 3×3 matrix.
inline Eigen::Matrix3d polar_rotation(const Eigen::Matrix3d& M) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d R = svd.matrixU() * svd.matrixV().transpose();
  if (R.determinant() < 0) {
    Eigen::Matrix3d U = svd.matrixU();
    U.col(2) *= -1;
    R = U * svd.matrixV().transpose();
  }
  return R;
}

}  // namespace headforge::test
