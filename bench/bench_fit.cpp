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
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>

#include "headforge/align/registration.h"
#include "headforge/core/geometry.h"
#include "headforge/fit/fit_scan.h"
#include "headforge/io/mesh_io.h"

namespace {

using namespace headforge;

std::optional<std::filesystem::path> ict_dir() {
  std::filesystem::path d;
  if (const char* env = std::getenv("HEADFORGE_DATA"); env && *env)
    d = std::filesystem::path(env) / "ict";
  else
    d = std::filesystem::path(HEADFORGE_SOURCE_DIR) / ".." / "shared" / "data" / "ict";
  if (!std::filesystem::exists(d / "generic_neutral_mesh.obj")) return std::nullopt;
  return d;
}

TriMesh skin(const std::filesystem::path& obj) {
  io::ReadOptions ro;
  ro.read_materials = false;
  const TriMesh full = io::read_mesh(obj, ro);
  constexpr int nv = 11248;
  TriMesh s;
  s.V = full.V.topRows(nv);
  std::vector<int> keep;
  for (int f = 0; f < full.num_faces(); ++f)
    if (full.F.row(f).maxCoeff() < nv) keep.push_back(f);
  s.F.resize(static_cast<int>(keep.size()), 3);
  for (size_t i = 0; i < keep.size(); ++i) s.F.row(static_cast<int>(i)) = full.F.row(keep[i]);
  return s;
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
    k.model.control = skin(*dir / "generic_neutral_mesh.obj");
    const TriMesh identity = skin(*dir / "identity005.obj");
    std::ifstream in(*dir / "vertex_indices.json");
    k.landmarks = nlohmann::json::parse(in).at("idx_to_landmark_verts").get<std::vector<int>>();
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

}  // namespace

BENCHMARK_MAIN();
