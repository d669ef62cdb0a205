#include "headforge/scansim/scan_sim.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>

#include "headforge/core/errors.h"
#include "headforge/core/geometry.h"
#include "headforge/viz/render.h"

namespace headforge::scansim {

namespace {

constexpr double kDeg = M_PI / 180.0;

void check_fraction(double v, const char* name) {
  if (!(v >= 0.0 && v <= 1.0)) throw InvalidInput(std::string("scan simulation: ") + name + " must be in [0, 1]");
}

/// One orthographic depth buffer seen from direction `dir` (head → sensor).
class DepthView {
 public:
  DepthView(const TriMesh& mesh, const Aabb& box, const Eigen::Vector3d& dir, const Eigen::Vector3d& up,
            int resolution)
      : renderer_(viz::fit_camera(box, -dir, up, resolution, resolution, 0.02)) {
    viz::MeshStyle style;
    style.shade = false;
    renderer_.draw_mesh(mesh, style);
  }
  /// Whether p is no deeper than the buffer's surface plus `tolerance`.
  bool sees(const Eigen::Vector3d& p, double tolerance) const {
    const Eigen::Vector3d s = renderer_.project(p);
    const double zb = renderer_.depth(static_cast<int>(std::floor(s.x())), static_cast<int>(std::floor(s.y())));
    return s.z() <= zb + tolerance;
  }

 private:
  viz::Renderer renderer_;
};

/// A view's sensors: one depth buffer, or two for a triangulating pair.
struct ViewSensors {
  std::vector<DepthView> buffers;
  std::vector<Eigen::Vector3d> dirs;
};

/// The mesh drawn into the depth buffers.
TriMesh occluder_mesh(const TriMesh& mesh, const ScanOptions& o) {
  if (o.occluder_faces.empty()) return mesh;
  TriMesh m;
  m.V = mesh.V;
  m.F.resize(static_cast<Eigen::Index>(o.occluder_faces.size()), 3);
  for (size_t i = 0; i < o.occluder_faces.size(); ++i) m.F.row(static_cast<Eigen::Index>(i)) = mesh.F.row(o.occluder_faces[i]);
  return m;
}

ViewSensors make_sensors(const TriMesh& mesh, const Aabb& box, const View& v, const ScanOptions& o) {
  ViewSensors s;
  const Eigen::Vector3d up = o.head_to_mesh.linear() * Eigen::Vector3d::UnitY();
  if (o.baseline_deg > 0.0) {
    for (double side : {-0.5, 0.5}) s.dirs.push_back(view_direction({v.azimuth_deg + side * o.baseline_deg, v.elevation_deg}, o.head_to_mesh));
  } else {
    s.dirs.push_back(view_direction(v, o.head_to_mesh));
  }
  for (const Eigen::Vector3d& d : s.dirs) s.buffers.emplace_back(mesh, box, d, up, o.resolution);
  return s;
}

bool sensors_see(const ViewSensors& s, const Eigen::Vector3d& p, const Eigen::Vector3d& n, double tolerance,
                 double min_cos) {
  for (size_t k = 0; k < s.buffers.size(); ++k) {
    if (min_cos > -1.0 && std::abs(n.dot(s.dirs[k])) < min_cos) return false;
    if (!s.buffers[k].sees(p, tolerance)) return false;
  }
  return true;
}

void validate(const TriMesh& mesh, const ScanOptions& o) {
  if (mesh.num_faces() == 0 || mesh.num_vertices() == 0) throw InvalidInput("scan simulation: the mesh has no faces");
  validate_mesh(mesh, "scan simulation mesh");
  if (o.views.empty()) throw InvalidInput("scan simulation: no views");
  if (o.points < 1) throw InvalidInput("scan simulation: points must be at least 1");
  if (o.resolution < 16 || o.resolution > 8192) throw InvalidInput("scan simulation: resolution must be in 16..8192");
  if (!(o.depth_tolerance >= 0.0)) throw InvalidInput("scan simulation: depth_tolerance must be non-negative");
  if (!(o.noise >= 0.0) || !(o.noise_sigma >= 0.0)) throw InvalidInput("scan simulation: noise must be non-negative");
  if (!(o.misregistration_deg >= 0.0) || !(o.misregistration >= 0.0))
    throw InvalidInput("scan simulation: misregistration must be non-negative");
  if (!(o.outlier_margin >= 0.0)) throw InvalidInput("scan simulation: outlier_margin must be non-negative");
  if (!(o.baseline_deg >= 0.0)) throw InvalidInput("scan simulation: baseline_deg must be non-negative");
  check_fraction(o.outliers, "outliers");
  check_fraction(o.hair_removal, "hair_removal");
  check_fraction(o.neck_cut, "neck_cut");
  check_fraction(o.chin_removal, "chin_removal");
  check_fraction(o.ear_removal, "ear_removal");
  for (int f : o.sample_faces)
    if (f < 0 || f >= mesh.num_faces()) throw InvalidInput("scan simulation: sample face out of range");
  for (int f : o.occluder_faces)
    if (f < 0 || f >= mesh.num_faces()) throw InvalidInput("scan simulation: occluder face out of range");
}

}  // namespace

const char* preset_name(Preset p) {
  switch (p) {
    case Preset::Clean: return "clean";
    case Preset::Typical: return "typical";
    case Preset::Hard: return "hard";
    case Preset::Realistic: return "realistic";
  }
  return "?";
}

Preset parse_preset(const std::string& name) {
  for (Preset p : {Preset::Clean, Preset::Typical, Preset::Hard, Preset::Realistic})
    if (name == preset_name(p)) return p;
  throw InvalidInput("unknown scan preset '" + name + "' (expected clean, typical, hard or realistic)");
}

ScanOptions preset_options(Preset preset, int points, unsigned seed) {
  ScanOptions o;
  o.points = points;
  o.seed = seed;
  switch (preset) {
    case Preset::Clean:
      // A careful capture: all around at two heights, nearly noise-free.
      for (double el : {-20.0, 15.0})
        for (double az : {0.0, 45.0, -45.0, 90.0, -90.0, 135.0, -135.0, 180.0}) o.views.push_back({az, el});
      o.views.push_back({0.0, 80.0});
      o.max_incidence_deg = 85.0;
      o.noise = 0.0002;
      o.neck_cut = 0.10;
      break;
    case Preset::Typical:
      // A studio structured-light rig: the face and sides well covered, the
      // back less; hair, cavities and the chin underside missing.
      for (double az : {0.0, 45.0, -45.0, 90.0, -90.0, 135.0, -135.0, 180.0}) o.views.push_back({az, 15.0});
      for (double az : {0.0, 60.0, -60.0}) o.views.push_back({az, -20.0});
      o.baseline_deg = 12.0;
      o.max_incidence_deg = 75.0;
      o.noise = 0.0005;
      o.outliers = 0.005;
      o.misregistration_deg = 0.05;
      o.misregistration = 0.0002;
      o.hair_removal = 0.8;
      o.hair_top = 0.35;
      o.hair_back_above = 0.2;
      o.neck_cut = 0.10;
      o.chin_removal = 0.6;
      o.ear_removal = 0.7;
      break;
    case Preset::Hard:
      // A quick hand-held capture: fewer views, more noise and outliers.
      for (double az : {0.0, 60.0, -60.0, 120.0, -120.0}) o.views.push_back({az, 10.0});
      o.views.push_back({0.0, -25.0});
      o.baseline_deg = 20.0;
      o.max_incidence_deg = 70.0;
      o.noise = 0.001;
      o.outliers = 0.02;
      o.misregistration_deg = 0.2;
      o.misregistration = 0.0005;
      o.hair_removal = 0.95;
      o.hair_top = 0.2;
      o.hair_back_above = 0.0;
      o.neck_cut = 0.15;
      o.chin_removal = 0.9;
      o.ear_removal = 0.95;
      break;
    case Preset::Realistic:
      // The peers' "Realistic scan" (docs/scansim.md); mesh units must be mm.
      for (double el : {-20.0, 15.0})
        for (double az : {0.0, 45.0, -45.0, 90.0, -90.0, 135.0, -135.0}) o.views.push_back({az, el});
      o.resolution = 700;
      o.depth_tolerance = 0.004;
      o.max_incidence_deg = 180.0;  // visibility by the depth buffer alone
      o.noise_sigma = 0.3;
      o.outliers = 0.003;
      o.outlier_margin = 0.1;
      o.hair_removal = 0.85;
      o.hair_top = 0.35;
      o.hair_back_above = 0.0;
      o.neck_cut = 0.12;
      break;
  }
  return o;
}

Eigen::Vector3d view_direction(const View& v, const Eigen::Isometry3d& head_to_mesh) {
  const double az = v.azimuth_deg * kDeg, el = v.elevation_deg * kDeg;
  const Eigen::Vector3d d(std::cos(el) * std::sin(az), std::sin(el), std::cos(el) * std::cos(az));
  return (head_to_mesh.linear() * d).normalized();
}

std::vector<char> view_visibility(const TriMesh& mesh, const RowMatX3d& points, const RowMatX3d& normals,
                                  const View& view, const ScanOptions& o) {
  const Aabb box = bounding_box(mesh.V);
  const ViewSensors s = make_sensors(occluder_mesh(mesh, o), box, view, o);
  const double tol = o.depth_tolerance * box.diagonal();
  const double min_cos = o.max_incidence_deg >= 180.0 ? -2.0 : std::cos(o.max_incidence_deg * kDeg);
  std::vector<char> out(static_cast<size_t>(points.rows()), 0);
#pragma omp parallel for schedule(static)
  for (Eigen::Index i = 0; i < points.rows(); ++i)
    out[static_cast<size_t>(i)] = sensors_see(s, points.row(i).transpose(), normals.row(i).transpose(), tol, min_cos);
  return out;
}

ScanResult simulate_scan(const TriMesh& mesh, const ScanOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  validate(mesh, o);
  ScanResult r;
  const Aabb box = bounding_box(mesh.V);
  r.diagonal = box.diagonal();
  if (!(r.diagonal > 0.0)) throw InvalidInput("scan simulation: the mesh has zero extent");
  r.noise_sigma = o.noise_sigma > 0.0 ? o.noise_sigma : o.noise * r.diagonal;
  const double tol = o.depth_tolerance * r.diagonal;
  const double min_cos = o.max_incidence_deg >= 180.0 ? -2.0 : std::cos(o.max_incidence_deg * kDeg);

  // Head frame box (for the holes).
  const Eigen::Isometry3d mesh_to_head = o.head_to_mesh.inverse();
  const RowMatX3d Vh = (mesh.V * mesh_to_head.linear().transpose()).rowwise() + mesh_to_head.translation().transpose();
  const Aabb hb = bounding_box(Vh);
  const Eigen::Vector3d hc = hb.center(), lo = hb.min, hi = hb.max;

  std::vector<ViewSensors> sensors;
  const TriMesh occluder = occluder_mesh(mesh, o);
  for (size_t v = 0; v < o.views.size(); ++v) {
    sensors.push_back(make_sensors(occluder, box, o.views[v], o));
    report_progress(o.reporter, "scan views", double(v + 1) / double(o.views.size()));
  }

  // Area-weighted face sampling.
  const Eigen::VectorXd area = face_areas(mesh);
  std::vector<int> faces = o.sample_faces;
  if (faces.empty()) {
    faces.resize(static_cast<size_t>(mesh.num_faces()));
    for (int f = 0; f < mesh.num_faces(); ++f) faces[static_cast<size_t>(f)] = f;
  }
  std::vector<double> cdf(faces.size());
  double acc = 0.0;
  for (size_t i = 0; i < faces.size(); ++i) cdf[i] = (acc += std::max(0.0, area[faces[i]]));
  if (!(acc > 0.0)) throw InvalidInput("scan simulation: the sampled faces have zero area");
  const RowMatX3d FN = face_normals(mesh);

  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::normal_distribution<double> N01(0.0, 1.0);

  // Per-view misregistration.
  r.view_motion.resize(o.views.size(), Eigen::Isometry3d::Identity());
  for (auto& m : r.view_motion) {
    Eigen::Vector3d axis(N01(rng), N01(rng), N01(rng)), shift(N01(rng), N01(rng), N01(rng));
    if (axis.norm() < 1e-12) axis = Eigen::Vector3d::UnitY();
    if (shift.norm() < 1e-12) shift = Eigen::Vector3d::UnitX();
    const Eigen::Vector3d c = box.center();
    m = Eigen::Translation3d(c + o.misregistration * r.diagonal * shift.normalized()) *
        Eigen::AngleAxisd(o.misregistration_deg * kDeg, axis.normalized()) * Eigen::Translation3d(-c);
  }

  const int n_out = static_cast<int>(std::lround(o.outliers * o.points));
  const int n_surface = o.points - n_out;
  std::vector<int> src_face;
  std::vector<Eigen::Vector3d> src_bary, clean;
  std::vector<int> src_view;
  src_face.reserve(static_cast<size_t>(n_surface));
  src_bary.reserve(static_cast<size_t>(n_surface));
  clean.reserve(static_cast<size_t>(n_surface));
  src_view.reserve(static_cast<size_t>(n_surface));

  struct Candidate {
    int face;
    Eigen::Vector3d bary, p, n;
    double u_hole, u_view;
  };
  const int nviews = static_cast<int>(o.views.size());
  while (static_cast<int>(src_face.size()) < n_surface) {
    const int needed = n_surface - static_cast<int>(src_face.size());
    const int batch = std::max(4096, needed + needed / 2);
    std::vector<Candidate> cand(static_cast<size_t>(batch));
    for (Candidate& c : cand) {
      const double x = U(rng) * acc;
      const size_t i = std::min(faces.size() - 1, static_cast<size_t>(std::lower_bound(cdf.begin(), cdf.end(), x) - cdf.begin()));
      c.face = faces[i];
      double a = U(rng), b = U(rng);
      if (a + b > 1.0) {
        a = 1.0 - a;
        b = 1.0 - b;
      }
      c.bary = Eigen::Vector3d(1.0 - a - b, a, b);
      c.p = c.bary[0] * mesh.V.row(mesh.F(c.face, 0)).transpose() + c.bary[1] * mesh.V.row(mesh.F(c.face, 1)).transpose() +
            c.bary[2] * mesh.V.row(mesh.F(c.face, 2)).transpose();
      c.n = FN.row(c.face).transpose();
      c.u_hole = U(rng);
      c.u_view = U(rng);
    }
    // Holes (cheap, sequential-free of random draws) and visibility.
    std::vector<int> chosen(static_cast<size_t>(batch), -1);  // view, -1 unseen, -2 hole
#pragma omp parallel for schedule(static)
    for (int i = 0; i < batch; ++i) {
      const Candidate& c = cand[static_cast<size_t>(i)];
      const Eigen::Vector3d q = mesh_to_head * c.p;
      const Eigen::Vector3d nh = mesh_to_head.linear() * c.n;
      bool hole = false;
      if (q.y() < lo.y() + o.neck_cut * (hi.y() - lo.y())) hole = true;
      const bool hair = q.y() > hc.y() + o.hair_top * (hi.y() - hc.y()) ||
                        (q.y() > hc.y() + o.hair_back_above * (hi.y() - hc.y()) && q.z() < hc.z());
      if (hair && c.u_hole < o.hair_removal) hole = true;
      if (nh.y() < -0.5 && q.y() < hc.y() && q.z() > hc.z() && c.u_hole < o.chin_removal) hole = true;
      if (nh.z() < -0.3 && std::abs(q.x() - hc.x()) > 0.55 * (hi.x() - hc.x()) &&
          std::abs(q.y() - hc.y()) < 0.3 * (hi.y() - hc.y()) && c.u_hole < o.ear_removal)
        hole = true;
      if (hole) {
        chosen[static_cast<size_t>(i)] = -2;
        continue;
      }
      int seen[64];
      int m = 0;
      for (int v = 0; v < nviews && m < 64; ++v)
        if (sensors_see(sensors[static_cast<size_t>(v)], c.p, c.n, tol, min_cos)) seen[m++] = v;
      if (m > 0) chosen[static_cast<size_t>(i)] = seen[std::min(m - 1, static_cast<int>(c.u_view * m))];
    }
    for (int i = 0; i < batch && static_cast<int>(src_face.size()) < n_surface; ++i) {
      ++r.samples_drawn;
      const int v = chosen[static_cast<size_t>(i)];
      if (v == -2) {
        ++r.samples_in_holes;
        continue;
      }
      if (v == -1) {
        ++r.samples_unseen;
        continue;
      }
      const Candidate& c = cand[static_cast<size_t>(i)];
      src_face.push_back(c.face);
      src_bary.push_back(c.bary);
      clean.push_back(c.p);
      src_view.push_back(v);
    }
    if (r.samples_drawn >= 10000 && static_cast<double>(src_face.size()) < 1e-4 * r.samples_drawn)
      throw InvalidInput("scan simulation: the views see almost none of the mesh");
    report_progress(o.reporter, "scan samples", double(src_face.size()) / double(std::max(1, n_surface)));
  }

  // Points: misregistration, noise; then outliers; then a shuffle.
  const int n = o.points;
  std::vector<Eigen::Vector3d> pts(static_cast<size_t>(n)), cl(static_cast<size_t>(n));
  std::vector<int> face(static_cast<size_t>(n), -1), view(static_cast<size_t>(n), -1);
  std::vector<Eigen::Vector3d> bary(static_cast<size_t>(n), Eigen::Vector3d::Constant(-1.0));
  for (int i = 0; i < n_surface; ++i) {
    const size_t k = static_cast<size_t>(i);
    const Eigen::Vector3d noise(N01(rng), N01(rng), N01(rng));
    pts[k] = r.view_motion[static_cast<size_t>(src_view[k])] * clean[k] + r.noise_sigma * noise;
    cl[k] = clean[k];
    face[k] = src_face[k];
    bary[k] = src_bary[k];
    view[k] = src_view[k];
  }
  const Eigen::Vector3d omin = box.min - Eigen::Vector3d::Constant(o.outlier_margin * r.diagonal);
  const Eigen::Vector3d oext = box.extent() + Eigen::Vector3d::Constant(2.0 * o.outlier_margin * r.diagonal);
  for (int i = n_surface; i < n; ++i) {
    const size_t k = static_cast<size_t>(i);
    pts[k] = omin + Eigen::Vector3d(U(rng), U(rng), U(rng)).cwiseProduct(oext);
    cl[k] = pts[k];
  }
  std::vector<int> order(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) order[static_cast<size_t>(i)] = i;
  std::shuffle(order.begin(), order.end(), rng);

  r.cloud.P.resize(n, 3);
  r.clean.resize(n, 3);
  r.bary.resize(n, 3);
  r.source_face.resize(n);
  r.view.resize(n);
  for (int i = 0; i < n; ++i) {
    const size_t k = static_cast<size_t>(order[static_cast<size_t>(i)]);
    r.cloud.P.row(i) = pts[k].transpose();
    r.clean.row(i) = cl[k].transpose();
    r.bary.row(i) = bary[k].transpose();
    r.source_face[i] = face[k];
    r.view[i] = view[k];
  }
  r.cloud.scalars["source_face"] = r.source_face.cast<double>();
  r.cloud.scalars["bary0"] = r.bary.col(0);
  r.cloud.scalars["bary1"] = r.bary.col(1);
  r.cloud.scalars["bary2"] = r.bary.col(2);
  r.cloud.scalars["view"] = r.view.cast<double>();
  r.surface_points = n_surface;
  r.outlier_points = n_out;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace headforge::scansim
