// headforge fit on scans that cannot give a head model: a handful of points,
// a flat cloud, and a scan of something else (the CGAL bunny). Each exits 2
// with one sentence naming the file and writes nothing.
#include <gtest/gtest.h>

#include <random>
#include <sstream>

#include "headforge/core/errors.h"
#include "headforge/io/packaged_data.h"
#include "helpers.h"

namespace headforge {
namespace {

void expect_refused(const std::filesystem::path& scan, const std::string& why, const test::TempDir& tmp) {
  const test::CliRun r = test::run_cli("fit " + scan.string() + " -o " + (tmp / "out").string());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find(scan.filename().string()), std::string::npos) << r.output;
  EXPECT_NE(r.output.find(why), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(tmp / "out"));
}

TEST(FitBadInput, FewPoints) {
  test::TempDir tmp;
  test::write_text(tmp / "few.xyz", "0 0 0\n1 0 0\n0 1 0\n0 0 1\n1 1 1\n");
  expect_refused(tmp / "few.xyz", "at least", tmp);
}

TEST(FitBadInput, PointsOnAPlane) {
  test::TempDir tmp;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> U(0.0, 100.0);
  std::ostringstream s;
  for (int i = 0; i < 3000; ++i) s << U(rng) << ' ' << U(rng) << " 7\n";
  test::write_text(tmp / "plane.xyz", s.str());
  expect_refused(tmp / "plane.xyz", "plane", tmp);
}

TEST(FitBadInput, ABunnyIsNotAHead) {
  HEADFORGE_REQUIRE_CGAL_DEMO(bunny, "data/meshes/bunny00.off");
  test::TempDir tmp;
  expect_refused(bunny, "does not look like a head", tmp);
}

}  // namespace
}  // namespace headforge
