// headforge subdivide and headforge hierarchy build/export, end to end on
// small synthetic files: outputs, exit codes, error messages.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <fstream>
#include <random>
#include <string>

#include "headforge/io/mesh_io.h"
#include "headforge/subdiv/hierarchy_io.h"
#include "subdiv/fixtures.h"

namespace headforge::subdiv {
namespace {

using test::run_cli;
using RunResult = test::CliRun;

TEST(SubdivCli, SubdivideWritesTheSubdividedMesh) {
  test::TempDir dir;
  const TriMesh m = test::irregular_closed_mesh();
  io::write_mesh(m, dir / "in.ply");
  const RunResult r = run_cli("subdivide " + (dir / "in.ply").string() + " -o " + (dir / "out.obj").string() +
                              " --levels 2 --tension 0.01 --json " + (dir / "s.json").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const TriMesh out = io::read_mesh(dir / "out.obj");
  ButterflyOptions o;
  o.tension = 0.01;
  const TriMesh expect = butterfly_subdivide(m, 2, o);
  ASSERT_EQ(out.num_vertices(), expect.num_vertices());
  EXPECT_EQ(out.F, expect.F);
  EXPECT_LT((out.V - expect.V).cwiseAbs().maxCoeff(), 1e-6);  // OBJ text precision
  EXPECT_TRUE(std::filesystem::exists(dir / "s.json"));
  // Errors: missing input (2), non-manifold input (2), bad usage (1).
  EXPECT_EQ(run_cli("subdivide " + (dir / "nope.ply").string() + " -o " + (dir / "x.ply").string()).exit_code, 2);
  TriMesh bad;
  bad.V.setRandom(5, 3);
  bad.F.resize(3, 3);
  bad.F << 0, 1, 2, 1, 0, 3, 0, 1, 4;
  io::write_mesh(bad, dir / "bad.ply");
  const RunResult nm = run_cli("subdivide " + (dir / "bad.ply").string() + " -o " + (dir / "x.ply").string());
  EXPECT_EQ(nm.exit_code, 2);
  EXPECT_NE(nm.output.find("bad.ply"), std::string::npos) << nm.output;
  EXPECT_FALSE(std::filesystem::exists(dir / "x.ply"));
  EXPECT_EQ(run_cli("subdivide " + (dir / "in.ply").string()).exit_code, 1);  // no -o
}

TEST(SubdivCli, HierarchyBuildAndExport) {
  test::TempDir dir;
  TriMesh control = test::icosphere(1);
  control.V *= 0.95;
  io::write_mesh(control, dir / "control.ply");
  std::mt19937 rng(4);
  std::normal_distribution<double> g(0.0, 1.0);
  PointCloud cloud;
  cloud.P.resize(30000, 3);
  for (int i = 0; i < cloud.P.rows(); ++i) cloud.P.row(i) = Eigen::RowVector3d(g(rng), g(rng), g(rng)).normalized();
  io::write_point_cloud(cloud, dir / "scan.xyz");
  const RunResult b = run_cli("hierarchy build " + (dir / "control.ply").string() + " " + (dir / "scan.xyz").string() +
                              " -o " + (dir / "model.hfh").string() + " --levels 2 --level0 --max-distance 0.2 --export " +
                              (dir / "l2.ply").string() + " --json " + (dir / "h.json").string());
  ASSERT_EQ(b.exit_code, 0) << b.output;
  EXPECT_NE(b.output.find("level 2:"), std::string::npos) << b.output;
  const Hierarchy h = read_hierarchy(dir / "model.hfh");
  EXPECT_EQ(h.levels(), 2);
  EXPECT_TRUE(h.has_level0_details());
  const TriMesh l2 = io::read_mesh(dir / "l2.ply");
  const Eigen::VectorXd r = l2.V.rowwise().norm();
  EXPECT_LT((r.array() - 1.0).abs().maxCoeff(), 0.01) << b.output;  // on the scanned sphere
  {
    // The JSON carries each level's filter counts; on a clean sphere no
    // detail folds its level.
    std::ifstream in(dir / "h.json");
    const nlohmann::json j = nlohmann::json::parse(in);
    ASSERT_TRUE(j.contains("levels")) << j.dump();
    ASSERT_EQ(j["levels"].size(), 3u);  // with --level0
    for (const auto& l : j["levels"]) {
      for (const char* key : {"measured", "rejected_too_long", "despiked", "isolated", "unfolded", "folded_after"})
        EXPECT_TRUE(l.contains(key)) << key;
      EXPECT_EQ(l["folded_after"].get<int>(), 0);
    }
  }

  // Export every level, and rebuild on a moved control mesh.
  const RunResult e = run_cli("hierarchy export " + (dir / "model.hfh").string() + " -o " + (dir / "lv.ply").string() +
                              " --all");
  ASSERT_EQ(e.exit_code, 0) << e.output;
  for (int i = 0; i <= 2; ++i) EXPECT_TRUE(std::filesystem::exists(dir / ("lv_L" + std::to_string(i) + ".ply")));
  TriMesh moved = control;
  moved.V.col(0) *= 1.2;
  io::write_mesh(moved, dir / "moved.ply");
  const RunResult c = run_cli("hierarchy export " + (dir / "model.hfh").string() + " -o " +
                              (dir / "indiv.ply").string() + " --control " + (dir / "moved.ply").string());
  ASSERT_EQ(c.exit_code, 0) << c.output;
  const TriMesh indiv = io::read_mesh(dir / "indiv.ply");
  EXPECT_GT(indiv.V.col(0).maxCoeff(), 1.1);
  // A control mesh of another topology is refused.
  io::write_mesh(test::octahedron(), dir / "other.ply");
  const RunResult bad = run_cli("hierarchy export " + (dir / "model.hfh").string() + " -o " +
                                (dir / "x.ply").string() + " --control " + (dir / "other.ply").string());
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.output.find("other.ply"), std::string::npos) << bad.output;
  EXPECT_EQ(run_cli("hierarchy").exit_code, 1);
  EXPECT_EQ(run_cli("hierarchy build " + (dir / "control.ply").string() + " " + (dir / "scan.xyz").string()).exit_code,
            2);  // nothing to write
}

}  // namespace
}  // namespace headforge::subdiv
