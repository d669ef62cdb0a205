#pragma once
// The evaluation of landmark registration of seed 002 appendix C, reproduced.
//
// Surface pairs are built from one surface S and a known transform T
// (Table C.3: rotation, translation, scaling): the fixed surface is T(S), the
// moving one is S. Points of a pool picked on S are carried by T and
// perturbed with Gaussian noise of standard deviation σ in each coordinate
// (the error of picking them by hand); N of them are drawn at random, S is
// registered onto T(S) through them, and the result is measured by
//   MSE   mean squared distance between the registered moving points and the
//         noisy fixed points (what a registration minimises and reports),
//   ISD   inter-surface distance between the registered S and T(S)
//         (seed 002 §4.5, align/surface_distance.h), and
//   TRE   the true registration error, the RMS distance between each vertex
//         moved by the estimate and by T (known here by construction).
// Each condition (σ, N) is repeated with fresh draws, for every transform
// and model. The thesis's findings are then checked against the numbers
// (see StudyFindings).
//
// Sampling: the ISD and TRE are evaluated on a fixed random subset of the
// surface's vertices (RegistrationStudyOptions::isd_samples per direction,
// drawn once per surface), so that a study of tens of thousands of
// registrations runs in seconds; closest points are still exact distances to
// the whole triangulated surfaces. The registered surface keeps one dynamic
// BVH per thread that is refitted, not rebuilt, for every registration.
//
// Reproducible: every draw comes from a generator seeded by (seed, surface,
// condition, repeat), independent of the thread count; the same noise is used
// for every model and transform, so their curves are paired comparisons.
#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "headforge/align/registration.h"
#include "headforge/core/mesh.h"
#include "headforge/core/progress.h"

namespace headforge::align {

/// One surface of the study and the points a user could pick on it.
struct StudySurface {
  std::string name;
  /// The surface (faces required); units are the surface's own.
  TriMesh mesh;
  /// #P×3 points on the surface from which the correspondences are drawn
  /// (P ≥ the largest correspondence count).
  RowMatX3d landmark_pool;
};

/// A known transform x' = Rz Ry Rx S x + t (see compose_transform).
struct StudyTransform {
  std::string name;
  Eigen::Vector3d rotation_degrees = Eigen::Vector3d::Zero();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  Eigen::Vector3d scale = Eigen::Vector3d::Ones();
  Eigen::Matrix4d matrix() const { return compose_transform(rotation_degrees, translation, scale); }
};

/// The transforms of the default study:
///   thesis     rotation (90°, 15°, 5°), translation (0, 10, −10), scaling
///              (1, 1.5, 1.3): the first row of seed 002 Table C.3;
///   rigid-90   the same rotation and translation without the scaling;
///   rigid-15   15° about y and the same translation;
///   rigid-5    5° about z and the same translation;
///   scale      the scaling (1, 1.5, 1.3) alone.
/// The rigid ones differ only in the initial misalignment; affine and
/// similarity can recover the scaling ones, rigid cannot.
std::vector<StudyTransform> default_study_transforms();

struct RegistrationStudyOptions {
  std::vector<TransformModel> models = {TransformModel::Affine, TransformModel::Similarity, TransformModel::Rigid};
  std::vector<StudyTransform> transforms = default_study_transforms();
  /// Noise levels σ of the σ sweep in percent of the bounding-box diagonal
  /// of the surface the points are picked on (the thesis finds that quality
  /// depends on the ratio of the surface's size to the noise).
  std::vector<double> sigma_percent = {0.0, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0};
  /// Number of correspondences used in the σ sweep (the thesis's 15).
  int sigma_sweep_count = 15;
  /// Correspondence counts of the count sweep (seed 002: 4 … 30).
  std::vector<int> counts = {4, 5, 6, 8, 10, 15, 20, 25, 30};
  /// σ of the count sweep, percent of the diagonal.
  double count_sweep_sigma_percent = 0.5;
  /// Transforms (by name) the count sweep runs on; empty: all. By default
  /// the thesis's transform and its rigid part, which every model can
  /// represent; the noise sweep runs on every transform.
  std::vector<std::string> count_sweep_transforms = {"thesis", "rigid-90"};
  /// Repetitions of every condition (the thesis's 100).
  int repeats = 100;
  std::uint64_t seed = 1;
  /// Vertices sampled on each surface for ISD and TRE (per direction);
  /// 0 or more than the vertex count: all vertices.
  int isd_samples = 100;
  /// Worker threads (0: the OpenMP default).
  int threads = 0;
  Reporter* reporter = nullptr;
};

/// The statistics of one condition over its repeats.
struct StudyRow {
  std::string surface;
  std::string transform;
  TransformModel model = TransformModel::Affine;
  /// "sigma" or "count": which sweep the row belongs to.
  std::string sweep;
  double sigma_percent = 0.0;
  double sigma = 0.0;  ///< in the surface's units
  int count = 0;
  int repeats = 0;
  /// Repeats whose landmarks were degenerate for the model (not in the means).
  int failures = 0;
  double mse_mean = 0.0, mse_std = 0.0;  ///< units²
  double isd_mean = 0.0, isd_std = 0.0;  ///< units
  double tre_mean = 0.0, tre_std = 0.0;  ///< units
  /// ISD and TRE in percent of the surface's diagonal (before the
  /// transform), MSE as its root in percent of it (comparable across
  /// surfaces).
  double isd_percent = 0.0;
  double tre_percent = 0.0;
  double rmse_percent = 0.0;
};

/// Whether the thesis's findings hold in the numbers.
struct StudyFindings {
  /// Over the count sweeps (every surface, transform the model can
  /// represent, model): Spearman rank correlation of the mean ISD with the
  /// mean TRE and of the mean MSE with the mean TRE, averaged. The thesis:
  /// ISD tracks quality, MSE does not.
  double isd_tre_rank_correlation = 0.0;
  double mse_tre_rank_correlation = 0.0;
  /// Largest ratio ISD(15)/ISD(30) and ISD(20)/ISD(30) over the count
  /// sweeps the model can represent (1 = no gain beyond 15 or 20). The
  /// thesis: 15 to 20 correspondences suffice.
  double isd_ratio_15_to_30 = 0.0;
  double isd_ratio_20_to_30 = 0.0;
  /// Smallest share, over the same sweeps, of the ISD reduction from the
  /// fewest correspondences to 30 that is already reached at 15 and at 20.
  double isd_gain_share_15 = 1.0;
  double isd_gain_share_20 = 1.0;
  /// Largest relative spread (max − min)/mean of the mean ISD across the
  /// rigid transforms (same surface, model and condition, σ > 0). The
  /// thesis: results do not depend on the initial misalignment.
  double misalignment_spread = 0.0;
  /// The same spread across all transforms the model can represent
  /// (including the scaled ones, for affine and similarity).
  double misalignment_spread_all = 0.0;
  std::vector<std::string> notes;
};

struct RegistrationStudyResult {
  std::vector<StudyRow> rows;
  StudyFindings findings;
  /// Per surface: the diagonal of its bounding box (before any transform)
  /// and the samples used for ISD and TRE.
  std::vector<double> diagonals;
  std::vector<int> samples_used;
  long registrations = 0;
  double seconds = 0.0;
};

/// Runs the study. Throws InvalidInput for a surface without faces, a pool
/// smaller than the largest count, or invalid options.
RegistrationStudyResult run_registration_study(const std::vector<StudySurface>& surfaces,
                                               const RegistrationStudyOptions& options = {});

/// True when `model` can represent `transform` exactly (rigid: no scaling;
/// similarity: uniform scaling; affine: always).
bool model_represents(TransformModel model, const StudyTransform& transform);

/// Seed 002 appendix C.1 (Table C.2): registering a surface onto a
/// transformed copy of itself and onto a transformed different surface (a
/// different face with the same landmarks), with every pool point, no noise;
/// ISD before registration, after it, and after closest-point deformation.
struct DissimilarityRow {
  std::string moving, fixed, transform;
  TransformModel model = TransformModel::Affine;
  double isd_before = 0.0, isd_after = 0.0, isd_deformed = 0.0;
  double diagonal = 0.0;  ///< of the fixed surface
};

/// `same` and `other` must have row-corresponding landmark pools (the same
/// anatomical points). Full ISD on every vertex.
std::vector<DissimilarityRow> local_dissimilarity_study(const StudySurface& same, const StudySurface& other,
                                                        const StudyTransform& transform,
                                                        const std::vector<TransformModel>& models);

/// `count` points spread over the front of a head by farthest-point sampling:
/// vertices within `radius_fraction` of the bounding-box diagonal of the
/// vertex furthest along `forward` (the nose tip of a head facing +Z),
/// starting from that vertex. For surfaces without picked landmarks.
RowMatX3d farthest_point_landmarks(const TriMesh& mesh, int count, const Eigen::Vector3d& forward = Eigen::Vector3d::UnitZ(),
                                   double radius_fraction = 0.25);

/// Spearman rank correlation of two equally long samples (ties get mean ranks).
double spearman_correlation(const std::vector<double>& a, const std::vector<double>& b);

}  // namespace headforge::align
