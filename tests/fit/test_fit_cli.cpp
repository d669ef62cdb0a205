// headforge fit: exit codes and messages for bad input (these do not need
// the generic head asset: the scan is read and checked first).
#include <gtest/gtest.h>

#include "helpers.h"

namespace headforge {
namespace {

TEST(FitCli, MissingScanIsBadInput) {
  test::TempDir tmp;
  const test::CliRun r = test::run_cli("fit " + (tmp / "nope.ply").string() + " -o " + (tmp / "out").string());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("nope.ply"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(tmp / "out"));
}

TEST(FitCli, EmptyAndNanScansAreBadInput) {
  test::TempDir tmp;
  test::write_text(tmp / "empty.xyz", "");
  test::CliRun r = test::run_cli("fit " + (tmp / "empty.xyz").string() + " -o " + (tmp / "out").string());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  test::write_text(tmp / "nan.xyz", "0 0 0\n1 nan 0\n0 1 1\n");
  r = test::run_cli("fit " + (tmp / "nan.xyz").string() + " -o " + (tmp / "out").string());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_FALSE(std::filesystem::exists(tmp / "out"));
}

TEST(FitCli, BadDirectionIsAUsageError) {
  test::TempDir tmp;
  test::write_text(tmp / "p.xyz", "0 0 0\n1 0 0\n0 1 0\n");
  const test::CliRun r =
      test::run_cli("fit " + (tmp / "p.xyz").string() + " -o " + (tmp / "out").string() + " --up sideways");
  EXPECT_EQ(r.exit_code, 1) << r.output;
}

}  // namespace
}  // namespace headforge
