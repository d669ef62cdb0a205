// headforge render: one PNG with a view per requested direction; usage and
// input errors follow the CLI conventions.
#include <gtest/gtest.h>

#include "headforge/io/mesh_io.h"
#include "helpers.h"

namespace headforge {
namespace {

// Width and height from a PNG's IHDR chunk.
std::pair<int, int> png_size(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  unsigned char h[24] = {};
  in.read(reinterpret_cast<char*>(h), 24);
  auto be = [&](int o) { return (h[o] << 24) | (h[o + 1] << 16) | (h[o + 2] << 8) | h[o + 3]; };
  return {be(16), be(20)};
}

TEST(RenderCli, OneViewPerDirection) {
  test::TempDir tmp;
  io::write_mesh(test::icosahedron(), tmp / "ico.ply");
  test::CliRun r = test::run_cli("render " + (tmp / "ico.ply").string() + " -o " + (tmp / "a.png").string() +
                                 " --views front,left,top --size 128");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(png_size(tmp / "a.png"), std::make_pair(3 * 128, 128));
  r = test::run_cli("render " + (tmp / "ico.ply").string() + " -o " + (tmp / "b.png").string() +
                    " --focus 0,0,1 --radius 0.5 --wireframe --size 96");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(png_size(tmp / "b.png"), std::make_pair(3 * 96, 96));
}

TEST(RenderCli, Errors) {
  test::TempDir tmp;
  io::write_mesh(test::icosahedron(), tmp / "ico.ply");
  EXPECT_EQ(test::run_cli("render " + (tmp / "ico.ply").string() + " -o " + (tmp / "a.png").string() + " --views up")
                .exit_code,
            1);
  EXPECT_EQ(test::run_cli("render " + (tmp / "ico.ply").string() + " -o " + (tmp / "a.png").string() +
                          " --focus 1,2")
                .exit_code,
            1);
  const test::CliRun r = test::run_cli("render " + (tmp / "none.ply").string() + " -o " + (tmp / "a.png").string());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("none.ply"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(tmp / "a.png"));
}

}  // namespace
}  // namespace headforge
