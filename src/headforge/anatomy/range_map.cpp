#include "headforge/anatomy/range_map.h"

#include <stb_image.h>
#include <stb_image_write.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <queue>
#include <vector>

#include "headforge/core/errors.h"
#include "headforge/core/spatial.h"
#include "headforge/io/file_util.h"

namespace headforge::anatomy {

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

double median_of(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

/// Grey-scale dilation (max) or erosion (min) with an elliptical structuring
/// element of half-sizes (a columns, b rows); columns wrap, rows are clamped
/// (out-of-range offsets are skipped).
Eigen::MatrixXd morph(const Eigen::MatrixXd& in, double a, double b, bool dilate) {
  const int R = static_cast<int>(in.rows()), C = static_cast<int>(in.cols());
  const int ia = static_cast<int>(std::floor(a)), ib = static_cast<int>(std::floor(b));
  std::vector<std::pair<int, int>> offs;
  for (int dj = -ib; dj <= ib; ++dj)
    for (int di = -ia; di <= ia; ++di) {
      const double q = (a > 0 ? (di / a) * (di / a) : (di == 0 ? 0 : 2)) + (b > 0 ? (dj / b) * (dj / b) : (dj == 0 ? 0 : 2));
      if (q <= 1.0 + 1e-9) offs.emplace_back(dj, di);
    }
  Eigen::MatrixXd out(R, C);
  for (int j = 0; j < R; ++j)
    for (int i = 0; i < C; ++i) {
      double best = dilate ? -std::numeric_limits<double>::infinity() : std::numeric_limits<double>::infinity();
      for (const auto& [dj, di] : offs) {
        const int jj = j + dj;
        if (jj < 0 || jj >= R) continue;
        const int ii = ((i + di) % C + C) % C;
        best = dilate ? std::max(best, in(jj, ii)) : std::min(best, in(jj, ii));
      }
      out(j, i) = best;
    }
  return out;
}

Mask dilate_mask(const Mask& m, int steps, const Mask& allowed) {
  Mask out = m;
  const int R = static_cast<int>(m.rows()), C = static_cast<int>(m.cols());
  for (int s = 0; s < steps; ++s) {
    Mask next = out;
    for (int j = 0; j < R; ++j)
      for (int i = 0; i < C; ++i) {
        if (out(j, i) || !allowed(j, i)) continue;
        const bool nb = (j > 0 && out(j - 1, i)) || (j + 1 < R && out(j + 1, i)) || out(j, (i + 1) % C) ||
                        out(j, (i + C - 1) % C);
        if (nb) next(j, i) = true;
      }
    out = std::move(next);
  }
  return out;
}

void write_gray_png(const std::vector<unsigned char>& pixels, int w, int h, const std::filesystem::path& path) {
  std::string bytes;
  auto sink = [](void* ctx, void* data, int size) {
    static_cast<std::string*>(ctx)->append(static_cast<const char*>(data), static_cast<std::size_t>(size));
  };
  if (!stbi_write_png_to_func(sink, &bytes, w, h, 1, pixels.data(), w))
    throw IoError(path.string() + ": cannot encode the PNG image");
  io::write_file_atomic(path, bytes);
}

}  // namespace

SkullAxis skull_axis(const TriMesh& skull, const SkullAxisOptions& options) {
  if (skull.num_faces() == 0) throw InvalidInput("skull axis: the skull mesh has no faces");
  // Area-weighted moments of the surface (triangle centroids).
  double total = 0;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  std::vector<double> area(skull.num_faces());
  for (int f = 0; f < skull.num_faces(); ++f) {
    const Eigen::Vector3d a = skull.V.row(skull.F(f, 0)), b = skull.V.row(skull.F(f, 1)), c = skull.V.row(skull.F(f, 2));
    area[f] = 0.5 * (b - a).cross(c - a).norm();
    total += area[f];
    mean += area[f] * (a + b + c) / 3.0;
  }
  if (!(total > 0)) throw InvalidInput("skull axis: the skull mesh has zero area");
  mean /= total;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (int f = 0; f < skull.num_faces(); ++f) {
    const Eigen::Vector3d c =
        (skull.V.row(skull.F(f, 0)) + skull.V.row(skull.F(f, 1)) + skull.V.row(skull.F(f, 2))).transpose() / 3.0 - mean;
    cov += area[f] * c * c.transpose();
  }
  cov /= total;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  SkullAxis out;
  out.moments = es.eigenvalues();
  const Eigen::Vector3d sup = options.superior.normalized();
  int best = 0;
  for (int k = 1; k < 3; ++k)
    if (std::abs(es.eigenvectors().col(k).dot(sup)) > std::abs(es.eigenvectors().col(best).dot(sup))) best = k;
  Eigen::Vector3d up = es.eigenvectors().col(best);
  if (up.dot(sup) < 0) up = -up;
  double gap = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 3; ++k)
    if (k != best)
      gap = std::min(gap, std::abs(out.moments[k] - out.moments[best]) / std::max(out.moments[k], out.moments[best]));
  const double tilt = std::acos(std::clamp(up.dot(sup), -1.0, 1.0)) * 180.0 / M_PI;
  out.from_principal_axes = tilt <= options.max_tilt_degrees && gap >= options.min_eigen_gap;
  if (!out.from_principal_axes) up = sup;
  out.tilt_degrees = std::acos(std::clamp(up.dot(sup), -1.0, 1.0)) * 180.0 / M_PI;
  Eigen::Vector3d front = options.anterior - options.anterior.dot(up) * up;
  if (front.norm() < 1e-9) throw InvalidInput("skull axis: the anterior direction is parallel to the vertical axis");
  out.frame.origin = mean;
  out.frame.up = up;
  out.frame.front = front.normalized();
  return out;
}

double RangeMap::angle(int column) const { return 2.0 * M_PI * column / columns; }

Eigen::Vector3d RangeMap::point(int row, int column, double radius) const {
  const double t = angle(column);
  return frame.origin + height(row) * frame.up + radius * (std::cos(t) * frame.front + std::sin(t) * frame.side());
}

RangeMap cylindrical_range_map(const TriMesh& skull, const CylinderFrame& frame, const RangeMapOptions& options) {
  if (skull.num_faces() == 0) throw InvalidInput("range map: the skull mesh has no faces");
  if (options.rows < 2 || options.columns < 3) throw InvalidInput("range map: needs at least 2 rows and 3 columns");
  RangeMap map;
  map.frame = frame;
  map.frame.up.normalize();
  map.frame.front = (frame.front - frame.front.dot(map.frame.up) * map.frame.up).normalized();
  map.rows = options.rows;
  map.columns = options.columns;
  const Eigen::Vector3d o = map.frame.origin, u = map.frame.up;
  double hmin = std::numeric_limits<double>::infinity(), hmax = -hmin, rmax = 0;
  for (int v = 0; v < skull.num_vertices(); ++v) {
    const Eigen::Vector3d d = skull.V.row(v).transpose() - o;
    const double h = d.dot(u);
    hmin = std::min(hmin, h);
    hmax = std::max(hmax, h);
    rmax = std::max(rmax, (d - h * u).norm());
  }
  map.top = std::isnan(options.top) ? hmax : options.top;
  map.bottom = std::isnan(options.bottom) ? hmin : options.bottom;
  if (!(map.top > map.bottom)) throw InvalidInput("range map: the top must lie above the bottom");

  auto t0 = Clock::now();
  // Rays only: the closest-point BVH is never built.
  MeshIndexOptions index_options;
  index_options.lazy_closest_point = true;
  const MeshIndex index(skull, index_options);
  index.prepare_ray_queries();
  map.build_seconds = seconds_since(t0);
  report_progress(options.reporter, "range map", 0.5);

  // Rays start outside the skull and run towards the axis: the first hit is
  // the intersection farthest from the axis.
  const double R = rmax * 1.01 + 1.0;
  const int n = map.rows * map.columns;
  RowMatX3d origins(n, 3), dirs(n, 3);
  for (int j = 0; j < map.rows; ++j)
    for (int i = 0; i < map.columns; ++i) {
      const Eigen::Vector3d radial = map.point(j, i, 1.0) - (o + map.height(j) * u);
      origins.row(j * map.columns + i) = (o + map.height(j) * u + R * radial).transpose();
      dirs.row(j * map.columns + i) = -radial.transpose();
    }
  t0 = Clock::now();
  RaySegment seg;
  seg.tnear = 0.0;
  seg.tfar = R;
  const RayHits hits = index.first_hits(origins, dirs, seg, options.threads);
  map.cast_seconds = seconds_since(t0);
  map.r.setZero(map.rows, map.columns);
  map.face.setConstant(map.rows, map.columns, -1);
  for (int j = 0; j < map.rows; ++j)
    for (int i = 0; i < map.columns; ++i) {
      const int k = j * map.columns + i;
      if (hits.face[k] < 0) continue;
      map.r(j, i) = std::max(0.0, R - hits.t[k]);
      map.face(j, i) = hits.face[k];
      ++map.hits;
    }
  report_progress(options.reporter, "range map", 1.0);
  return map;
}

FaceMasks automatic_masks(const RangeMap& map, const AutoMaskOptions& options) {
  const int R = map.rows, C = map.columns;
  FaceMasks m;
  m.discard.setConstant(R, C, false);
  m.fill.setConstant(R, C, false);
  // The back of the skull.
  if (options.discard_back_degrees > 0)
    for (int i = 0; i < C; ++i) {
      const double deg = std::abs(std::remainder(map.angle(i) * 180.0 / M_PI - 180.0, 360.0));
      if (deg <= options.discard_back_degrees) m.discard.col(i).setConstant(true);
    }
  // Mostly empty rows at the top and bottom.
  auto row_sparse = [&](int j) {
    int hits = 0, cols = 0;
    for (int i = 0; i < C; ++i)
      if (!m.discard(j, i)) {
        ++cols;
        hits += map.r(j, i) > 0;
      }
    return cols == 0 || hits < options.min_row_hit_fraction * cols;
  };
  for (int j = 0; j < R && row_sparse(j); ++j) m.discard.row(j).setConstant(true);
  for (int j = R - 1; j >= 0 && row_sparse(j); --j) m.discard.row(j).setConstant(true);

  std::vector<double> known;
  for (int j = 0; j < R; ++j)
    for (int i = 0; i < C; ++i)
      if (map.r(j, i) > 0) known.push_back(map.r(j, i));
  const double rtyp = std::max(median_of(known), 1e-9);
  const double col_pitch = rtyp * 2.0 * M_PI / C, row_pitch = (map.top - map.bottom) / R;
  const double a = options.cavity_radius / col_pitch, b = options.cavity_radius / row_pitch;
  const Eigen::MatrixXd closing = morph(morph(map.r, a, b, true), a, b, false);
  const Eigen::MatrixXd opening = morph(morph(map.r, a, b, false), a, b, true);
  Mask allowed = m.discard.unaryExpr([](bool d) { return !d; });
  for (int j = 0; j < R; ++j)
    for (int i = 0; i < C; ++i) {
      if (m.discard(j, i)) continue;
      const double r = map.r(j, i);
      if (r <= 0 || closing(j, i) - r > options.cavity_depth || r - opening(j, i) > options.spike_height)
        m.fill(j, i) = true;
    }
  m.fill = dilate_mask(m.fill, options.fill_dilation, allowed);
  return m;
}

MembraneResult membrane_fill_grid(const Eigen::MatrixXd& values, const Mask& fill, const Mask& discard, double dx,
                                  double dy, bool wrap) {
  const auto t0 = Clock::now();
  const int R = static_cast<int>(values.rows()), C = static_cast<int>(values.cols());
  if (fill.rows() != R || fill.cols() != C || discard.rows() != R || discard.cols() != C)
    throw InvalidInput("membrane: the masks must have the size of the map (" + std::to_string(R) + " x " +
                       std::to_string(C) + ")");
  if (!(dx > 0) || !(dy > 0)) throw InvalidInput("membrane: grid spacings must be positive");
  MembraneResult out;
  out.r = values;
  const double wx = 1.0 / (dx * dx), wy = 1.0 / (dy * dy);
  auto neighbours = [&](int j, int i, auto&& visit) {
    if (j > 0) visit(j - 1, i, wy);
    if (j + 1 < R) visit(j + 1, i, wy);
    if (i > 0) visit(j, i - 1, wx);
    else if (wrap && C > 2) visit(j, C - 1, wx);
    if (i + 1 < C) visit(j, i + 1, wx);
    else if (wrap && C > 2) visit(j, 0, wx);
  };
  auto unknown = [&](int j, int i) { return fill(j, i) && !discard(j, i); };

  // Components of unknowns; those without a known neighbour get the median.
  std::vector<int> comp(static_cast<std::size_t>(R) * C, -1);
  std::vector<char> comp_anchored;
  std::vector<double> known_values;
  for (int j = 0; j < R; ++j)
    for (int i = 0; i < C; ++i)
      if (!fill(j, i) && !discard(j, i)) known_values.push_back(values(j, i));
  const double median = median_of(known_values);
  int ncomp = 0;
  for (int j0 = 0; j0 < R; ++j0)
    for (int i0 = 0; i0 < C; ++i0) {
      if (!unknown(j0, i0) || comp[j0 * C + i0] >= 0) continue;
      bool anchored = false;
      std::queue<std::pair<int, int>> q;
      q.push({j0, i0});
      comp[j0 * C + i0] = ncomp;
      while (!q.empty()) {
        const auto [j, i] = q.front();
        q.pop();
        neighbours(j, i, [&](int jj, int ii, double) {
          if (discard(jj, ii)) return;
          if (!fill(jj, ii)) {
            anchored = true;
            return;
          }
          if (comp[jj * C + ii] < 0) {
            comp[jj * C + ii] = ncomp;
            q.push({jj, ii});
          }
        });
      }
      comp_anchored.push_back(anchored);
      ++ncomp;
    }
  std::vector<int> id(static_cast<std::size_t>(R) * C, -1);
  int n = 0;
  for (int j = 0; j < R; ++j)
    for (int i = 0; i < C; ++i) {
      if (!unknown(j, i)) continue;
      if (comp_anchored[comp[j * C + i]]) id[j * C + i] = n++;
      else out.r(j, i) = median;
    }
  for (int c = 0; c < ncomp; ++c) out.isolated_components += !comp_anchored[c];
  out.unknowns = n;
  if (n > 0) {
    std::vector<Eigen::Triplet<double>> trip;
    trip.reserve(static_cast<std::size_t>(n) * 5);
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(n);
    for (int j = 0; j < R; ++j)
      for (int i = 0; i < C; ++i) {
        const int p = id[j * C + i];
        if (p < 0) continue;
        double diag = 0;
        neighbours(j, i, [&](int jj, int ii, double w) {
          if (discard(jj, ii)) return;
          diag += w;
          const int q = id[jj * C + ii];
          if (q >= 0) trip.emplace_back(p, q, -w);
          else rhs[p] += w * values(jj, ii);
        });
        trip.emplace_back(p, p, diag);
      }
    Eigen::SparseMatrix<double> A(n, n);
    A.setFromTriplets(trip.begin(), trip.end());
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(A);
    if (solver.info() != Eigen::Success) throw ProcessingError("membrane: the sparse factorisation failed");
    const Eigen::VectorXd x = solver.solve(rhs);
    if (solver.info() != Eigen::Success) throw ProcessingError("membrane: the sparse solve failed");
    for (int j = 0; j < R; ++j)
      for (int i = 0; i < C; ++i)
        if (id[j * C + i] >= 0) out.r(j, i) = x[id[j * C + i]];
  }
  out.seconds = seconds_since(t0);
  return out;
}

MembraneResult membrane_fill(const RangeMap& map, const Mask& fill, const Mask& discard) {
  std::vector<double> known;
  for (int j = 0; j < map.rows; ++j)
    for (int i = 0; i < map.columns; ++i)
      if (map.r(j, i) > 0) known.push_back(map.r(j, i));
  const double rtyp = known.empty() ? 1.0 : median_of(known);
  const double dx = std::max(rtyp, 1e-9) * 2.0 * M_PI / map.columns;
  const double dy = (map.top - map.bottom) / map.rows;
  return membrane_fill_grid(map.r, fill, discard, dx, dy, true);
}

TriMesh exosurface_mesh(const RangeMap& map, const Eigen::MatrixXd& r, const Mask& discard) {
  const int R = map.rows, C = map.columns;
  if (r.rows() != R || r.cols() != C || discard.rows() != R || discard.cols() != C)
    throw InvalidInput("exosurface: the range values and mask must have the size of the map");
  Eigen::MatrixXi vid = Eigen::MatrixXi::Constant(R, C, -1);
  int nv = 0;
  for (int j = 0; j < R; ++j)
    for (int i = 0; i < C; ++i)
      if (!discard(j, i) && r(j, i) > 0) vid(j, i) = nv++;
  TriMesh mesh;
  mesh.V.resize(nv, 3);
  for (int j = 0; j < R; ++j)
    for (int i = 0; i < C; ++i)
      if (vid(j, i) >= 0) mesh.V.row(vid(j, i)) = map.point(j, i, r(j, i)).transpose();
  std::vector<int> tris;
  tris.reserve(static_cast<std::size_t>(6) * R * C);
  auto add = [&](int a, int b, int c) { tris.insert(tris.end(), {a, b, c}); };
  for (int j = 0; j + 1 < R; ++j)
    for (int i = 0; i < C; ++i) {
      const int i1 = (i + 1) % C;
      const int a = vid(j, i), b = vid(j, i1), c = vid(j + 1, i), d = vid(j + 1, i1);
      const int kept = (a >= 0) + (b >= 0) + (c >= 0) + (d >= 0);
      if (kept == 4) {
        add(a, c, b);
        add(b, c, d);
      } else if (kept == 3) {
        if (a < 0) add(b, c, d);
        else if (b < 0) add(a, c, d);
        else if (c < 0) add(a, d, b);
        else add(a, c, b);
      }
    }
  mesh.F.resize(static_cast<Eigen::Index>(tris.size() / 3), 3);
  std::copy(tris.begin(), tris.end(), mesh.F.data());
  return mesh;
}

void write_mask_png(const Mask& mask, const std::filesystem::path& path) {
  const int R = static_cast<int>(mask.rows()), C = static_cast<int>(mask.cols());
  std::vector<unsigned char> px(static_cast<std::size_t>(R) * C);
  for (int j = 0; j < R; ++j)
    for (int i = 0; i < C; ++i) px[static_cast<std::size_t>(j) * C + i] = mask(j, i) ? 0 : 255;
  write_gray_png(px, C, R, path);
}

Mask read_mask_png(const std::filesystem::path& path, int rows, int columns) {
  int w = 0, h = 0, n = 0;
  unsigned char* data = stbi_load(path.string().c_str(), &w, &h, &n, 1);
  if (!data) throw IoError(path.string() + ": cannot read the mask image (" + std::string(stbi_failure_reason()) + ")");
  if (w != columns || h != rows) {
    stbi_image_free(data);
    throw InvalidInput(path.string() + ": the mask is " + std::to_string(w) + " x " + std::to_string(h) +
                       " pixels but the range map is " + std::to_string(columns) + " x " + std::to_string(rows));
  }
  Mask m(rows, columns);
  for (int j = 0; j < rows; ++j)
    for (int i = 0; i < columns; ++i) m(j, i) = data[static_cast<std::size_t>(j) * columns + i] < 128;
  stbi_image_free(data);
  return m;
}

void write_range_map_png(const Eigen::MatrixXd& r, const std::filesystem::path& path) {
  const int R = static_cast<int>(r.rows()), C = static_cast<int>(r.cols());
  const double mx = std::max(r.maxCoeff(), 1e-12);
  std::vector<unsigned char> px(static_cast<std::size_t>(R) * C);
  for (int j = 0; j < R; ++j)
    for (int i = 0; i < C; ++i)
      px[static_cast<std::size_t>(j) * C + i] =
          static_cast<unsigned char>(std::lround(std::clamp(r(j, i) / mx, 0.0, 1.0) * 255.0));
  write_gray_png(px, C, R, path);
}

}  // namespace headforge::anatomy
