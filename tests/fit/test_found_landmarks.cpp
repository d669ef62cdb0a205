// The facial landmark detector as the fit's landmark source: a missing
// model file gives no source and says why (the fit then runs without
// landmarks); a model without the 68 Multi-PIE names gets no landmarks and
// a warning instead of wrong matches.
#include <gtest/gtest.h>

#include <filesystem>

#include "headforge/core/errors.h"
#include "headforge/fit/found_landmarks.h"
#include "headforge/fit/generic_model.h"
#include "headforge/generic/generic_head.h"
#include "helpers.h"

namespace headforge {
namespace {

TEST(FoundLandmarks, MissingModelFileGivesNoSourceAndTheReason) {
  const test::TempDir tmp;
  detect::FaceLandmarkOptions o;
  o.model_path = (tmp.path() / "no_such_predictor.dat").string();
  std::string why;
  const fit::LandmarkSource source = fit::default_facial_landmark_source(&why, o);
  EXPECT_FALSE(static_cast<bool>(source));
  EXPECT_NE(why.find("no_such_predictor.dat"), std::string::npos) << why;
}

TEST(FoundLandmarks, ModelWithoutTheMultiPieNamesGetsAWarningAndNoLandmarks) {
  if (!std::filesystem::exists(detect::default_model_path()))
    GTEST_SKIP() << "dlib landmark model " << detect::default_model_path() << " not found";
  // Loading the 100 MB predictor takes many seconds under the sanitizers.
  if (test::sanitized_build()) GTEST_SKIP() << "model loading skipped in the sanitizer build";
  std::string why;
  const fit::LandmarkSource source = fit::default_facial_landmark_source(&why);
  ASSERT_TRUE(static_cast<bool>(source)) << why;
  fit::FitModel model;
  model.control.V = RowMatX3d::Identity(3, 3);
  model.control.F.resize(1, 3);
  model.control.F << 0, 1, 2;
  model.landmarks.push_back({"lm0", 0, Eigen::Vector3d(1, 0, 0)});
  PointCloud scan;
  scan.P = RowMatX3d::Random(500, 3);
  const fit::FoundLandmarks found = source(scan, Eigen::Matrix4d::Identity(), model);
  EXPECT_TRUE(found.landmarks.empty());
  ASSERT_EQ(found.warnings.size(), 1u);
  EXPECT_NE(found.warnings[0].find("jaw_00"), std::string::npos) << found.warnings[0];
}

// A landmark source's directions (FoundLandmarks::directions, landmarks held
// along one direction) must match its landmarks in number.
TEST(FoundLandmarks, DirectionsMustMatchTheLandmarks) {
  const generic::GenericHead head = generic::load_generic_head();
  const fit::FitModel model = fit::fit_model_from(head);
  // The generic head itself as the scan: its vertices and face centroids.
  PointCloud scan;
  const TriMesh& m = head.control;
  scan.P.resize(m.num_vertices() + m.num_faces(), 3);
  scan.P.topRows(m.num_vertices()) = m.V;
  for (int f = 0; f < m.num_faces(); ++f)
    scan.P.row(m.num_vertices() + f) = (m.V.row(m.F(f, 0)) + m.V.row(m.F(f, 1)) + m.V.row(m.F(f, 2))) / 3.0;
  ASSERT_GE(model.landmarks.size(), 2u);
  auto source_with = [&](int directions) {
    return [&model, directions](const PointCloud&, const Eigen::Matrix4d& T, const fit::FitModel&) {
      fit::FoundLandmarks found;
      for (int k = 0; k < 2; ++k) {
        const fit::ModelLandmark& l = model.landmarks[static_cast<size_t>(k)];
        Eigen::Vector3d g = Eigen::Vector3d::Zero();
        for (int c = 0; c < 3; ++c) g += l.bary[c] * model.control.V.row(model.control.F(l.face, c)).transpose();
        found.landmarks.emplace_back(l.name, T.topLeftCorner<3, 3>() * g + T.topRightCorner<3, 1>());
        found.weights.push_back(1.0);
      }
      for (int k = 0; k < directions; ++k) found.directions.push_back(Eigen::Vector3d::UnitY());
      return found;
    };
  };
  fit::FitOptions o;
  o.levels = 0;
  o.landmark_source = source_with(1);
  EXPECT_THROW(fit::fit_scan(model, scan, o), InvalidInput);
  o.landmark_source = source_with(2);  // both held along y only
  const fit::FitResult r = fit::fit_scan(model, scan, o);
  EXPECT_EQ(r.found_landmarks, 2);
}

}  // namespace
}  // namespace headforge
