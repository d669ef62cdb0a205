// headforge register, warp, distance and registration-study end to end:
// exit codes, readable outputs, and the numbers on known transforms.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "headforge/align/registration.h"
#include "headforge/io/mesh_io.h"
#include "helpers.h"

using namespace headforge;
using headforge::test::run_cli;

namespace {

nlohmann::json read_json(const std::filesystem::path& p) {
  std::ifstream in(p);
  return nlohmann::json::parse(in);
}

std::string q(const std::filesystem::path& p) { return "'" + p.string() + "'"; }

/// Vertices used as landmarks: spread over the surface, not coplanar.
const std::vector<int> kLandmarkVertices = {0, 40, 101, 222, 350, 480, 610, 777, 901, 1100, 1250, 1400};

struct Scene {
  test::TempDir dir;
  TriMesh moving = test::bumped_ellipsoid();
  Eigen::Matrix4d T = align::compose_transform({90, 15, 5}, {0, 10, -10}, {1, 1.5, 1.3});
  TriMesh fixed;
  double diagonal = 0.0;
  Scene() {
    fixed = moving;
    align::transform_mesh(fixed, T);
    io::write_mesh(moving, dir / "moving.ply");
    io::write_mesh(fixed, dir / "fixed.ply");
    diagonal = bounding_box(fixed.V).diagonal();
    // Moving landmarks by vertex index (JSON), fixed ones by position (CSV),
    // each with one name the other lacks.
    nlohmann::json mj;
    std::ostringstream csv;
    csv.precision(17);
    csv << "name,x,y,z\n";
    const RowMatX3d TV = align::transform_points(T, moving.V);
    for (size_t i = 0; i < kLandmarkVertices.size(); ++i) {
      const std::string name = "p" + std::to_string(i);
      mj[name] = kLandmarkVertices[i];
      const int v = kLandmarkVertices[i];
      csv << name << ',' << TV(v, 0) << ',' << TV(v, 1) << ',' << TV(v, 2) << '\n';
    }
    mj["only_moving"] = 5;
    csv << "only_fixed,0,0,0\n";
    test::write_text(dir / "moving.json", mj.dump());
    test::write_text(dir / "fixed.csv", csv.str());
  }
  std::string base() const {
    return "register " + q(dir / "moving.ply") + " " + q(dir / "fixed.ply") + " --moving-landmarks " +
           q(dir / "moving.json") + " --fixed-landmarks " + q(dir / "fixed.csv");
  }
};

}  // namespace

TEST(RegisterCommand, AffineRecoversAKnownTransform) {
  Scene s;
  const auto r = run_cli(s.base() + " --model affine -o " + q(s.dir / "out.ply") + " --json " + q(s.dir / "m.json"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto j = read_json(s.dir / "m.json");
  // Exact correspondences: the transform is recovered to rounding; the
  // issue's bound is 1e-9 of the diagonal (translation) and 1e-9 (linear part).
  for (int a = 0; a < 3; ++a) {
    for (int b = 0; b < 3; ++b) EXPECT_NEAR(j["transform"][a][b].get<double>(), s.T(a, b), 1e-9);
    EXPECT_NEAR(j["transform"][a][3].get<double>(), s.T(a, 3), 1e-9 * s.diagonal);
  }
  EXPECT_EQ(j["landmarks_used"], 12);
  EXPECT_EQ(j["residuals"].size(), 12u);
  EXPECT_EQ(j["residuals"][0]["name"], "p0");
  EXPECT_LT(j["rms"].get<double>(), 1e-9 * s.diagonal);
  EXPECT_GT(j["condition_number"].get<double>(), 1.0);
  EXPECT_EQ(j["unmatched"]["only_in_moving"][0], "only_moving");
  EXPECT_EQ(j["unmatched"]["only_in_fixed"][0], "only_fixed");
  EXPECT_GT(j["isd_before"]["isd"].get<double>(), 1.0);
  EXPECT_LT(j["isd_after_registration"]["isd"].get<double>(), 1e-9 * s.diagonal);
  EXPECT_TRUE(j["deformation"].is_null());
  // The written mesh is the fixed one (written as binary doubles).
  const TriMesh out = io::read_mesh(s.dir / "out.ply");
  ASSERT_EQ(out.num_vertices(), s.fixed.num_vertices());
  EXPECT_LT((out.V - s.fixed.V).cwiseAbs().maxCoeff(), 1e-9 * s.diagonal);
  EXPECT_NE(r.output.find("only_fixed"), std::string::npos) << r.output;  // unmatched names are reported
}

TEST(RegisterCommand, RigidCannotScaleAndTheDeformationCloses) {
  Scene s;
  const auto r = run_cli(s.base() + " --model rigid --deform closest-point -o " + q(s.dir / "out.obj") + " --json " +
                         q(s.dir / "m.json"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto j = read_json(s.dir / "m.json");
  EXPECT_DOUBLE_EQ(j["scale"].get<double>(), 1.0);
  // Scaling by up to 1.5 leaves residuals of the order of the surface size.
  EXPECT_GT(j["rms"].get<double>(), 0.05);
  const double after = j["isd_after_registration"]["isd"].get<double>();
  const double deformed = j["isd_after_deformation"]["isd"].get<double>();
  EXPECT_LT(after, j["isd_before"]["isd"].get<double>());
  EXPECT_LT(deformed, after);
  EXPECT_GT(j["deformation"]["moved"].get<int>(), 0);
  EXPECT_EQ(j["deformation"]["vertices"], s.moving.num_vertices());
  EXPECT_TRUE(std::filesystem::exists(s.dir / "out.obj"));
}

TEST(RegisterCommand, BadInputsGiveTheRightExitCodes) {
  Scene s;
  // Four equator vertices of the ellipsoid (away from the bump) are coplanar.
  nlohmann::json flat;
  const int slices = 64, ring = 15;  // stack 16 of 32 is the equator z = 0
  for (int k = 0; k < 4; ++k) flat["q" + std::to_string(k)] = 1 + ring * slices + 16 * k + 5;
  test::write_text(s.dir / "flat.json", flat.dump());
  const auto r = run_cli("register " + q(s.dir / "moving.ply") + " " + q(s.dir / "moving.ply") + " --moving-landmarks " +
                         q(s.dir / "flat.json") + " --fixed-landmarks " + q(s.dir / "flat.json") +
                         " --model affine -o " + q(s.dir / "x.ply"));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("coplanar"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("flat.json"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(s.dir / "x.ply"));

  EXPECT_EQ(run_cli(s.base() + " --model shear -o " + q(s.dir / "x.ply")).exit_code, 1);
  EXPECT_EQ(run_cli(s.base()).exit_code, 1);  // no -o
  const auto missing = run_cli("register " + q(s.dir / "nope.ply") + " " + q(s.dir / "fixed.ply") +
                               " --moving-landmarks " + q(s.dir / "moving.json") + " --fixed-landmarks " +
                               q(s.dir / "fixed.csv") + " -o " + q(s.dir / "x.ply"));
  EXPECT_EQ(missing.exit_code, 2) << missing.output;
  EXPECT_NE(missing.output.find("nope.ply"), std::string::npos) << missing.output;
  test::write_text(s.dir / "bad.csv", "name,x,y,z\np0,1,2\n");
  const auto bad = run_cli("register " + q(s.dir / "moving.ply") + " " + q(s.dir / "fixed.ply") +
                           " --moving-landmarks " + q(s.dir / "moving.json") + " --fixed-landmarks " +
                           q(s.dir / "bad.csv") + " -o " + q(s.dir / "x.ply"));
  EXPECT_EQ(bad.exit_code, 2) << bad.output;
  EXPECT_NE(bad.output.find("bad.csv"), std::string::npos) << bad.output;
  EXPECT_FALSE(std::filesystem::exists(s.dir / "x.ply"));
}

TEST(WarpCommand, ReproducesAnAffineMapWithEveryKernel) {
  Scene s;
  // Target landmarks: the affine transform T of the source landmarks. An RBF
  // warp with its affine part reproduces an affine map exactly (the RBF
  // weights vanish), so the whole mesh must land on T(mesh).
  for (const std::string kernel : {"multiquadric", "tps", "gaussian", "biharmonic"}) {
    const auto r = run_cli("warp " + q(s.dir / "moving.ply") + " --from " + q(s.dir / "moving.json") + " --to " +
                           q(s.dir / "fixed.csv") + " --kernel " + kernel + " -o " + q(s.dir / "w.ply") + " --json " +
                           q(s.dir / "w.json"));
    ASSERT_EQ(r.exit_code, 0) << kernel << ": " << r.output;
    const auto j = read_json(s.dir / "w.json");
    EXPECT_EQ(j["kernel"], kernel);
    EXPECT_EQ(j["landmarks_used"], 12);
    // Landmarks interpolated to rounding (1e-9 of the diagonal).
    EXPECT_LT(j["landmark_error"].get<double>(), 1e-9 * s.diagonal) << kernel;
    const TriMesh w = io::read_mesh(s.dir / "w.ply");
    // Away from the landmarks the RBF weights are solved, not exactly zero:
    // their size is the solve's rounding times the system's condition number
    // (up to ~1e6 here), so 1e-7 of the diagonal bounds the deviation.
    EXPECT_LT((w.V - s.fixed.V).cwiseAbs().maxCoeff(), 1e-7 * s.diagonal) << kernel;
  }
}

TEST(WarpCommand, BadInputs) {
  Scene s;
  // The target landmarks must be positions, not vertex indices.
  const auto r = run_cli("warp " + q(s.dir / "moving.ply") + " --from " + q(s.dir / "moving.json") + " --to " +
                         q(s.dir / "moving.json") + " -o " + q(s.dir / "w.ply"));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("moving.json"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(s.dir / "w.ply"));
  EXPECT_EQ(run_cli("warp " + q(s.dir / "moving.ply") + " --from " + q(s.dir / "moving.json") + " --to " +
                    q(s.dir / "fixed.csv") + " --kernel cubic -o " + q(s.dir / "w.ply"))
                .exit_code,
            1);
}

TEST(DistanceCommand, ConcentricSpheres) {
  test::TempDir dir;
  // Two concentric UV spheres of radii 1 and 1.1 (no bump): every vertex is
  // 0.1 from the other sphere, up to the chord sag of the faceted surfaces,
  // r (1 − cos(π/64)) ≤ 1.4e-3 for 64 stacks.
  const TriMesh a = test::bumped_ellipsoid(64, 128, 1.0, 1.0, 1.0, 0.0);
  TriMesh b = a;
  b.V *= 1.1;
  io::write_mesh(a, dir / "a.ply");
  io::write_mesh(b, dir / "b.off");
  const auto r = run_cli("distance " + q(dir / "a.ply") + " " + q(dir / "b.off") + " --json " + q(dir / "d.json"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("ISD"), std::string::npos);
  const auto j = read_json(dir / "d.json");
  EXPECT_NEAR(j["isd"].get<double>(), 0.1, 1.5e-3);
  EXPECT_NEAR(j["a_to_b"]["mean"].get<double>(), 0.1, 1.5e-3);
  EXPECT_NEAR(j["b_to_a"]["mean"].get<double>(), 0.1, 1.5e-3);
  EXPECT_NEAR(j["hausdorff"].get<double>(), 0.1, 1.5e-3);
  EXPECT_NEAR(j["diagonal"].get<double>(), 2.2 * std::sqrt(3.0), 1e-9);
  EXPECT_NEAR(j["isd_percent"].get<double>(), 100.0 * j["isd"].get<double>() / j["diagonal"].get<double>(), 1e-9);
  // Identical surfaces are at distance zero.
  ASSERT_EQ(run_cli("distance " + q(dir / "a.ply") + " " + q(dir / "a.ply") + " --json " + q(dir / "z.json")).exit_code, 0);
  EXPECT_EQ(read_json(dir / "z.json")["isd"].get<double>(), 0.0);
}

TEST(DistanceCommand, BadInputs) {
  test::TempDir dir;
  test::write_text(dir / "p.xyz", "0 0 0\n1 0 0\n0 1 0\n");
  io::write_mesh(test::bumped_ellipsoid(8, 16), dir / "a.ply");
  const auto r = run_cli("distance " + q(dir / "p.xyz") + " " + q(dir / "a.ply"));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("p.xyz"), std::string::npos) << r.output;
  EXPECT_EQ(run_cli("distance " + q(dir / "a.ply") + " " + q(dir / "missing.ply")).exit_code, 2);
  EXPECT_EQ(run_cli("distance " + q(dir / "a.ply")).exit_code, 1);
}

TEST(RegistrationStudyCommand, WritesCsvChartsAndFindings) {
  test::TempDir dir;
  io::write_mesh(test::bumped_ellipsoid(24, 48), dir / "head.ply");
  const auto r = run_cli("registration-study --mesh " + q(dir / "head.ply") + " --repeats 2 --isd-samples 100 -o " +
                         q(dir / "study") + " --json " + q(dir / "f.json"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::ifstream csv(dir / "study" / "study.csv");
  std::string line;
  int lines = 0;
  bool exact = false;
  while (std::getline(csv, line)) {
    ++lines;
    // Noise-free affine on the thesis transform: ISD ~ rounding.
    if (line.rfind("head,thesis,affine,sigma,0,0,15,", 0) == 0) exact = true;
  }
  // Header + 3 models × (7 noise levels × 5 transforms + 9 counts × 2 transforms).
  EXPECT_EQ(lines, 1 + 3 * (7 * 5 + 9 * 2));
  EXPECT_TRUE(exact);
  const auto j = read_json(dir / "f.json");
  EXPECT_EQ(j["repeats"], 2);
  EXPECT_EQ(j["charts"].size(), 6u);
  for (const auto& c : j["charts"]) {
    std::ifstream png(dir / "study" / c.get<std::string>(), std::ios::binary);
    char magic[4] = {};
    png.read(magic, 4);
    EXPECT_EQ(std::string(magic + 1, 3), "PNG") << c;
  }
  EXPECT_TRUE(std::filesystem::exists(dir / "study" / "findings.json"));
  EXPECT_EQ(run_cli("registration-study --mesh " + q(dir / "missing.ply") + " -o " + q(dir / "s2")).exit_code, 2);
  EXPECT_EQ(run_cli("registration-study --mesh " + q(dir / "head.ply")).exit_code, 1);  // no -o
}
