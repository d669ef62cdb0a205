// Facial landmark detection on scans: names and mirror map against the
// generic head's annotations, error handling, and the detected nose tip,
// eye corners and mouth corners on a simulated scan of the ICT neutral head.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>

#include "headforge/core/errors.h"
#include "headforge/detect/face_landmarks.h"
#include "headforge/fit/generic_model.h"
#include "headforge/fit/initial_alignment.h"
#include "headforge/generic/generic_head.h"
#include "headforge/generic/ict_source.h"
#include "headforge/io/landmarks_io.h"
#include "headforge/io/mesh_io.h"
#include "headforge/io/packaged_data.h"
#include "headforge/scansim/scan_sim.h"
#include "helpers.h"

namespace headforge {
namespace {

#define HEADFORGE_REQUIRE_DLIB_MODEL()                                                                  \
  do {                                                                                                  \
    if (!std::filesystem::exists(detect::default_model_path()))                                         \
      GTEST_SKIP() << "dlib landmark model " << detect::default_model_path()                            \
                   << " not found (install libdlib-data or set " << detect::kModelPathEnv << ")";       \
  } while (0)

// What the detector is given in the fit: the generic → scan map of stage 1
// (silhouette alignment with the generic head's clip planes) and the 68
// landmarks on the generic control mesh.
struct HeadFrame {
  Eigen::Matrix4d transform;
  RowMatX3d g68;
};

HeadFrame head_frame(const PointCloud& cloud) {
  const generic::GenericHead head = generic::load_generic_head();
  const fit::FitModel model = fit::fit_model_from(head);
  fit::SilhouetteAlignOptions ao;
  ao.clip_planes = model.clip_planes;
  return {fit::align_silhouettes(model.control, cloud, ao).transform,
          detect::multipie68_positions(head.control, head.annotations)};
}

TEST(FaceLandmarks, NamesAndMirrorMatchTheGenericHead) {
  const generic::GenericHead head = generic::load_generic_head();
  const generic::LandmarkSet* set = head.annotations.find_landmark_set("multipie68");
  ASSERT_NE(set, nullptr);
  EXPECT_EQ(set->landmarks, detect::multipie68_names());
  const auto& mirror = detect::multipie68_mirror();
  const auto& names = detect::multipie68_names();
  for (int i = 0; i < detect::kFaceLandmarkCount; ++i) {
    EXPECT_EQ(mirror[static_cast<size_t>(mirror[static_cast<size_t>(i)])], i);
    const generic::Landmark* l = head.annotations.find_landmark(names[static_cast<size_t>(i)]);
    ASSERT_NE(l, nullptr);
    // The asset's own mirror partner must be the partner of the 68-point map.
    EXPECT_EQ(l->mirror, names[static_cast<size_t>(mirror[static_cast<size_t>(i)])]) << names[static_cast<size_t>(i)];
  }
  EXPECT_EQ(detect::landmark_group(16), detect::LandmarkGroup::Jaw);
  EXPECT_EQ(detect::landmark_group(17), detect::LandmarkGroup::Brows);
  EXPECT_EQ(detect::landmark_group(35), detect::LandmarkGroup::Nose);
  EXPECT_EQ(detect::landmark_group(47), detect::LandmarkGroup::Eyes);
  EXPECT_EQ(detect::landmark_group(48), detect::LandmarkGroup::Mouth);
  EXPECT_THROW(detect::landmark_group(68), InvalidInput);
  const RowMatX3d p = detect::multipie68_positions(head.control, head.annotations);
  EXPECT_EQ(p.rows(), 68);
  // Subject's right (jaw_00) at -x, the nose tip in front of the eye corners.
  EXPECT_LT(p(0, 0), 0.0);
  EXPECT_GT(p(30, 2), p(36, 2));
}

TEST(FaceLandmarks, MissingModelFileIsAnIoErrorNamingIt) {
  detect::FaceLandmarkOptions o;
  o.model_path = "/nonexistent/folder/predictor.dat";
  try {
    detect::FaceLandmarkDetector d(o);
    FAIL() << "no error";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/folder/predictor.dat"), std::string::npos);
  }
  // A file that is not a predictor.
  test::TempDir tmp;
  test::write_text(tmp / "bad.dat", "not a model");
  o.model_path = (tmp / "bad.dat").string();
  EXPECT_THROW(detect::FaceLandmarkDetector{o}, IoError);
  // The environment override.
  setenv(detect::kModelPathEnv, "/somewhere/else.dat", 1);
  EXPECT_EQ(detect::default_model_path(), "/somewhere/else.dat");
  unsetenv(detect::kModelPathEnv);
  EXPECT_EQ(detect::default_model_path(), detect::kDebianModelPath);
}

TEST(FaceLandmarks, BadInputIsRefused) {
  HEADFORGE_REQUIRE_DLIB_MODEL();
  const generic::GenericHead head = generic::load_generic_head();
  const RowMatX3d g68 = detect::multipie68_positions(head.control, head.annotations);
  const detect::FaceLandmarkDetector d;
  PointCloud few;
  few.P = head.control.V.topRows(50);
  EXPECT_THROW(d.detect(few, Eigen::Matrix4d::Identity(), g68), InvalidInput);
  PointCloud cloud;
  cloud.P = head.control.V;
  PointCloud nan = cloud;
  nan.P(3, 1) = std::nan("");
  EXPECT_THROW(d.detect(nan, Eigen::Matrix4d::Identity(), g68), InvalidInput);
  EXPECT_THROW(d.detect(cloud, Eigen::Matrix4d::Identity(), g68.topRows(67)), InvalidInput);
  Eigen::Matrix4d singular = Eigen::Matrix4d::Identity();
  singular(2, 2) = 0.0;
  EXPECT_THROW(d.detect(cloud, singular, g68), InvalidInput);
  detect::FaceLandmarkOptions o;
  o.image_size = 10;
  EXPECT_THROW(detect::FaceLandmarkDetector{o}, InvalidInput);
  o = {};
  o.views.clear();
  EXPECT_THROW(detect::FaceLandmarkDetector{o}, InvalidInput);
  o = {};
  o.views.emplace_back(90.0, 0.0);
  EXPECT_THROW(detect::FaceLandmarkDetector{o}, InvalidInput);
  o = {};
  o.lights.clear();
  EXPECT_THROW(detect::FaceLandmarkDetector{o}, InvalidInput);
  o = {};
  o.lights.emplace_back(0.0, 0.5, -1.0);  // behind the face
  EXPECT_THROW(detect::FaceLandmarkDetector{o}, InvalidInput);
}

TEST(FaceLandmarks, IctNeutralTypicalScan) {
  HEADFORGE_REQUIRE_DATA(obj, "ict/generic_neutral_mesh.obj");
  HEADFORGE_REQUIRE_DLIB_MODEL();
  generic::IctHead ict = generic::load_ict_head(obj.parent_path());
  // Placed somewhere else, turned by 30° (the detector sees what stage 1 finds).
  const Eigen::Isometry3d place =
      Eigen::Translation3d(40, -20, 300) * Eigen::AngleAxisd(30.0 * M_PI / 180.0, Eigen::Vector3d::UnitY());
  generic::place_ict_head(ict, place);
  const TriMesh surface = generic::ict_scan_surface(ict);
  // The typical scan at the benchmark's density (100k points under the
  // sanitizers, where one of the seven points below fell into a hole).
  scansim::ScanOptions so = scansim::preset_options(scansim::Preset::Typical, test::sanitized_build() ? 100000 : 300000, 3);
  so.head_to_mesh = place;
  const scansim::ScanResult scan = scansim::simulate_scan(surface, so);
  PointCloud cloud = scan.cloud;
  cloud.scalars.clear();
  const HeadFrame frame = head_frame(cloud);
  const detect::FaceLandmarkResult r = detect::detect_face_landmarks(cloud, frame.transform, frame.g68);
  ASSERT_EQ(r.landmarks.size(), 68u);
  EXPECT_TRUE(r.face_detected);
  EXPECT_EQ(r.image.width(), 400);
  // Nose tip, the four eye corners, the two mouth corners.
  int valid = 0;
  for (int i : {30, 36, 39, 42, 45, 48, 54}) {
    const detect::FaceLandmark& l = r.landmarks[static_cast<size_t>(i)];
    if (!l.valid) continue;
    ++valid;
    const double e = (l.position - ict.skin.V.row(ict.landmarks68[static_cast<size_t>(i)]).transpose()).norm();
    // Measured on this scan: 0.1 (nose tip) to 1.1 mm; bench/detect_quality
    // on four random heads: eye corners 0.8–2.1, nose tip 0.8, mouth corners
    // 0.9–1.2 mm mean (per-head maxima of the eye group 3.2). 5 mm is a
    // quarter of an eye's width, far below what a misplaced feature gives
    // (the stage-1 generic landmarks are 4–15 mm off, a wrong view 20+ mm).
    EXPECT_LT(e, 5.0) << l.name;
  }
  // Every point's uncertainty is the scatter of its 18 predictions (9
  // shifted rectangles, direct and mirrored) on the front view, averaged
  // over the lights, over the picture's scale.
  for (const detect::FaceLandmark& l : r.landmarks) {
    EXPECT_GT(l.scatter_px, 0.0) << l.name;
    EXPECT_NEAR(l.uncertainty, l.scatter_px / r.camera.pixels_per_unit, 1e-12) << l.name;
  }
  // The three views (front, 5° to each side) all back the seven points and
  // agree on them: measured on this scan 0.13 (nose tip) to 1.55 mm (the
  // right outer eye corner, which the turned views see at a slant); 2.5 mm
  // is half the bound on the error above, while a view that lost the
  // feature (another face, a point on the far side of the nose) would put
  // it 10+ mm off.
  ASSERT_EQ(detect::FaceLandmarkOptions{}.views.size(), 3u);
  for (int i : {30, 36, 39, 42, 45, 48, 54}) {
    const detect::FaceLandmark& l = r.landmarks[static_cast<size_t>(i)];
    if (!l.valid) continue;
    EXPECT_EQ(l.views, 3) << l.name;
    EXPECT_LT(l.view_spread, 2.5) << l.name;
  }
  // All seven on the full scan; at most one in a hole on the sparser one.
  EXPECT_GE(valid, test::sanitized_build() ? 6 : 7);
  // The jaw group carries no weight by default; the rest does.
  for (const detect::FaceLandmark& l : r.landmarks) {
    if (!l.valid) continue;
    EXPECT_EQ(l.weight > 0.0, l.group != detect::LandmarkGroup::Jaw) << l.name;
  }
  const auto targets = r.targets();
  EXPECT_GE(targets.size(), 40u);
}

// A scan of very uneven density: CGAL's scanned mannequin mask (13k
// vertices, dense on the eyes, nose and mouth, several times sparser on the
// cheeks, forehead and neck). Splats sized by the median spacing leave the
// sparse parts open and dlib's face detector does not find the face; splats
// sized by each neighbourhood's spacing and the closing of small gaps close
// them (each of the two alone is enough on this scan).
TEST(FaceLandmarks, ScanOfUnevenDensity) {
  HEADFORGE_REQUIRE_DATA(obj, "ict/generic_neutral_mesh.obj");
  HEADFORGE_REQUIRE_DLIB_MODEL();
  HEADFORGE_REQUIRE_CGAL_DEMO(path, "data/meshes/mannequin-devil.off");
  PointCloud cloud;
  cloud.P = io::read_geometry(path).mesh.V;
  const HeadFrame frame = head_frame(cloud);
  const detect::FaceLandmarkDetector detector;
  const detect::FaceLandmarkResult r = detector.detect(cloud, frame.transform, frame.g68);
  EXPECT_TRUE(r.face_detected);
  // Nose tip, eye corners, mouth corners on the surface (measured: all seven).
  int valid = 0;
  for (int i : {30, 36, 39, 42, 45, 48, 54}) valid += r.landmarks[static_cast<size_t>(i)].valid;
  EXPECT_GE(valid, 6);
  detect::FaceLandmarkOptions fixed;
  fixed.adaptive_splats = false;
  fixed.close_gaps_mm = 0.0;
  const detect::FaceLandmarkDetector fixed_detector(fixed);
  EXPECT_FALSE(fixed_detector.detect(cloud, frame.transform, frame.g68).face_detected)
      << "the open render found the face too: this scan no longer tests the closing";
}

TEST(FaceLandmarks, CliWritesLandmarksThatFitReads) {
  HEADFORGE_REQUIRE_DATA(obj, "ict/generic_neutral_mesh.obj");
  HEADFORGE_REQUIRE_DLIB_MODEL();
  test::TempDir tmp;
  // Usage and bad input.
  EXPECT_EQ(test::run_cli("landmarks").exit_code, 1);
  EXPECT_EQ(test::run_cli("landmarks " + (tmp / "missing.ply").string() + " -o " + (tmp / "l.json").string()).exit_code, 2);
  const auto bad_model = test::run_cli("landmarks " + obj.string() + " -o " + (tmp / "l.json").string() +
                                       " --model " + (tmp / "none.dat").string());
  EXPECT_EQ(bad_model.exit_code, 2);
  EXPECT_NE(bad_model.output.find("none.dat"), std::string::npos);
  const auto scan = test::run_cli("scan-sim " + obj.string() + " -o " + (tmp / "scan.ply").string() +
                                  " --preset typical --points 60000 --quiet");
  ASSERT_EQ(scan.exit_code, 0) << scan.output;
  const auto run = test::run_cli("landmarks " + (tmp / "scan.ply").string() + " -o " + (tmp / "l.json").string() +
                                 " --image " + (tmp / "l.png").string() + " --json " + (tmp / "r.json").string());
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_TRUE(std::filesystem::exists(tmp / "l.png"));
  EXPECT_TRUE(std::filesystem::exists(tmp / "r.json"));
  const align::LandmarkSet set = io::read_landmarks(tmp / "l.json");
  EXPECT_GE(set.size(), 30);
  EXPECT_GE(set.find("nose_base_2"), 0);
}

}  // namespace
}  // namespace headforge
