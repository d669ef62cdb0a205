// Landmark warping and closest-point deformation.
//   BM_RbfWarp: fit + apply, 83 landmarks, 26,719 points (seed 003 §4.1: the
//   generic head warped by 83 feature points). Peer: scipy RBFInterpolator,
//   multiquadric, 68 landmarks on 26,719 vertices, 17.6 ms (BASELINES.md 6a).
//   Target: 83 landmarks -> 26,719 points under 10 ms.
//   BM_ClosestPointDeform: the 26,719 vertices of the ICT generic head moved
//   onto identity005 subdivided twice by Modified Butterfly (835,520
//   triangles, 419,929 vertices: a dense scan-sized surface), default guards
//   (normal agreement cos >= 0.5), the target's BVH built beforehand.
//   Target: under 100 ms on 2 cores (seed 003: 14 s). BM_TargetIndexBuild is
//   the one-off BVH build of that target. Needs ../shared/data (or
//   $HEADFORGE_DATA); skipped without it.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>
#include <memory>
#include <random>

#include "headforge/core/build_paths.h"
#include "headforge/align/closest_point_deform.h"
#include "headforge/align/rbf_warp.h"
#include "headforge/core/mesh_index.h"
#include "headforge/io/mesh_io.h"
#include "headforge/subdiv/butterfly.h"

using namespace headforge;
using namespace headforge::align;

namespace {

/// n points on an ellipsoid the size of a head in cm.
RowMatX3d head_like_points(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  RowMatX3d P(n, 3);
  for (int i = 0; i < n; ++i) {
    Eigen::Vector3d d(g(rng), g(rng), g(rng));
    d.normalize();
    P.row(i) << 8.0 * d.x(), 11.0 * d.y(), 10.0 * d.z();
  }
  return P;
}

void BM_RbfWarp(benchmark::State& state) {
  const int landmarks = static_cast<int>(state.range(0));
  const auto kernel = static_cast<RbfKernel>(state.range(1));
  const RowMatX3d V = head_like_points(26719, 1);
  const RowMatX3d S = head_like_points(landmarks, 2);
  RowMatX3d T = transform_points(compose_transform({5, -3, 2}, {0.5, 1, -0.3}, {1.05, 0.97, 1.02}), S);
  std::mt19937 rng(3);
  std::normal_distribution<double> g(0.0, 0.3);
  for (int i = 0; i < T.rows(); ++i)
    for (int k = 0; k < 3; ++k) T(i, k) += g(rng);
  RbfOptions o;
  o.kernel = kernel;
  for (auto _ : state) {
    const RbfWarp w = RbfWarp::fit(S, T, o);
    RowMatX3d out = w.apply(V);
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(state.iterations() * V.rows());
  state.SetLabel(std::string(to_string(kernel)) + ", " + std::to_string(landmarks) + " landmarks -> 26719 points");
}

struct DeformFixture {
  TriMesh source, target;
  std::unique_ptr<MeshIndex> index;
  std::string error;
  DeformFixture() {
    const std::filesystem::path dir = headforge::core::shared_data_dir();
    const auto src = dir / "ict" / "generic_neutral_mesh.obj", dst = dir / "ict" / "identity005.obj";
    if (!std::filesystem::exists(src) || !std::filesystem::exists(dst)) {
      error = "shared data (ict/generic_neutral_mesh.obj, ict/identity005.obj) not found";
      return;
    }
    try {
      source = io::read_mesh(src);
      TriMesh id = io::read_mesh(dst);
      id.N.resize(0, 3);
      target = subdiv::butterfly_subdivide(id, 2);
      index = std::make_unique<MeshIndex>(target);
    } catch (const std::exception& e) {
      error = e.what();
      return;
    }
    std::fprintf(stderr, "closest-point deformation: %d source vertices onto %d V / %d T\n", source.num_vertices(),
                 target.num_vertices(), target.num_faces());
  }
};

DeformFixture& deform_fixture() {
  static DeformFixture f;
  return f;
}

void BM_ClosestPointDeform(benchmark::State& state) {
  DeformFixture& f = deform_fixture();
  if (!f.error.empty()) {
    state.SkipWithError(f.error.c_str());
    return;
  }
  ClosestPointDeformOptions o;
  int moved = 0;
  for (auto _ : state) {
    const ClosestPointDeformResult r = closest_point_deform(f.source, *f.index, o);
    moved = r.num_moved;
    benchmark::DoNotOptimize(r.V.data());
  }
  state.SetItemsProcessed(state.iterations() * f.source.num_vertices());
  state.SetLabel(std::to_string(f.source.num_vertices()) + " vertices onto " + std::to_string(f.target.num_faces()) +
                 " triangles, " + std::to_string(moved) + " moved");
}

void BM_TargetIndexBuild(benchmark::State& state) {
  DeformFixture& f = deform_fixture();
  if (!f.error.empty()) {
    state.SkipWithError(f.error.c_str());
    return;
  }
  for (auto _ : state) {
    MeshIndex index(f.target);
    benchmark::DoNotOptimize(&index);
  }
  state.SetLabel(std::to_string(f.target.num_faces()) + " triangles");
}

}  // namespace

BENCHMARK(BM_ClosestPointDeform)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_TargetIndexBuild)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);

BENCHMARK(BM_RbfWarp)
    ->Args({83, static_cast<int>(RbfKernel::Multiquadric)})
    ->Args({68, static_cast<int>(RbfKernel::Multiquadric)})
    ->Args({83, static_cast<int>(RbfKernel::ThinPlate)})
    ->Args({83, static_cast<int>(RbfKernel::Gaussian)})
    ->Args({83, static_cast<int>(RbfKernel::Biharmonic)})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

BENCHMARK_MAIN();
