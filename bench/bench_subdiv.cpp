// Modified Butterfly subdivision and the displaced hierarchy.
//
// Meshes:
//   "head4k"  a closed, head-sized synthetic mesh of exactly 4,000 triangles
//             (bumped sphere of radius 10 from a 50 × 40 latitude–longitude
//             grid plus two poles of valence 50), the size named by the
//             level-3 target;
//   "skin"    the ICT generic neutral skin: vertices 0..11247 of
//             ../shared/data/ict/generic_neutral_mesh.obj (or
//             $HEADFORGE_DATA/ict/...) and the faces that use only those,
//             triangulated: 11,248 V / 22,288 T, open (212 boundary edges).
//             Skipped with a notice when the data is absent.
//
// Benchmarks:
//   BM_SubdivideCached/<mesh>/<level>/<threads>     positions only, stencils precomputed (V_L from V_0)
//   BM_SubdivideFromScratch/<mesh>/<level>/<threads> butterfly_subdivide: the mesh of level L from the
//                                                   control mesh alone (connectivity + positions), what
//                                                   OpenMesh's ModifiedButterflyT does per call
//   BM_PrepareSubdivider/<mesh>/<level>/<threads>   ButterflySubdivider construction (topology and stencils
//                                                   of every level) + one evaluation
//   BM_FirstCall                                    butterfly_subdivide(head4k, 3) as the first call in the
//                                                   process (run alone: --benchmark_filter=FirstCall)
//   BM_OpenMeshButterfly/<mesh>/<level>             OpenMesh 9 ModifiedButterflyT (1 thread, in place)
//   BM_SpeedupVsOpenMesh/<mesh>                     both in one loop, best of 5 (level 1: of 21),
//                                                   ratios as counters
//   BM_HierarchyFullRebuild/head4k/<level>          evaluate every level with normals and details
//   BM_LocalUpdate/head4k/<level>/<moved>           LocalUpdater::move of 1 or 10 control vertices
//   BM_PointCloudTargetBuild                        PointCloudTarget construction over 300,000 points
//   BM_PointCloudDetails/<estimate>/<threads>       build_hierarchy (3 levels) of the
//                                                   generic head against a 300,000-point scan: the
//                                                   subdivision stage of `headforge fit` (estimate 0
//                                                   median, 1 plane); counters: queries/s and the
//                                                   finest level's distance to the true surface
//
// The scan of the PointCloud benchmarks: the generic head asset's control
// mesh subdivided three times and bulged along its normals by a smooth
// pattern (amplitude 1.5 mm, wavelengths 40-60 mm) is the true surface; the
// virtual scanner (`typical` preset, 300,000 points, seed 7) samples it with
// noise, outliers, misregistration and holes. The hierarchy starts from the
// unbulged control mesh, so its details must recover the bulge.
//
//   build/bin/bench_subdiv --benchmark_filter='Speedup|LocalUpdate|Cached/head4k/3'
#include <benchmark/benchmark.h>
#include <omp.h>

// OpenMesh's property containers trip GCC 12's -Wmaybe-uninitialized when inlined.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <OpenMesh/Tools/Subdivider/Uniform/ModifiedButterFlyT.hh>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <random>

#include "bench_meshes.h"
#include "headforge/core/build_paths.h"
#include "headforge/core/geometry.h"
#include "headforge/core/mesh_index.h"
#include "headforge/core/point_index.h"
#include "headforge/generic/ict_source.h"
#include "headforge/io/mesh_io.h"
#include "headforge/scansim/scan_sim.h"
#include "headforge/subdiv/butterfly.h"
#include "headforge/subdiv/hierarchy.h"
#include "headforge/subdiv/local_update.h"

namespace hf = headforge;
namespace sd = headforge::subdiv;

namespace {

struct OmTraits : public OpenMesh::DefaultTraits {
  typedef OpenMesh::Vec3d Point;
  typedef OpenMesh::Vec3d Normal;
};
using OmMesh = OpenMesh::TriMesh_ArrayKernelT<OmTraits>;

OmMesh to_openmesh(const hf::TriMesh& m) {
  OmMesh om;
  std::vector<OmMesh::VertexHandle> vh(m.num_vertices());
  for (int v = 0; v < m.num_vertices(); ++v) vh[v] = om.add_vertex(OmMesh::Point(m.V(v, 0), m.V(v, 1), m.V(v, 2)));
  for (int f = 0; f < m.num_faces(); ++f) om.add_face(vh[m.F(f, 0)], vh[m.F(f, 1)], vh[m.F(f, 2)]);
  return om;
}

// 2·50·39 + 2·50 = 4,000 triangles.
hf::TriMesh head4k() { return hf::bench::bumped_sphere(50, 40, 0.08); }

std::unique_ptr<hf::TriMesh> load_skin() {
  const std::filesystem::path dir = hf::core::shared_data_dir();
  const auto path = dir / "ict" / "generic_neutral_mesh.obj";
  if (!std::filesystem::exists(path)) {
    std::fprintf(stderr, "notice: %s not found; skin benchmarks are skipped\n", path.string().c_str());
    return nullptr;
  }
  auto skin = std::make_unique<hf::TriMesh>(hf::generic::read_ict_skin(path));
  std::fprintf(stderr, "skin: %d V, %d T\n", skin->num_vertices(), skin->num_faces());
  return skin;
}

/// The generic head control mesh (assets/generic_head), the mesh headforge
/// animates; nullptr (benchmarks skipped) when the asset is absent.
std::unique_ptr<hf::TriMesh> load_generic_head() {
  const auto path = hf::core::source_dir() / "assets" / "generic_head" / "control_mesh.ply";
  if (!std::filesystem::exists(path)) {
    std::fprintf(stderr, "notice: %s not found; generic-head benchmarks are skipped\n", path.string().c_str());
    return nullptr;
  }
  auto m = std::make_unique<hf::TriMesh>(hf::io::read_mesh(path));
  std::fprintf(stderr, "generic head: %d V, %d T\n", m->num_vertices(), m->num_faces());
  return m;
}

const hf::TriMesh* mesh(int which) {
  static const hf::TriMesh h = head4k();
  static const std::unique_ptr<hf::TriMesh> s = load_skin();
  static const std::unique_ptr<hf::TriMesh> g = load_generic_head();
  return which == 0 ? &h : which == 1 ? s.get() : g.get();
}

void set_threads(int t) { omp_set_num_threads(t > 0 ? t : omp_get_num_procs()); }

void BM_SubdivideCached(benchmark::State& state) {
  const hf::TriMesh* m = mesh(static_cast<int>(state.range(0)));
  if (!m) return state.SkipWithError("mesh data not found");
  const int level = static_cast<int>(state.range(1));
  set_threads(static_cast<int>(state.range(2)));
  const sd::ButterflySubdivider s(m->F, m->num_vertices(), level);
  for (auto _ : state) {
    hf::RowMatX3d V = s.subdivide(m->V);
    benchmark::DoNotOptimize(V.data());
  }
  state.counters["out_faces"] = static_cast<double>(s.faces(level).rows());
  state.counters["faces/s"] =
      benchmark::Counter(static_cast<double>(s.faces(level).rows()), benchmark::Counter::kIsIterationInvariantRate);
  set_threads(0);
}

void BM_SubdivideFromScratch(benchmark::State& state) {
  const hf::TriMesh* m = mesh(static_cast<int>(state.range(0)));
  if (!m) return state.SkipWithError("mesh data not found");
  const int level = static_cast<int>(state.range(1));
  set_threads(static_cast<int>(state.range(2)));
  int faces = 0;
  for (auto _ : state) {
    const hf::TriMesh r = sd::butterfly_subdivide(*m, level);
    benchmark::DoNotOptimize(r.V.data());
    faces = r.num_faces();
  }
  state.counters["faces/s"] = benchmark::Counter(faces, benchmark::Counter::kIsIterationInvariantRate);
  set_threads(0);
}

void BM_PrepareSubdivider(benchmark::State& state) {
  const hf::TriMesh* m = mesh(static_cast<int>(state.range(0)));
  if (!m) return state.SkipWithError("mesh data not found");
  const int level = static_cast<int>(state.range(1));
  set_threads(static_cast<int>(state.range(2)));
  for (auto _ : state) {
    const sd::ButterflySubdivider s(m->F, m->num_vertices(), level);
    hf::RowMatX3d V = s.subdivide(m->V);
    benchmark::DoNotOptimize(V.data());
  }
  set_threads(0);
}

/// The first subdivision in the process (head4k, level 3, 1 thread): none of
/// the memory it writes has been touched by the process before. Meaningful
/// only when run alone: --benchmark_filter=FirstCall.
void BM_FirstCall(benchmark::State& state) {
  const hf::TriMesh m = head4k();  // not mesh(0): that also loads the skin, whose buffers the call could reuse
  set_threads(1);
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    const hf::TriMesh r = sd::butterfly_subdivide(m, 3);
    benchmark::DoNotOptimize(r.V.data());
    state.SetIterationTime(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  set_threads(0);
}

void BM_OpenMeshButterfly(benchmark::State& state) {
  const hf::TriMesh* m = mesh(static_cast<int>(state.range(0)));
  if (!m) return state.SkipWithError("mesh data not found");
  const int level = static_cast<int>(state.range(1));
  const OmMesh base = to_openmesh(*m);
  size_t faces = 0;
  for (auto _ : state) {
    state.PauseTiming();
    OmMesh om = base;
    state.ResumeTiming();
    OpenMesh::Subdivider::Uniform::ModifiedButterflyT<OmMesh, double> sub;
    sub.attach(om);
    sub(level);
    sub.detach();
    faces = om.n_faces();
    benchmark::DoNotOptimize(faces);
  }
  state.counters["faces/s"] = benchmark::Counter(static_cast<double>(faces), benchmark::Counter::kIsIterationInvariantRate);
}

template <class F>
double best_ms(int reps, F&& f) {
  double best = 1e300;
  for (int r = 0; r < reps; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    const auto t1 = std::chrono::steady_clock::now();
    best = std::min(best, std::chrono::duration<double, std::milli>(t1 - t0).count());
  }
  return best;
}

/// Ours (1 thread, from scratch and cached) against OpenMesh for levels 1..3
/// on the same mesh in the same loop; counters hold the times (ms) and the
/// speed-up factors OpenMesh time / our time.
void BM_SpeedupVsOpenMesh(benchmark::State& state) {
  const hf::TriMesh* m = mesh(static_cast<int>(state.range(0)));
  if (!m) return state.SkipWithError("mesh data not found");
  set_threads(1);
  const OmMesh base = to_openmesh(*m);
  for (auto _ : state) {
    for (int level = 1; level <= 3; ++level) {
      const int reps = level == 1 ? 21 : 5;  // level 1 takes about a millisecond: more repeats against noise
      const double om_ms = best_ms(reps, [&] {
        OmMesh om = base;  // the copy is not part of the subdivision: subtract it below
        OpenMesh::Subdivider::Uniform::ModifiedButterflyT<OmMesh, double> sub;
        sub.attach(om);
        sub(level);
        sub.detach();
        benchmark::DoNotOptimize(om.n_faces());
      });
      const double copy_ms = best_ms(reps, [&] {
        OmMesh om = base;
        benchmark::DoNotOptimize(om.n_faces());
      });
      const double scratch_ms = best_ms(reps, [&] {
        const hf::TriMesh r = sd::butterfly_subdivide(*m, level);
        benchmark::DoNotOptimize(r.V.data());
      });
      const double prepare_ms = best_ms(5, [&] {
        const sd::ButterflySubdivider s(m->F, m->num_vertices(), level);
        hf::RowMatX3d V = s.subdivide(m->V);
        benchmark::DoNotOptimize(V.data());
      });
      const sd::ButterflySubdivider s(m->F, m->num_vertices(), level);
      const double cached_ms = best_ms(5, [&] {
        hf::RowMatX3d V = s.subdivide(m->V);
        benchmark::DoNotOptimize(V.data());
      });
      const std::string L = "L" + std::to_string(level);
      const double om_net = om_ms - copy_ms;
      state.counters[L + "_openmesh_ms"] = om_net;
      state.counters[L + "_scratch_ms"] = scratch_ms;
      state.counters[L + "_cached_ms"] = cached_ms;
      state.counters[L + "_prepare_ms"] = prepare_ms;
      state.counters[L + "_speedup_scratch"] = om_net / scratch_ms;
      state.counters[L + "_speedup_cached"] = om_net / cached_ms;
    }
  }
  set_threads(0);
}

/// A bumped-sphere implicit target around head4k (radius about 10.3).
const sd::ImplicitTarget& target() {
  static const sd::ImplicitTarget t(
      [](const Eigen::Vector3d& p) {
        const Eigen::Vector3d u = p.normalized();
        return p.norm() - 10.3 * (1.0 + 0.08 * std::sin(5 * u.x()) * std::sin(4 * u.y() + 1) * std::sin(3 * u.z()) +
                                  0.01 * std::sin(40 * u.x()) * std::sin(37 * u.y()));
      },
      [] {
        sd::ImplicitTarget::Options o;
        o.max_distance = 2.0;
        return o;
      }());
  return t;
}

struct HierarchyFixture {
  std::unique_ptr<sd::HierarchyEvaluator> ev;
  sd::Hierarchy h;
  /// head4k: details fitted to the bumped-sphere target. Generic head: seeded
  /// N(0, 0.3 mm) details (the cost of an update does not depend on the values).
  HierarchyFixture(int which, int levels) {
    const hf::TriMesh* m = mesh(which);
    ev = std::make_unique<sd::HierarchyEvaluator>(m->F, m->num_vertices(), levels);
    if (which == 0) {
      sd::HierarchyOptions o;
      o.levels = levels;
      h = sd::build_hierarchy(*ev, *m, target(), o).hierarchy;
      return;
    }
    h.V0 = m->V;
    h.F0 = m->F;
    std::mt19937 rng(11);
    std::normal_distribution<double> g(0.0, 0.3);
    for (int i = 0; i < levels; ++i) {
      const int n = ev->subdivider().num_vertices(i + 1) - ev->subdivider().num_vertices(i);
      Eigen::VectorXd d(n);
      for (int k = 0; k < n; ++k) d[k] = g(rng);
      h.details.push_back(d);
    }
  }
};

const HierarchyFixture* hierarchy(int which, int levels) {
  static std::vector<std::unique_ptr<HierarchyFixture>> cache(15);
  if (!mesh(which)) return nullptr;
  auto& slot = cache[static_cast<size_t>(which * 5 + levels)];
  if (!slot) slot = std::make_unique<HierarchyFixture>(which, levels);
  return slot.get();
}

void BM_HierarchyFullRebuild(benchmark::State& state) {
  const int levels = static_cast<int>(state.range(1));
  const HierarchyFixture* fxp = hierarchy(static_cast<int>(state.range(0)), levels);
  if (!fxp) return state.SkipWithError("mesh data not found");
  const HierarchyFixture& fx = *fxp;
  set_threads(static_cast<int>(state.range(2)));
  for (auto _ : state) {
    auto V = fx.ev->evaluate(fx.h.V0, fx.h.d0, fx.h.details);
    benchmark::DoNotOptimize(V.back().data());
  }
  state.counters["vertices"] = static_cast<double>(fx.ev->subdivider().num_vertices(levels));
  set_threads(0);
}

void BM_LocalUpdate(benchmark::State& state) {
  const int levels = static_cast<int>(state.range(1));
  const int moved = static_cast<int>(state.range(2));
  const HierarchyFixture* fxp = hierarchy(static_cast<int>(state.range(0)), levels);
  if (!fxp) return state.SkipWithError("mesh data not found");
  const HierarchyFixture& fx = *fxp;
  set_threads(1);
  sd::LocalUpdater up(*fx.ev, fx.h);
  // Pre-drawn moves (seeded): `moved` distinct-ish vertices, 0.2 units each.
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> pick(0, static_cast<int>(fx.h.V0.rows()) - 1);
  std::normal_distribution<double> g(0.0, 0.2);
  const int sets = 64;
  std::vector<std::vector<int>> ids(sets);
  std::vector<hf::RowMatX3d> pos(sets);
  for (int s = 0; s < sets; ++s) {
    pos[s].resize(moved, 3);
    for (int k = 0; k < moved; ++k) {
      ids[s].push_back(pick(rng));
      pos[s].row(k) = fx.h.V0.row(ids[s].back()) + Eigen::RowVector3d(g(rng), g(rng), g(rng));
    }
  }
  long long recomputed = 0, n = 0;
  int s = 0;
  for (auto _ : state) {
    up.move(ids[s], pos[s]);
    recomputed += up.last_recomputed().back();
    ++n;
    s = (s + 1) % sets;
  }
  state.counters["updates/s"] = benchmark::Counter(static_cast<double>(n), benchmark::Counter::kIsRate);
  state.counters["recomputed_finest"] = static_cast<double>(recomputed) / std::max<long long>(1, n);
  state.counters["finest_vertices"] = static_cast<double>(fx.ev->subdivider().num_vertices(levels));
  set_threads(0);
}

struct ScanFixture {
  hf::TriMesh control;
  hf::TriMesh truth;
  hf::PointCloud cloud;
  sd::PointCloudTarget::Options options;
  std::unique_ptr<sd::HierarchyEvaluator> ev;
};

/// The 300,000-point scan described in the header; nullptr without the asset.
const ScanFixture* scan_fixture() {
  static const std::unique_ptr<ScanFixture> fx = []() -> std::unique_ptr<ScanFixture> {
    const hf::TriMesh* g = mesh(2);
    if (!g) return nullptr;
    auto f = std::make_unique<ScanFixture>();
    f->control = *g;
    f->truth = sd::butterfly_subdivide(*g, 3);
    const hf::RowMatX3d N = hf::vertex_normals(f->truth);
    for (int v = 0; v < f->truth.num_vertices(); ++v) {
      const Eigen::RowVector3d x = f->truth.V.row(v);
      const double bulge = 1.5 * std::sin(x.x() / 7.0) * std::sin(x.y() / 9.0 + 1.0) * std::sin(x.z() / 8.0 + 2.0);
      f->truth.V.row(v) += bulge * N.row(v);
    }
    const hf::scansim::ScanResult scan =
        hf::scansim::simulate_scan(f->truth, hf::scansim::preset_options(hf::scansim::Preset::Typical, 300000, 7));
    f->cloud = scan.cloud;
    // The scan fit's defaults (fit/fit_scan.h): reach 2% of the diagonal,
    // radius 1.5 median nearest-neighbour spacings.
    const hf::PointIndex index(f->cloud.P);
    const hf::KnnResult knn = index.knn(f->cloud.P.topRows(4000), 2);
    std::vector<double> spacing;
    for (Eigen::Index i = 0; i < knn.sq_distances.rows(); ++i) spacing.push_back(std::sqrt(knn.sq_distances(i, 1)));
    std::nth_element(spacing.begin(), spacing.begin() + spacing.size() / 2, spacing.end());
    f->options.max_distance = 0.02 * hf::bounding_box(f->cloud.P).diagonal();
    f->options.radius = 1.5 * spacing[spacing.size() / 2];
    f->ev = std::make_unique<sd::HierarchyEvaluator>(f->control.F, f->control.num_vertices(), 3);
    std::fprintf(stderr, "scan: %d points (%d outliers), sigma %.3f, radius %.3f, reach %.2f\n", f->cloud.size(),
                 scan.outlier_points, scan.noise_sigma, f->options.radius, f->options.max_distance);
    return f;
  }();
  return fx.get();
}

void BM_PointCloudTargetBuild(benchmark::State& state) {
  const ScanFixture* fx = scan_fixture();
  if (!fx) return state.SkipWithError("generic head asset not found");
  for (auto _ : state) {
    sd::PointCloudTarget t(fx->cloud, fx->options);
    benchmark::DoNotOptimize(&t);
  }
  state.counters["points"] = fx->cloud.size();
}

void BM_PointCloudDetails(benchmark::State& state) {
  const ScanFixture* fx = scan_fixture();
  if (!fx) return state.SkipWithError("generic head asset not found");
  sd::PointCloudTarget::Options o = fx->options;
  o.estimate = state.range(0) == 0 ? sd::PointCloudTarget::Estimate::Median : sd::PointCloudTarget::Estimate::Plane;
  const sd::PointCloudTarget target(fx->cloud, o);
  set_threads(static_cast<int>(state.range(1)));
  sd::HierarchyOptions ho;
  ho.levels = 3;
  ho.level0_details = false;  // as the scan fit on point clouds
  sd::HierarchyBuildResult r;
  for (auto _ : state) {
    r = sd::build_hierarchy(*fx->ev, fx->control, target, ho);
    benchmark::DoNotOptimize(r.levels.back().data());
  }
  set_threads(0);
  long long queries = 0, measured = 0;
  for (const sd::LevelDetailStats& s : r.stats) queries += s.vertices, measured += s.measured;
  state.counters["queries/s"] =
      benchmark::Counter(static_cast<double>(queries) * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["measured_%"] = 100.0 * static_cast<double>(measured) / static_cast<double>(std::max(1LL, queries));
  // Finest level against the true surface, over the vertices within 3 mm of
  // it (elsewhere the scan has holes and the subdivision stays smooth).
  const hf::MeshIndex truth(fx->truth);
  const hf::ClosestPoints c = truth.closest_points(r.levels.back(), 3.0);
  std::vector<double> e;
  for (Eigen::Index i = 0; i < c.distance.size(); ++i)
    if (c.face(i) >= 0) e.push_back(c.distance(i));
  std::sort(e.begin(), e.end());
  double sum = 0.0;
  for (double x : e) sum += x;
  state.counters["err_mean_mm"] = e.empty() ? 0.0 : sum / static_cast<double>(e.size());
  state.counters["err_p95_mm"] = e.empty() ? 0.0 : e[static_cast<size_t>(0.95 * static_cast<double>(e.size() - 1))];
}

}  // namespace

// <mesh: 0 head4k (4,000 triangles), 1 ICT skin, 2 generic head>, <level>, <threads>
BENCHMARK(BM_SubdivideCached)
    ->ArgNames({"mesh", "level", "threads"})
    ->Args({0, 1, 1})->Args({0, 2, 1})->Args({0, 3, 1})->Args({0, 3, 2})
    ->Args({1, 1, 1})->Args({1, 2, 1})->Args({1, 3, 1})->Args({1, 3, 2})
    ->Args({2, 3, 1})->Args({2, 3, 2})
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_FirstCall)->Iterations(1)->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SubdivideFromScratch)
    ->ArgNames({"mesh", "level", "threads"})
    ->Args({0, 3, 1})->Args({0, 3, 2})->Args({2, 1, 1})->Args({2, 2, 1})->Args({2, 3, 1})
    ->Args({1, 1, 1})->Args({1, 2, 1})->Args({1, 3, 1})->Args({1, 3, 2})
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PrepareSubdivider)
    ->ArgNames({"mesh", "level", "threads"})
    ->Args({0, 3, 1})->Args({2, 3, 1})->Args({1, 3, 1})
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_OpenMeshButterfly)
    ->ArgNames({"mesh", "level"})
    ->Args({0, 3})->Args({1, 1})->Args({1, 2})->Args({1, 3})->Args({2, 3})
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SpeedupVsOpenMesh)->ArgNames({"mesh"})->Arg(0)->Arg(1)->Arg(2)->Iterations(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_HierarchyFullRebuild)
    ->ArgNames({"mesh", "level", "threads"})
    ->Args({0, 2, 1})->Args({0, 3, 1})->Args({0, 3, 2})
    ->Args({2, 2, 1})->Args({2, 3, 1})->Args({2, 3, 2})
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_LocalUpdate)
    ->ArgNames({"mesh", "level", "moved"})
    ->Args({0, 2, 1})->Args({0, 2, 10})->Args({0, 3, 1})->Args({0, 3, 10})
    ->Args({2, 2, 1})->Args({2, 2, 10})->Args({2, 3, 1})->Args({2, 3, 10})
    ->Unit(benchmark::kMicrosecond);

BENCHMARK(BM_PointCloudTargetBuild)->Unit(benchmark::kMillisecond);
// <estimate: 0 median, 1 plane>, <threads>
BENCHMARK(BM_PointCloudDetails)
    ->ArgNames({"estimate", "threads"})
    ->Args({0, 1})->Args({0, 2})->Args({1, 1})->Args({1, 2})
    ->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
