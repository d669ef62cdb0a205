// Scan fitting benchmarks: the initial alignment alone and the whole fit
// (all stages, displaced hierarchy) on a simulated 300,000-point scan of an
// ICT identity, with the ICT neutral skin standing in for the generic head.
// Needs ../shared/data/ict (or $HEADFORGE_DATA); skipped otherwise.
//
//   build/bin/bench_fit --benchmark_counters_tabular=true
//
// Counters: the stage table (mean and max distance in % of the diagonal),
// time per stage, the XOR score, and the mean landmark and vertex errors
// against the known truth in millimetres.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>
#include <optional>
#include <random>

#include "headforge/core/build_paths.h"
#include "headforge/align/registration.h"
#include "headforge/core/geometry.h"
#include "headforge/core/mesh_index.h"
#include "headforge/fit/fit_scan.h"
#include "headforge/fit/generic_model.h"
#include "headforge/generic/annotate.h"
#include "headforge/generic/generic_head.h"
#include "headforge/generic/ict_source.h"
#include "headforge/io/mesh_io.h"
#include "headforge/subdiv/hierarchy.h"

namespace {

using namespace headforge;

std::optional<std::filesystem::path> ict_dir() {
  std::filesystem::path d;
  d = headforge::core::shared_data_dir() / "ict";
  if (!std::filesystem::exists(d / "generic_neutral_mesh.obj")) return std::nullopt;
  return d;
}

// Area-weighted samples, Gaussian noise 0.1% of the diagonal, 0.5% outliers,
// holes at the crown and under the chin (as the tests' scan imitation).
PointCloud sample(const TriMesh& m, int n, unsigned seed) {
  std::mt19937 rng(seed);
  const Eigen::VectorXd area = face_areas(m);
  std::vector<double> cdf(area.size());
  double acc = 0.0;
  for (int f = 0; f < area.size(); ++f) cdf[f] = (acc += area[f]);
  const Aabb box = bounding_box(m.V);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::normal_distribution<double> N(0.0, 0.001 * box.diagonal());
  PointCloud c;
  c.P.resize(n, 3);
  int k = 0;
  const int outliers = n / 200;
  while (k < n - outliers) {
    const int f = static_cast<int>(std::lower_bound(cdf.begin(), cdf.end(), U(rng) * acc) - cdf.begin());
    double a = U(rng), b = U(rng);
    if (a + b > 1.0) a = 1.0 - a, b = 1.0 - b;
    const Eigen::Vector3d p = (1 - a - b) * m.V.row(m.F(f, 0)).transpose() + a * m.V.row(m.F(f, 1)).transpose() +
                              b * m.V.row(m.F(f, 2)).transpose();
    const Eigen::Vector3d q = (p - box.min).cwiseQuotient(box.extent());
    if ((q.y() > 0.86 && q.z() < 0.7) || (q.y() > 0.25 && q.y() < 0.42 && q.z() > 0.45 && q.z() < 0.75)) continue;
    c.P.row(k++) = (p + Eigen::Vector3d(N(rng), N(rng), N(rng))).transpose();
  }
  for (; k < n; ++k) c.P.row(k) = (box.min + Eigen::Vector3d(U(rng), U(rng), U(rng)).cwiseProduct(box.extent())).transpose();
  return c;
}

struct Case {
  fit::FitModel model;
  TriMesh truth;  // identity skin in scan coordinates (mm)
  PointCloud scan;
  std::vector<int> landmarks;
};

const Case* ict_case() {
  static std::optional<Case> c = []() -> std::optional<Case> {
    const auto dir = ict_dir();
    if (!dir) return std::nullopt;
    Case k;
    k.model.control = generic::read_ict_skin(*dir / "generic_neutral_mesh.obj");
    const TriMesh identity = generic::read_ict_skin(*dir / "identity005.obj");
    k.landmarks = generic::read_ict_landmarks68(*dir / "vertex_indices.json");
    // The neck plane 1 cm below the menton, as the generic head's annotations place it.
    k.model.clip_planes = {fit::ClipPlane(0, 1, 0, 8.57)};
    auto box_around = [&](const std::string& name, int first, int last, double pad) {
      Aabb b;
      for (int i = first; i <= last; ++i) b.extend(k.model.control.V.row(k.landmarks[i]).transpose());
      fit::FeatureBox fb;
      fb.name = name;
      fb.center = b.center();
      fb.half_extent = 0.5 * b.extent() + Eigen::Vector3d::Constant(pad);
      return fb;
    };
    k.model.boxes = {box_around("nose", 27, 35, 1.0), box_around("mouth", 48, 67, 0.8)};
    // Millimetres, a yaw of 30° and a shift: not pre-aligned.
    Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
    M.topLeftCorner<3, 3>() = 10.0 * Eigen::AngleAxisd(0.52, Eigen::Vector3d::UnitY()).toRotationMatrix();
    M.topRightCorner<3, 1>() << 35, -20, 400;
    const PointCloud s = sample(identity, 300000, 11);
    k.scan.P = align::transform_points(M, s.P);
    k.truth = identity;
    k.truth.V = align::transform_points(M, identity.V);
    return k;
  }();
  return c ? &*c : nullptr;
}

void BM_InitialAlignment(benchmark::State& state) {
  const Case* c = ict_case();
  if (!c) {
    state.SkipWithError("ICT data not found");
    return;
  }
  fit::SilhouetteAlignOptions o;
  o.clip_planes = c->model.clip_planes;
  fit::SilhouetteAlignResult r;
  for (auto _ : state) r = fit::align_silhouettes(c->model.control, c->scan, o);
  state.counters["xor"] = r.xor_score;
  state.counters["evaluations"] = r.evaluations;
  state.counters["orientation_s"] = r.orientation_seconds;
}
BENCHMARK(BM_InitialAlignment)->Unit(benchmark::kMillisecond)->Iterations(3)->UseRealTime();

void BM_FitScan(benchmark::State& state) {
  const Case* c = ict_case();
  if (!c) {
    state.SkipWithError("ICT data not found");
    return;
  }
  fit::FitOptions o;
  o.levels = static_cast<int>(state.range(0));
  fit::FitResult r;
  for (auto _ : state) r = fit::fit_scan(c->model, c->scan, o);
  for (const auto& s : r.stages) {
    state.counters[s.name + "_mean%"] = s.mean_percent;
    state.counters[s.name + "_max%"] = s.max_percent;
    state.counters[s.name + "_s"] = s.seconds;
  }
  double lm = 0.0;
  for (int i : c->landmarks) lm += (r.control.V.row(i) - c->truth.V.row(i)).norm();
  state.counters["landmark_mm"] = lm / c->landmarks.size();
  state.counters["vertex_mm"] = (r.control.V - c->truth.V).rowwise().norm().mean();
}
BENCHMARK(BM_FitScan)->Arg(1)->Arg(3)->Unit(benchmark::kMillisecond)->Iterations(1)->UseRealTime();

// Option overrides for experiments: HEADFORGE_FIT_OPTIONS="key=value,...".
void apply_overrides(fit::FitOptions& o) {
  const char* env = std::getenv("HEADFORGE_FIT_OPTIONS");
  if (!env) return;
  std::string text(env);
  size_t pos = 0;
  while (pos < text.size()) {
    size_t end = text.find(',', pos);
    if (end == std::string::npos) end = text.size();
    const std::string item = text.substr(pos, end - pos);
    pos = end + 1;
    const size_t eq = item.find('=');
    if (eq == std::string::npos) continue;
    const std::string key = item.substr(0, eq);
    const double v = std::stod(item.substr(eq + 1));
    fit::GlobalFitOptions& g = o.global;
    if (key == "p2plane") g.point_to_plane = v;
    else if (key == "sym") g.mesh_to_scan = v;
    else if (key == "k") g.mesh_to_scan_neighbours = static_cast<int>(v);
    else if (key == "tang") g.mesh_to_scan_tangential = v;
    else if (key == "angle") g.max_normal_angle_degrees = v;
    else if (key == "lam0") g.smoothness_initial = v;
    else if (key == "lam") g.smoothness = v;
    else if (key == "tol") g.tolerance = v;
    else if (key == "maxit") g.max_iterations = static_cast<int>(v);
    else if (key == "minit") g.min_iterations = static_cast<int>(v);
    else if (key == "huber") g.huber_scale = v;
    else if (key == "bind") g.binding = v;
    else if (key == "cons") g.constraint = v;
    else if (key == "bindlength") g.binding_term = v != 0.0 ? fit::BindingTerm::Length : fit::BindingTerm::EdgeVector;
    else if (key == "lmw") g.landmark_weight = v;
    else if (key == "local") o.local_fitting = v != 0.0;
    else if (key == "anchor") o.initial.anchor_top = v != 0.0;
    else if (key == "affine") o.affine_icp_iterations = static_cast<int>(v);
    else if (key == "levels") o.levels = static_cast<int>(v);
    else std::fprintf(stderr, "unknown option override '%s'\n", key.c_str());
  }
}

// The default generic head asset fitted to simulated 300,000-point scans of
// ICT identities (millimetres, yawed, shifted). Correspondence: each ICT skin
// vertex's closest point on the generic control mesh (the asset's ICT
// correspondence), read off the fitted head and compared with the same
// vertex of the identity. On the finest level the point is the closest
// point to its control-level position.
struct GenericCase {
  fit::FitModel model;
  generic::GenericHead head;
  std::vector<generic::SurfacePoint> correspondence;  // per ICT skin vertex
  std::vector<generic::SurfacePoint> landmarks68;
  std::vector<bool> covered;
};

const GenericCase* generic_case() {
  static std::optional<GenericCase> c = []() -> std::optional<GenericCase> {
    const auto dir = ict_dir();
    if (!dir) return std::nullopt;
    GenericCase k;
    k.head = generic::load_generic_head();
    k.model = fit::fit_model_from(k.head);
    const generic::IctHead neutral = generic::load_ict_head(*dir);
    k.correspondence = generic::ict_correspondence(k.head.control, neutral);
    // ICT vertices the generic head covers: within 2 mm of their
    // correspondence on the undeformed control mesh (the ICT neck reaches
    // 70 mm below the generic head's neck boundary).
    k.covered.resize(k.correspondence.size());
    for (size_t i = 0; i < k.correspondence.size(); ++i)
      k.covered[i] = (generic::surface_position(k.head.control, k.correspondence[i]) -
                      neutral.skin.V.row(static_cast<int>(i)).transpose()).norm() <= 2.0;
    const generic::LandmarkSet* set = k.head.annotations.find_landmark_set("multipie68");
    for (const std::string& n : set->landmarks) k.landmarks68.push_back(k.head.annotations.find_landmark(n)->point);
    return k;
  }();
  return c ? &*c : nullptr;
}

struct Errors {
  double face = 0, skin = 0, landmarks = 0, face_control = 0;
};

Eigen::Vector3d on_mesh(const TriMesh& m, const generic::SurfacePoint& p) { return generic::surface_position(m, p); }

void BM_FitGenericHead(benchmark::State& state) {
  const GenericCase* c = generic_case();
  if (!c) {
    state.SkipWithError("ICT data not found");
    return;
  }
  const auto dir = ict_dir();
  const int id = static_cast<int>(state.range(0));
  char name[32];
  std::snprintf(name, sizeof name, "identity%03d.obj", id);
  io::ReadOptions ro;
  ro.read_materials = false;
  const generic::IctHead truth_head =
      generic::ict_head_from_mesh(io::read_mesh(*dir / name, ro), generic::read_ict_landmarks68(*dir / "vertex_indices.json"));
  // Placement: a yaw and a shift that depend on the identity.
  Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
  const double yaw = std::getenv("HEADFORGE_BENCH_YAW") ? std::stod(std::getenv("HEADFORGE_BENCH_YAW")) : 0.3 + 0.1 * id;
  M.topLeftCorner<3, 3>() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()).toRotationMatrix();
  M.topRightCorner<3, 1>() << 35, -20, 400;
  const PointCloud s = sample(truth_head.skin, 300000, 11 + id);
  PointCloud scan;
  scan.P = align::transform_points(M, s.P);
  const RowMatX3d truth = align::transform_points(M, truth_head.skin.V);
  if (const char* out = std::getenv("HEADFORGE_BENCH_SCAN_OUT")) io::write_point_cloud(scan, out);
  fit::FitOptions o;
  apply_overrides(o);
  fit::FitResult r;
  for (auto _ : state) r = fit::fit_scan(c->model, scan, o);
  const TriMesh finest = r.hierarchy.hierarchy.levels() > 0
                             ? subdiv::hierarchy_level_mesh(r.hierarchy.hierarchy, r.hierarchy.hierarchy.levels())
                             : r.control;
  const int n = static_cast<int>(c->correspondence.size());
  RowMatX3d ctrl(n, 3);
  for (int i = 0; i < n; ++i) ctrl.row(i) = on_mesh(r.control, c->correspondence[i]).transpose();
  const MeshIndex fine_index(finest);
  const RowMatX3d fine = fine_index.closest_points(ctrl).point;
  Errors e;
  int n_skin = 0, n_face = 0;
  for (int i = 0; i < n; ++i) {
    if (!c->covered[i]) continue;
    const double d = (fine.row(i) - truth.row(i)).norm();
    e.skin += d;
    ++n_skin;
    if (i < 9409) {
      e.face += d;
      e.face_control += (ctrl.row(i) - truth.row(i)).norm();
      ++n_face;
    }
  }
  e.skin /= n_skin;
  e.face /= n_face;
  e.face_control /= n_face;
  for (size_t i = 0; i < c->landmarks68.size(); ++i) {
    const RowMatX3d p = on_mesh(r.control, c->landmarks68[i]).transpose();
    const Eigen::RowVector3d q = fine_index.closest_points(p).point.row(0);
    e.landmarks += (q - truth.row(truth_head.landmarks68[i])).norm() / c->landmarks68.size();
  }
  for (const auto& st : r.stages) {
    state.counters[st.name + "_mean%"] = st.mean_percent;
    state.counters[st.name + "_max%"] = st.max_percent;
    state.counters[st.name + "_s"] = st.seconds;
  }
  state.counters["face_mm"] = e.face;
  state.counters["skin_mm"] = e.skin;
  state.counters["landmark_mm"] = e.landmarks;
  state.counters["face_control_mm"] = e.face_control;
  state.counters["global_iterations"] = static_cast<double>(r.global.iterations.size());
  std::printf("identity%03d: %s  face %.3f mm (control %.3f)  skin %.3f mm  landmarks %.3f mm  %d iterations  total %.2f s\n%s",
              id, std::getenv("HEADFORGE_FIT_OPTIONS") ? std::getenv("HEADFORGE_FIT_OPTIONS") : "defaults", e.face,
              e.face_control, e.skin, e.landmarks, static_cast<int>(r.global.iterations.size()), r.seconds,
              fit::format_stage_table(r).c_str());
  const Eigen::Matrix3d R = M.topLeftCorner<3, 3>().transpose() * r.initial.rotation;
  std::printf("orientation error: %.1f deg, scale %.3f %.3f %.3f, xor %.3f\n",
              Eigen::AngleAxisd(R).angle() * 180.0 / M_PI, r.initial.scale.x(), r.initial.scale.y(), r.initial.scale.z(),
              r.initial.xor_score);
  for (const auto& w : r.warnings) std::printf("warning: %s\n", w.c_str());
  {
    TriMesh m = c->head.control;
    m.V = align::transform_points(r.initial.transform, c->head.control.V);
    double e1 = 0, e2 = 0;
    TriMesh m2 = m;
    m2.V = r.local.V;
    for (int i = 0; i < 9409; ++i) {
      if (!c->covered[i]) continue;
      e1 += (on_mesh(m, c->correspondence[i]).transpose() - truth.row(i)).norm() / n_face;
      e2 += (on_mesh(m2, c->correspondence[i]).transpose() - truth.row(i)).norm() / n_face;
    }
    Eigen::RowVector3d bias = Eigen::RowVector3d::Zero();
    for (int i = 0; i < 9409; ++i) bias += (on_mesh(r.control, c->correspondence[i]).transpose() - truth.row(i)) / 9409;
    bias = bias * M.topLeftCorner<3, 3>();  // in the head frame
    std::printf("mean face offset (head frame: x left, y up, z forward): %.2f %.2f %.2f mm\n", bias.x(), bias.y(), bias.z());
    std::vector<double> fe(9409);
    std::vector<double> sorted;
    for (int i = 0; i < 9409; ++i) {
      fe[i] = (on_mesh(r.control, c->correspondence[i]).transpose() - truth.row(i)).norm();
      if (c->covered[i]) sorted.push_back(fe[i]);
    }
    std::sort(sorted.begin(), sorted.end());
    const size_t m_ = sorted.size();
    std::printf("face (%zu covered vertices) error median %.2f p75 %.2f p90 %.2f p99 %.2f\n", m_, sorted[m_ / 2],
                sorted[3 * m_ / 4], sorted[9 * m_ / 10], sorted[99 * m_ / 100]);
    if (const char* dump = std::getenv("HEADFORGE_BENCH_ERROR_OUT")) {
      std::FILE* f = std::fopen(dump, "w");
      for (int i = 0; i < 9409; ++i) {
        const Eigen::RowVector3d t = truth.row(i);
        std::fprintf(f, "%d %.3f %.3f %.3f %.3f\n", i, t.x(), t.y(), t.z(), fe[i]);
      }
      std::fclose(f);
    }
    std::printf("face error after stage 1: %.3f mm, after stage 2: %.3f mm\n", e1, e2);
  }
  if (std::getenv("HEADFORGE_BENCH_CANDIDATES"))
    for (const auto& cand : r.initial.candidates)
      std::printf("  candidate %d: %.1f deg off, initial %.3f, after %.3f\n", cand.index,
                  Eigen::AngleAxisd(M.topLeftCorner<3, 3>().transpose() * cand.rotation).angle() * 180.0 / M_PI,
                  cand.initial_score, cand.score);
}
BENCHMARK(BM_FitGenericHead)->Arg(5)->Arg(7)->Arg(12)->Unit(benchmark::kMillisecond)->Iterations(1)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
