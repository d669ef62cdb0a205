// The registration study of seed 002 appendix C (align/registration_study.h)
// on a small synthetic surface: exact recovery without noise, growth with
// noise, determinism across thread counts, the farthest-point pool and the
// rank correlation.
#include <gtest/gtest.h>

#include "headforge/align/registration_study.h"
#include "headforge/core/errors.h"
#include "helpers.h"

using namespace headforge;
using namespace headforge::align;

namespace {

StudySurface surface() {
  StudySurface s;
  s.name = "ellipsoid";
  s.mesh = test::bumped_ellipsoid(24, 48);
  s.landmark_pool = farthest_point_landmarks(s.mesh, 30);
  return s;
}

RegistrationStudyOptions small_options() {
  RegistrationStudyOptions o;
  o.sigma_percent = {0.0, 0.5, 2.0};
  o.counts = {4, 15, 30};
  o.repeats = 4;
  o.isd_samples = 150;
  return o;
}

const StudyRow& row(const RegistrationStudyResult& r, const std::string& transform, TransformModel model,
                    const std::string& sweep, double sigma, int count) {
  for (const StudyRow& w : r.rows)
    if (w.transform == transform && w.model == model && w.sweep == sweep && w.sigma_percent == sigma && w.count == count)
      return w;
  throw std::runtime_error("row not found");
}

}  // namespace

TEST(RegistrationStudy, NoiseFreeConditionsRecoverRepresentableTransforms) {
  const StudySurface s = surface();
  const RegistrationStudyResult r = run_registration_study({s}, small_options());
  // 3 models × (3 noise levels × 5 transforms + 3 counts × 2 transforms).
  ASSERT_EQ(r.rows.size(), 3u * (3u * 5u + 3u * 2u));
  const double diag = r.diagonals[0];
  for (const StudyTransform& t : default_study_transforms())
    for (TransformModel m : {TransformModel::Affine, TransformModel::Similarity, TransformModel::Rigid}) {
      const StudyRow& w = row(r, t.name, m, "sigma", 0.0, 15);
      EXPECT_EQ(w.failures, 0);
      if (model_represents(m, t)) {
        // Exact data: only rounding remains (1e-9 of the diagonal, the bound).
        EXPECT_LT(w.tre_mean, 1e-9 * diag) << t.name << " " << to_string(m);
        EXPECT_LT(w.isd_mean, 1e-9 * diag) << t.name << " " << to_string(m);
        EXPECT_LT(w.mse_mean, 1e-18 * diag * diag);
      } else {
        // Rigid/similarity cannot undo the (1, 1.5, 1.3) scaling: errors of
        // a few percent of the diagonal, far above rounding.
        EXPECT_GT(w.tre_percent, 1.0) << t.name << " " << to_string(m);
        EXPECT_GT(w.isd_mean, 1e-3 * diag);
      }
    }
}

TEST(RegistrationStudy, ErrorsGrowWithNoiseAndShrinkWithCorrespondences) {
  const RegistrationStudyResult r = run_registration_study({surface()}, small_options());
  for (TransformModel m : {TransformModel::Affine, TransformModel::Rigid}) {
    const StudyRow& lo = row(r, "rigid-15", m, "sigma", 0.5, 15);
    const StudyRow& hi = row(r, "rigid-15", m, "sigma", 2.0, 15);
    // Four times the noise: the errors scale with sigma, far beyond the
    // spread of 4 repeats.
    EXPECT_GT(hi.isd_mean, 2.0 * lo.isd_mean);
    EXPECT_GT(hi.tre_mean, 2.0 * lo.tre_mean);
    EXPECT_GT(hi.mse_mean, 4.0 * lo.mse_mean);
  }
  // Affine from 4 points interpolates them (MSE 0) but is far off; from 30
  // points the residual is the noise and the surface is close.
  const StudyRow& n4 = row(r, "thesis", TransformModel::Affine, "count", 0.5, 4);
  const StudyRow& n30 = row(r, "thesis", TransformModel::Affine, "count", 0.5, 30);
  EXPECT_LT(n4.mse_mean, 1e-20 * r.diagonals[0] * r.diagonals[0] + 1e-24);
  EXPECT_GT(n30.mse_mean, n4.mse_mean);
  EXPECT_LT(n30.tre_mean, n4.tre_mean);
  EXPECT_LT(n30.isd_mean, n4.isd_mean);
}

TEST(RegistrationStudy, SameNumbersForAnyThreadCount) {
  RegistrationStudyOptions o = small_options();
  o.transforms.resize(2);
  o.threads = 1;
  const RegistrationStudyResult a = run_registration_study({surface()}, o);
  o.threads = 2;
  const RegistrationStudyResult b = run_registration_study({surface()}, o);
  ASSERT_EQ(a.rows.size(), b.rows.size());
  for (size_t i = 0; i < a.rows.size(); ++i) {
    EXPECT_EQ(a.rows[i].isd_mean, b.rows[i].isd_mean);
    EXPECT_EQ(a.rows[i].mse_mean, b.rows[i].mse_mean);
    EXPECT_EQ(a.rows[i].tre_mean, b.rows[i].tre_mean);
  }
}

TEST(RegistrationStudy, RejectsTooSmallPools) {
  StudySurface s = surface();
  s.landmark_pool.conservativeResize(10, 3);
  EXPECT_THROW(run_registration_study({s}, small_options()), InvalidInput);
  StudySurface flat = surface();
  flat.mesh.F.resize(0, 3);
  EXPECT_THROW(run_registration_study({flat}, small_options()), InvalidInput);
}

TEST(RegistrationStudy, LocalDissimilarityNeedsDeformation) {
  // Same topology, different shape; the pools are the same vertices of each.
  StudySurface a = surface(), b = a;
  b.name = "other";
  b.mesh = test::bumped_ellipsoid(24, 48, 1.05, 1.25, 0.85, 0.25);
  for (int k = 0; k < 30; ++k) {
    a.landmark_pool.row(k) = a.mesh.V.row(36 * k);
    b.landmark_pool.row(k) = b.mesh.V.row(36 * k);
  }
  const std::vector<DissimilarityRow> rows =
      local_dissimilarity_study(a, b, default_study_transforms()[0], {TransformModel::Affine});
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_GT(rows[0].isd_before, 0.1);
  // The same surface: recovered to rounding (1e-9 of the diagonal).
  EXPECT_LT(rows[0].isd_after, 1e-9 * rows[0].diagonal);
  // A different surface keeps a gap that the closest-point step reduces.
  EXPECT_GT(rows[1].isd_after, 1e-3 * rows[1].diagonal);
  EXPECT_LT(rows[1].isd_deformed, rows[1].isd_after);
}

TEST(RegistrationStudy, FarthestPointPoolStartsAtTheTipAndSpreads) {
  const TriMesh m = test::bumped_ellipsoid(24, 48);
  const RowMatX3d P = farthest_point_landmarks(m, 20);
  ASSERT_EQ(P.rows(), 20);
  double top = -1e9;
  for (int i = 0; i < m.num_vertices(); ++i) top = std::max(top, m.V(i, 2));
  EXPECT_EQ(P(0, 2), top);
  for (int i = 0; i < P.rows(); ++i)
    for (int j = i + 1; j < P.rows(); ++j) EXPECT_GT((P.row(i) - P.row(j)).norm(), 1e-3);
  EXPECT_THROW(farthest_point_landmarks(m, 0), InvalidInput);
}

TEST(RegistrationStudy, SpearmanCorrelation) {
  EXPECT_DOUBLE_EQ(spearman_correlation({1, 2, 3, 4}, {10, 20, 30, 45}), 1.0);
  EXPECT_DOUBLE_EQ(spearman_correlation({1, 2, 3, 4}, {4, 3, 2, 1}), -1.0);
  // Ties share ranks: ranks (0.5, 0.5, 2) against (0, 1, 2) -> 0.866.
  EXPECT_NEAR(spearman_correlation({1, 1, 2}, {1, 2, 3}), std::sqrt(3.0) / 2.0, 1e-12);
  EXPECT_EQ(spearman_correlation({1}, {1}), 0.0);
}
