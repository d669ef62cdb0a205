#pragma once
// Shared test fixtures: tiny synthetic meshes with known answers, and access
// to the real data in ../shared/data (or $HEADFORGE_DATA).
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cmath>
#include <cstdio>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <vector>
#include <optional>
#include <random>
#include <string>

#include "headforge/core/mesh.h"
#include "headforge/core/build_paths.h"
#include "headforge/core/errors.h"
#include "headforge/io/packaged_data.h"

namespace headforge::test {

/// The shared data folder, or nullopt when it is absent.
inline std::optional<std::filesystem::path> data_dir() {
  const std::filesystem::path p = core::shared_data_dir();
  if (std::filesystem::is_directory(p)) return std::filesystem::canonical(p);
  return std::nullopt;
}

/// True when the suite runs in the sanitizer build (set by .ci/run through
/// HEADFORGE_SANITIZED=1). Heavy tests may use smaller inputs there; the
/// assertions stay the same.
inline bool sanitized_build() {
  const char* env = std::getenv("HEADFORGE_SANITIZED");
  return env && *env && std::string(env) != "0";
}

/// Skips the current test with a message unless `relative` exists in the data folder.
#define HEADFORGE_REQUIRE_DATA(var, relative)                                                    \
  std::filesystem::path var;                                                                     \
  do {                                                                                           \
    auto _dir = ::headforge::test::data_dir();                                                   \
    if (!_dir || !std::filesystem::exists(*_dir / (relative)))                                   \
      GTEST_SKIP() << "shared data file '" << (relative)                                        \
                   << "' not found (set HEADFORGE_DATA or place ../shared/data beside the project)"; \
    var = *_dir / (relative);                                                                    \
  } while (0)

/// Skips the current test with a message unless the CGAL demo data archive
/// (Debian package libcgal-demo) holds `member`; `var` is its cached copy.
#define HEADFORGE_REQUIRE_CGAL_DEMO(var, member)                                      \
  std::filesystem::path var;                                                          \
  do {                                                                                \
    try {                                                                             \
      var = ::headforge::cgal_demo_file(member);                                      \
    } catch (const ::headforge::IoError& _e) {                                        \
      GTEST_SKIP() << "libcgal-demo data not available: " << _e.what();               \
    }                                                                                 \
  } while (0)

/// A fresh temporary directory removed at scope exit.
class TempDir {
 public:
  TempDir() {
    std::random_device rd;
    path_ = std::filesystem::temp_directory_path() / ("headforge_test_" + std::to_string(rd()) + std::to_string(rd()));
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

inline void write_text(const std::filesystem::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary);
  out << text;
}

/// Exit code and combined stdout+stderr of one run of the headforge CLI.
struct CliRun {
  int exit_code = -1;
  std::string output;
};

/// Path of the CLI under test: $HEADFORGE_CLI (set by ctest), else the
/// `headforge` beside this test executable (the build puts both in bin/).
inline std::string cli_path() {
  if (const char* env = std::getenv("HEADFORGE_CLI"); env && *env) return env;
  std::error_code ec;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
  return (ec ? std::filesystem::path("headforge") : self.parent_path() / "headforge").string();
}

/// Runs `headforge ARGS` through the shell (ARGS is shell syntax).
inline CliRun run_cli(const std::string& args) {
  const std::string cmd = cli_path() + " " + args + " 2>&1";
  CliRun r;
  FILE* pipe = popen(cmd.c_str(), "r");
  if (!pipe) return r;
  std::array<char, 4096> buf{};
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), pipe)) > 0) r.output.append(buf.data(), n);
  const int status = pclose(pipe);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

/// Unit regular tetrahedron-like closed mesh (4 vertices, 4 faces, outward).
inline TriMesh tetrahedron() {
  TriMesh m;
  m.V.resize(4, 3);
  m.V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1;
  m.F.resize(4, 3);
  m.F << 0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3;
  return m;
}

/// UV ellipsoid with radii (a, b, c), `stacks` × `slices`, closed and
/// outward, plus a Gaussian bump of height `bump` at the +Z pole's side.
inline TriMesh bumped_ellipsoid(int stacks = 32, int slices = 64, double a = 1.0, double b = 1.3, double c = 0.8,
                                double bump = 0.15) {
  TriMesh m;
  const int nv = 2 + (stacks - 1) * slices;
  m.V.resize(nv, 3);
  auto put = [&](int i, double th, double ph) {
    Eigen::Vector3d p(a * std::sin(th) * std::cos(ph), b * std::sin(th) * std::sin(ph), c * std::cos(th));
    const Eigen::Vector3d centre(0.3, 0.2, 0.7);
    p *= 1.0 + bump * std::exp(-(p - centre).squaredNorm() / 0.1);
    m.V.row(i) = p.transpose();
  };
  put(0, 0.0, 0.0);
  put(nv - 1, M_PI, 0.0);
  for (int i = 1; i < stacks; ++i)
    for (int j = 0; j < slices; ++j) put(1 + (i - 1) * slices + j, M_PI * i / stacks, 2 * M_PI * j / slices);
  std::vector<Eigen::Vector3i> F;
  auto id = [&](int i, int j) { return 1 + (i - 1) * slices + (j % slices); };
  for (int j = 0; j < slices; ++j) F.emplace_back(0, id(1, j), id(1, j + 1));
  for (int i = 1; i + 1 < stacks; ++i)
    for (int j = 0; j < slices; ++j) {
      F.emplace_back(id(i, j), id(i + 1, j), id(i + 1, j + 1));
      F.emplace_back(id(i, j), id(i + 1, j + 1), id(i, j + 1));
    }
  for (int j = 0; j < slices; ++j) F.emplace_back(nv - 1, id(stacks - 1, j + 1), id(stacks - 1, j));
  m.F.resize(static_cast<int>(F.size()), 3);
  for (size_t f = 0; f < F.size(); ++f) m.F.row(static_cast<int>(f)) = F[f].transpose();
  return m;
}

/// Regular icosahedron on the unit sphere (12 vertices, 20 faces, outward).
inline TriMesh icosahedron() {
  TriMesh m;
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  m.V.resize(12, 3);
  m.V << -1, t, 0, 1, t, 0, -1, -t, 0, 1, -t, 0, 0, -1, t, 0, 1, t, 0, -1, -t, 0, 1, -t, t, 0, -1, t, 0, 1, -t, 0, -1,
      -t, 0, 1;
  m.V.rowwise().normalize();
  m.F.resize(20, 3);
  m.F << 0, 11, 5, 0, 5, 1, 0, 1, 7, 0, 7, 10, 0, 10, 11, 1, 5, 9, 5, 11, 4, 11, 10, 2, 10, 7, 6, 7, 1, 8, 3, 9, 4, 3, 4,
      2, 3, 2, 6, 3, 6, 8, 3, 8, 9, 4, 9, 5, 2, 4, 11, 6, 2, 10, 8, 6, 7, 9, 8, 1;
  return m;
}

/// Geodesic sphere of the given radius: the icosahedron split `levels` times
/// (1-to-4, midpoints projected to the sphere).
inline TriMesh geodesic_sphere(double radius, int levels) {
  TriMesh m = test::icosahedron();
  for (int l = 0; l < levels; ++l) {
    std::map<std::pair<int, int>, int> mid;
    std::vector<Eigen::Vector3d> V;
    for (int v = 0; v < m.num_vertices(); ++v) V.push_back(m.V.row(v).transpose());
    auto midpoint = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      V.push_back((V[a] + V[b]).normalized());
      return mid[key] = static_cast<int>(V.size()) - 1;
    };
    RowMatX3i F(4 * m.num_faces(), 3);
    for (int f = 0; f < m.num_faces(); ++f) {
      const int a = m.F(f, 0), b = m.F(f, 1), c = m.F(f, 2);
      const int ab = midpoint(a, b), bc = midpoint(b, c), ca = midpoint(c, a);
      F.row(4 * f) << a, ab, ca;
      F.row(4 * f + 1) << b, bc, ab;
      F.row(4 * f + 2) << c, ca, bc;
      F.row(4 * f + 3) << ab, bc, ca;
    }
    m.V.resize(static_cast<Eigen::Index>(V.size()), 3);
    for (size_t i = 0; i < V.size(); ++i) m.V.row(static_cast<Eigen::Index>(i)) = V[i].transpose();
    m.F = F;
  }
  m.V *= radius;
  return m;
}

/// Planar (z = 0) regular grid of n×n vertices over [0,1]², triangulated with
/// alternating diagonals so that interior vertices have valence 6.
inline TriMesh grid(int n) {
  TriMesh m;
  m.V.resize(n * n, 3);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) m.V.row(j * n + i) << double(i) / (n - 1), double(j) / (n - 1), 0.0;
  m.F.resize(2 * (n - 1) * (n - 1), 3);
  int f = 0;
  for (int j = 0; j + 1 < n; ++j)
    for (int i = 0; i + 1 < n; ++i) {
      const int a = j * n + i, b = a + 1, c = a + n, d = c + 1;
      m.F.row(f++) << a, b, d;
      m.F.row(f++) << a, d, c;
    }
  return m;
}

}  // namespace headforge::test
