// The facial landmark detector as the fit's landmark source: a missing
// model file gives no source and says why (the fit then runs without
// landmarks); a model without the 68 Multi-PIE names gets no landmarks and
// a warning instead of wrong matches.
#include <gtest/gtest.h>

#include <filesystem>

#include "headforge/fit/found_landmarks.h"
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

}  // namespace
}  // namespace headforge
