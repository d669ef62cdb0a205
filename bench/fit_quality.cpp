// The quality bar of the scan fit (docs/scansim.md, "Benchmark"): random ICT
// heads in arbitrary position and yaw, scanned by the virtual scanner
// (`typical`, 300,000 points), fitted fully automatically (the default
// generic head asset, 3 levels, no landmarks given; the facial landmark
// detector finds some, as in `headforge fit`; --no-auto-landmarks turns it
// off), and measured against the truth:
//  - correspondence error: every point of the asset's ICT correspondence
//    read off the fit with locate (finest level) against the same ICT vertex
//    on the true head, over the face (ICT 0..9408) and the whole skin
//    (0..11247): mean / median / p95 / max, mm;
//  - the 68 Multi-PIE landmarks of the asset against their ICT vertices on
//    the true head: mean (max), mm;
//  - scan → surface: from the fit's stage table (its own clipped points) and
//    from every true-skin scan point to the finest level, mean / max in % of
//    the scan's bounding-box diagonal.
// Also the same head scanned rotated by 90° and 180° about each axis and in
// metres, and the "Realistic scan" of the peers' baseline table
// (../shared/peers/BASELINES.md) reproduced on identity005, in that table's
// form beside the peers' rows.
//
//   scripts/bench_fit_quality.sh, or build/bin/fit_quality [--ict DIR] [--heads N] [--first-head K] [--points N] [--no-variants]
//                           [--no-realistic] [--json FILE] [--neutral] [--ict-template] [--preset NAME] ...
//
// Needs ../shared/data/ict (or $HEADFORGE_DATA/ict, or --ict); exits 0 with
// a message when it is absent. A plain program (not Google Benchmark): one
// fit takes seconds and the figures are accuracies, not only times.
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <map>
#include <cctype>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "command_line.h"
#include "detector_options.h"
#include "error_stats.h"
#include "headforge/core/build_paths.h"
#include "headforge/core/errors.h"
#include "headforge/core/geometry.h"
#include "headforge/core/mesh_index.h"
#include "headforge/core/point_index.h"
#include "headforge/fit/fit_scan.h"
#include "headforge/fit/found_landmarks.h"
#include "headforge/fit/generic_model.h"
#include "headforge/fit/locate.h"
#include "headforge/generic/annotate.h"
#include "headforge/generic/generic_head.h"
#include "headforge/generic/ict_source.h"
#include "headforge/io/file_util.h"
#include "headforge/io/mesh_io.h"
#include "headforge/scansim/scan_sim.h"
#include "headforge/viz/colormap.h"
#include "headforge/viz/render.h"

namespace {

using namespace headforge;
using Stats = bench::ErrorStats;
using bench::fmt;
Stats stats(std::vector<double> v) { return bench::error_stats(std::move(v)); }

constexpr int kFaceEnd = 9409;  // ICT face vertices 0..9408

std::string fmt4(const Stats& s) { return fmt(s.mean) + " / " + fmt(s.median) + " / " + fmt(s.p95) + " / " + fmt(s.max, 1); }

nlohmann::json stats_json(const Stats& s) {
  return {{"mean", s.mean}, {"median", s.median}, {"p95", s.p95}, {"max", s.max}, {"count", s.count}};
}

const char* const kRegions[] = {"eyes", "brows", "nose", "mouth", "jaw", "cheeks", "ears", "forehead", "rest"};
constexpr int kNumRegions = 9;
constexpr double kRegionMm = 20.0;

int landmark_region(const std::string& n) {
  auto starts = [&](const char* p) { return n.rfind(p, 0) == 0; };
  if (starts("eye_")) return 0;
  if (starts("brow_") || n == "glabella") return 1;
  if (starts("nose_") || n == "nasion" || n == "rhinion" || n == "pronasale" || n == "subnasale") return 2;
  if (starts("lip_") || n == "stomion" || starts("labrale_") || n == "mid_philtrum") return 3;
  if (starts("jaw_") || starts("gonion") || n == "pogonion" || n == "gnathion" || n == "menton" ||
      n == "mentolabial_sulcus")
    return 4;
  if (starts("zygion")) return 5;
  if (starts("ear_") || starts("preauricular")) return 6;
  return -1;
}

/// Everything measured on one fit.
struct Measured {
  std::string name;
  double seconds = 0;
  double cpu_seconds = 0;  ///< CPU time of the fit (all threads)
  Stats skin, face, lm68, skin_covered, face_covered;
  /// Per stage (control mesh after stages 1-3, the finest level): covered
  /// face mean, 68-landmark mean, and per region the covered mean error and
  /// the length of the mean error vector (a consistent slide shows as a
  /// mean vector nearly as long as the mean error) with its head-frame
  /// components (x left, y up, z forward).
  struct StageCorr {
    std::string stage;
    double face_covered = 0, lm68 = 0;
    double region_mean[kNumRegions] = {};
    Eigen::Vector3d region_vec[kNumRegions];
    int region_count[kNumRegions] = {};
  };
  std::vector<StageCorr> stage_corr;
  /// Covered face vertices whose true position has a scan point within
  /// kObservedMm (the scanner saw them) and the others (holes, occlusion):
  /// mean error and count at the finest level.
  double face_observed = 0, face_unobserved = 0;
  int face_observed_count = 0, face_unobserved_count = 0;
  /// The covered face split at the neck: above (the face proper) and the
  /// neck's front (Context::neck_front).
  double face_above_neck = 0, face_neck = 0;
  int face_above_neck_count = 0, face_neck_count = 0;
  double surface_mean_mm = 0, surface_max_mm = 0, surface_mean_pct = 0, surface_max_pct = 0;
  double scan_diagonal = 0;
  std::string stage_table;
  std::vector<fit::StageMetrics> stages;
  bool monotone = true;
  std::string failure;
};

struct Context {
  fit::FitModel model;
  std::vector<fit::GenericPoint> ict_points;  // ICT skin correspondence (on the control mesh)
  /// The same defined on the fits' finest level (fit::ict_points_on_level),
  /// read there; empty: ict_points everywhere.
  std::vector<fit::GenericPoint> ict_level_points;
  std::vector<fit::GenericPoint> lm_points;   // 68 Multi-PIE landmarks
  std::vector<int> lm_ict;                    // their ICT vertices
  /// ICT vertices whose correspondence point on the generic control mesh lies
  /// within kCoveredMm of the ICT neutral's vertex (the asset represents
  /// them); the others (where the control mesh does not reach: the end of
  /// the neck, the eye and mouth openings' inner rims) carry the asset's
  /// own offset into every fit.
  std::vector<char> covered;
  /// Region of every ICT skin vertex (index into kRegions): the region of
  /// the nearest annotated landmark on the ICT neutral when it is within
  /// kRegionMm, else forehead (face vertices above the brows) or rest.
  std::vector<int> region;
  /// ICT face vertices on the front of the neck (kNeckMm below the chin).
  std::vector<char> neck_front;
  /// Annotation region of every control face (--dump): the first of
  /// kDumpRegions holding all three corners, else "other".
  std::vector<std::string> face_region;
};

/// --control-correspondence: the ICT points as the closest points on the
/// control mesh (fit::ict_points), not on the fits' finest level.
bool g_control_correspondence = false;
/// --dump DIR: per run, the finest level and the far scan points (see dump_far_points).
std::filesystem::path g_dump_dir;
/// The simulated scan being fitted (source face and view of every point), for --dump.
const scansim::ScanResult* g_scan_truth = nullptr;
/// Most specific first.
const char* const kDumpRegions[] = {"eyes", "nostrils", "lips", "ears", "forehead", "lower_jaw", "neck", "scalp", "face"};

/// --dump: where the largest scan → surface distances of the measured,
/// not isolated points are. Writes DIR/<run>_finest.ply and DIR/<run>_far.ply
/// (the points farther than 1% of the diagonal, with their distance in % of
/// the diagonal, view, whether they sample an eyeball, the annotation region
/// at their closest fitted point as an index into kDumpRegions, and the sign:
/// +1 in front of the fitted surface, −1 behind), and prints the points
/// beyond 1.2% grouped by region, source and view, and the 12 farthest.
void dump_far_points(const Context& ctx, const std::string& name, const PointCloud& cloud, const fit::FitResult& r,
                     const TriMesh& finest, int levels, int skin_faces, const MeshIndex& truth_index,
                     const Eigen::Affine3d& truth_from_scan) {
  std::string file;
  for (char c : name) file += std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
  std::filesystem::create_directories(g_dump_dir);
  io::write_mesh(finest, g_dump_dir / (file + "_finest.ply"));
  const double diag = r.diagonal;
  std::vector<int> rows;
  int flagged[2] = {}, total[2] = {};  // [0] simulated outliers, [1] surface samples
  for (size_t i = 0; i < r.metric_indices.size(); ++i) {
    if (!r.metric_isolated[i]) rows.push_back(r.metric_indices[i]);
    if (!g_scan_truth) continue;
    const int surface = g_scan_truth->source_face[r.metric_indices[i]] >= 0;
    ++total[surface];
    flagged[surface] += r.metric_isolated[i];
  }
  if (g_scan_truth) {
    // Mean distance by what the points sample (all measured points, in scan units).
    RowMatX3d Q(static_cast<Eigen::Index>(r.metric_indices.size()), 3);
    for (size_t i = 0; i < r.metric_indices.size(); ++i) Q.row(static_cast<Eigen::Index>(i)) = cloud.P.row(r.metric_indices[i]);
    const Eigen::VectorXd dq = MeshIndex(finest).closest_points(Q).distance;
    double sum[3] = {}, big[3] = {};
    int cnt[3] = {};
    for (size_t i = 0; i < r.metric_indices.size(); ++i) {
      const int sf = g_scan_truth->source_face[r.metric_indices[i]];
      const int c = sf < 0 ? 0 : sf < skin_faces ? 1 : 2;
      sum[c] += dq[static_cast<Eigen::Index>(i)];
      big[c] += dq[static_cast<Eigen::Index>(i)] > 0.01 * r.diagonal;
      ++cnt[c];
    }
    const char* what[] = {"outliers", "skin", "eyeball"};
    std::cout << "  measured points by source (count, mean distance, share of the stage mean, beyond 1%):";
    for (int c = 0; c < 3; ++c)
      std::cout << "  " << what[c] << " " << cnt[c] << ", " << fmt(cnt[c] ? sum[c] / cnt[c] : 0.0, 3) << ", "
                << fmt(sum[c] / static_cast<double>(Q.rows()), 3) << ", " << big[c];
    std::cout << "\n";
  }
  if (g_scan_truth)
    std::cout << "  isolated points: " << flagged[0] << " of the " << total[0] << " measured simulated outliers, "
              << flagged[1] << " of the " << total[1] << " measured surface samples\n";
  RowMatX3d P(static_cast<Eigen::Index>(rows.size()), 3);
  for (size_t i = 0; i < rows.size(); ++i) P.row(static_cast<Eigen::Index>(i)) = cloud.P.row(rows[i]);
  const MeshIndex index(finest);
  const ClosestPoints cp = index.closest_points(P);
  const RowMatX3d FN = face_normals(finest);
  auto region_of = [&](int level_face) {
    const size_t f = static_cast<size_t>(level_face >> (2 * levels));
    if (f >= ctx.face_region.size()) return 9;  // another generic model (the ICT template run)
    const std::string& n = ctx.face_region[f];
    for (int k = 0; k < 9; ++k)
      if (n == kDumpRegions[k]) return k;
    return 9;
  };
  struct Far {
    int row;
    double pct, sign, truth_mm;
    int region, view, source;  // source: 0 skin, 1 eyeball, −1 outlier or unknown
  };
  std::vector<Far> far;
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    const double pct = 100.0 * cp.distance[i] / diag;
    if (pct <= 1.0) continue;
    Far f{rows[static_cast<size_t>(i)], pct, 0.0, -1.0, region_of(cp.face[i]), -1, -1};
    f.sign = (P.row(i) - cp.point.row(i)).dot(FN.row(cp.face[i])) >= 0.0 ? 1.0 : -1.0;
    if (g_scan_truth) {
      const int sf = g_scan_truth->source_face[f.row];
      f.view = g_scan_truth->view[f.row];
      f.source = sf < 0 ? -1 : sf < skin_faces ? 0 : 1;
    }
    const Eigen::Vector3d x = truth_from_scan * Eigen::Vector3d(P.row(i).transpose());
    // Off its noise-free sample (noise and view misregistration) when known, else off the true skin.
    f.truth_mm = g_scan_truth && f.source >= 0 ? (x - g_scan_truth->clean.row(f.row).transpose()).norm()
                                              : truth_index.closest_points(RowMatX3d(x.transpose())).distance[0];
    far.push_back(f);
  }
  std::sort(far.begin(), far.end(), [](const Far& a, const Far& b) { return a.pct > b.pct; });
  PointCloud out;
  out.P.resize(static_cast<Eigen::Index>(far.size()), 3);
  Eigen::VectorXd dist(out.P.rows()), view(out.P.rows()), eye(out.P.rows()), reg(out.P.rows()), sign(out.P.rows());
  for (size_t k = 0; k < far.size(); ++k) {
    const Eigen::Index i = static_cast<Eigen::Index>(k);
    out.P.row(i) = cloud.P.row(far[k].row);
    dist[i] = far[k].pct;
    view[i] = far[k].view;
    eye[i] = far[k].source;
    reg[i] = far[k].region;
    sign[i] = far[k].sign;
  }
  out.scalars = {{"distance_percent", dist}, {"view", view}, {"eyeball", eye}, {"region", reg}, {"sign", sign}};
  io::write_point_cloud(out, g_dump_dir / (file + "_far.ply"));
  std::map<std::string, std::pair<int, double>> groups;
  for (const Far& f : far) {
    if (f.pct <= 1.2) continue;
    const std::string key = std::string(f.region < 9 ? kDumpRegions[f.region] : "other") +
                            (f.source == 1 ? ", eyeball" : f.source == 0 ? ", skin" : ", ?") +
                            (f.sign > 0 ? ", in front" : ", behind") + ", view " + std::to_string(f.view);
    auto& g = groups[key];
    ++g.first;
    g.second = std::max(g.second, f.pct);
  }
  std::cout << "  far points (" << far.size() << " beyond 1% of the diagonal; beyond 1.2% by region, source, side, view: "
            << "count, max %):\n";
  for (const auto& [k, g] : groups) std::cout << "    " << k << ": " << g.first << ", " << fmt(g.second) << "\n";
  for (size_t k = 0; k < std::min<size_t>(12, far.size()); ++k) {
    const Far& f = far[k];
    const Eigen::Vector3d x = cloud.P.row(f.row).transpose();
    std::cout << "    " << fmt(f.pct) << "% at (" << fmt(x.x(), 1) << ", " << fmt(x.y(), 1) << ", " << fmt(x.z(), 1)
              << "): " << (f.region < 9 ? kDumpRegions[f.region] : "other")
              << (f.source == 1 ? ", eyeball" : f.source == 0 ? ", skin" : ", ?") << ", view " << f.view
              << (f.sign > 0 ? ", in front" : ", behind") << ", " << fmt(f.truth_mm) << " mm off its true position\n";
  }
}



constexpr double kCoveredMm = 2.0;
/// A true face vertex counts as observed when a scan point lies this close.
constexpr double kObservedMm = 1.5;
constexpr double kNeckMm = 10.0;

/// --noisy-landmarks SIGMA (mm; < 0: off).
double g_noisy_landmarks_mm = -1.0;
// The asset's exact landmarks (--with-landmarks) are weighted 3 × the default landmark
// weight (ω 30 against 10, which is set for hand-picked ones a few
// millimetres off); docs/fit.md, "Against the peers". --set exact_weight=W.
double g_exact_landmark_weight = 3.0;
// The peers' comparison: the ICT neutral skin as the generic model (the
// peers' template) and its settings, each found on the realistic scan
// (docs/fit.md, "Against the peers"); the asset's fits do not use them.
struct PeerTemplateSettings {
  // The rims of its openings (eyes, mouth) and this many rings around them
  // get this stiff membrane (fit::vertices_near_openings). --set
  // open_rings=N, --set open_membrane=W.
  int open_rings = 6;
  double open_membrane = 20.0;
  // Exact landmarks 30 × the default weight (ω 300), with this share of the
  // affine ICP (the default 0.5 is for hand-picked landmarks); on the
  // asset's typical-head fits these made head 0 worse. --set
  // ict_exact_weight=W, --set ict_icp_share=S.
  double exact_weight = 30.0;
  double icp_share = 0.8;
  // FitModel::opening_vertices: the openings' rims and this many rings (the
  // outer eye corners lie 7–9 rings from the eye loops, which run inside
  // the sockets; 6 rings or fewer let the eyeball points pull them in).
  // --set behind_rings=N (< 0: none).
  int behind_rings = 10;
  // No clipping plane, as the peers had none (the asset's neck plane left
  // the scan's neck unfitted: surface distance 0.81 against 0.25 mm).
  // --set ict_clip=1: the asset's neck plane.
  bool clip = false;
  // Global fitting's stopping tolerance: 1e-5 runs to the iteration cap
  // (30), which brings the face median from 0.24 to 0.22 mm. --set
  // ict_tolerance=T.
  double tolerance = 1e-5;
  // Local fitting's blend fall-off as a fraction of the scan's diagonal:
  // 4/30 instead of the thesis's 1/30 (the asset's default) carries the
  // boxes' maps farther over the forehead and cheeks, face median 0.22 ->
  // 0.20 mm. --set ict_falloff=F.
  double falloff = 4.0 / 30.0;
  // Global fitting's final membrane weight: 0.1 instead of the asset's 0.04 (0.02 when it was chosen)
  // (0.05-0.4 give the same: face median 0.20 -> 0.19 mm). --set
  // ict_membrane=K.
  double membrane = 0.1;
};
PeerTemplateSettings g_peer_template;
/// --set ict_only=1: of the realistic scan's fits, only the ICT template's.
bool g_ict_only = false;
/// --set worst=N: print the N face vertices with the largest error (ICT template run).
int g_worst = 0;
/// --auto-landmarks: the facial landmark detector as the fit's landmark source.
fit::LandmarkSource g_auto_source;
/// --set drop_box=K: leave out feature box K (experiments; -1: none).
int g_drop_box = -1;

/// --dump: the true head coloured by the correspondence error of every ICT
/// vertex at the finest level (magnitude, and the signed vertical and
/// forward components in the head frame; uncovered vertices grey), front and
/// side, as NAME_correspondence.png.
template <class OnTruth>
void dump_correspondence_picture(const Context& ctx, const std::string& name, const generic::IctHead& truth,
                                 const std::vector<fit::LocatedPoint>& ict, const OnTruth& on_truth,
                                 const Eigen::Matrix3d& head_from_truth) {
  constexpr double kMaxMm = 4.0;
  const int n = truth.skin.num_vertices();
  RowMatX3d err = RowMatX3d::Zero(n, 3);
  for (size_t i = 0; i < ict.size() && static_cast<int>(i) < n; ++i)
    err.row(static_cast<int>(i)) =
        (head_from_truth * (on_truth(ict[i].position) - truth.skin.V.row(static_cast<int>(i)).transpose())).transpose();
  TriMesh head = truth.skin;
  head.V = truth.skin.V * head_from_truth.transpose();
  std::vector<viz::Image> rows;
  for (int channel = 0; channel < 3; ++channel) {
    viz::MeshStyle style;
    RowMatX3d c(n, 3);
    for (int i = 0; i < n; ++i) {
      viz::Rgb rgb{128, 128, 128};
      if (static_cast<size_t>(i) < ctx.covered.size() && ctx.covered[static_cast<size_t>(i)]) {
        if (channel == 0)
          rgb = viz::map_color(err.row(i).norm() / kMaxMm);
        else
          rgb = viz::map_color(0.5 + 0.5 * err(i, channel) / kMaxMm, viz::Colormap::Diverging);
      }
      c.row(i) << rgb.r / 255.0, rgb.g / 255.0, rgb.b / 255.0;
    }
    style.vertex_colors = c;
    std::vector<viz::Image> views = {viz::render_mesh(head, viz::View::Front, 420, style),
                                     viz::render_mesh(head, viz::View::Left, 420, style)};
    views.push_back(channel == 0 ? viz::colorbar(0, kMaxMm, "error (mm)", viz::Colormap::Viridis, 400)
                                 : viz::colorbar(-kMaxMm, kMaxMm, channel == 1 ? "error up (mm)" : "error forward (mm)",
                                                 viz::Colormap::Diverging, 400));
    rows.push_back(viz::hstack(views));
  }
  std::string file = name;
  for (char& ch : file)
    if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
  std::filesystem::create_directories(g_dump_dir);
  viz::write_png(viz::vstack(rows), g_dump_dir / (file + "_correspondence.png"));
}

/// Fits `cloud` (the scan, possibly moved by scan_from_truth: scan =
/// M · truth coordinates) and measures it against the true head.
Measured fit_and_measure(const Context& ctx, const std::string& name, const PointCloud& cloud,
                         const Eigen::Affine3d& scan_from_truth, const generic::IctHead& truth,
                         const TriMesh& truth_skin_mesh, const Eigen::Matrix3d& head_from_truth,
                         const fit::FitOptions& base, bool exact_landmarks,
                         double exact_weight = g_exact_landmark_weight) {
  Measured m;
  m.name = name;
  fit::FitResult r;
  fit::FitOptions options = base;
  if (g_noisy_landmarks_mm >= 0.0 && !exact_landmarks) {
    // A simulated detector: the true positions of the 68 landmarks but the
    // jaw outline (0..16), each moved by Gaussian noise of the given σ per
    // axis, in the head's frame; the error a detector would have.
    options.landmark_source = [&, scan_from_truth](const PointCloud&, const Eigen::Matrix4d&, const fit::FitModel&) {
      fit::FoundLandmarks f;
      std::mt19937 rng(12345);
      std::normal_distribution<double> n(0.0, g_noisy_landmarks_mm);
      for (size_t k = 17; k < ctx.lm_points.size(); ++k) {
        const Eigen::Vector3d e(n(rng), n(rng), n(rng));
        f.landmarks.emplace_back(ctx.lm_points[k].name,
                                 scan_from_truth * Eigen::Vector3d(truth.skin.V.row(ctx.lm_ict[k]).transpose() + e));
      }
      return f;
    };
  }
  if (g_auto_source && !exact_landmarks) {
    // The detector, and its error against the truth per group (jaw 0-16,
    // brows 17-26, nose 27-35, eyes 36-47, mouth 48-67), printed.
    options.landmark_source = [&, scan_from_truth](const PointCloud& scan, const Eigen::Matrix4d& T,
                                                   const fit::FitModel& model) {
      fit::FoundLandmarks f = g_auto_source(scan, T, model);
      const Eigen::Affine3d truth_from_scan = scan_from_truth.inverse();
      double sum[5] = {}, used[5] = {};
      Eigen::Vector3d vec[5];
      for (auto& v : vec) v.setZero();
      int n[5] = {};
      for (size_t i = 0; i < f.landmarks.size(); ++i) {
        for (size_t k = 0; k < ctx.lm_points.size(); ++k)
          if (ctx.lm_points[k].name == f.landmarks[i].first) {
            const int g = k < 17 ? 0 : k < 27 ? 1 : k < 36 ? 2 : k < 48 ? 3 : 4;
            const double e =
                (truth_from_scan * f.landmarks[i].second - truth.skin.V.row(ctx.lm_ict[k]).transpose()).norm();
            sum[g] += e;
            vec[g] += head_from_truth * (truth_from_scan * f.landmarks[i].second -
                                         truth.skin.V.row(ctx.lm_ict[k]).transpose());
            ++n[g];
            used[g] += f.weights.empty() || f.weights[i] > 0.0;
          }
      }
      std::cout << "  detected landmarks (mean error, mm, count; mean error vector x left / y up / z forward): ";
      const char* names[] = {"jaw", "brows", "nose", "eyes", "mouth"};
      for (int g = 0; g < 5; ++g) {
        std::cout << names[g] << " " << (n[g] ? fmt(sum[g] / n[g]) : "-") << " (" << n[g];
        if (n[g]) {
          const Eigen::Vector3d v = vec[g] / n[g];
          std::cout << "; " << fmt(v.x(), 1) << "," << fmt(v.y(), 1) << "," << fmt(v.z(), 1);
        }
        std::cout << ")  ";
      }
      std::cout << "\n";
      for (const auto& w : f.warnings) std::cout << "  " << w << "\n";
      return f;
    };
  }
  if (exact_landmarks) {
    // The 68 landmarks' true positions (the peers' condition: exact,
    // noise-free), each with weight exact_weight.
    for (size_t k = 0; k < ctx.lm_points.size(); ++k)
      options.landmarks.emplace_back(ctx.lm_points[k].name,
                                     scan_from_truth * Eigen::Vector3d(truth.skin.V.row(ctx.lm_ict[k]).transpose()));
    options.landmark_weights.assign(options.landmarks.size(), exact_weight);
  }
  const std::clock_t cpu0 = std::clock();
  try {
    r = fit::fit_scan(ctx.model, cloud, options);
  } catch (const std::exception& e) {
    m.failure = e.what();
    return m;
  }
  m.seconds = r.seconds;
  m.cpu_seconds = static_cast<double>(std::clock() - cpu0) / CLOCKS_PER_SEC;
  m.stage_table = fit::format_stage_table(r) + "(global fitting: " + std::to_string(r.global.iterations.size()) +
                  " iterations; the fit took " + fmt(m.seconds, 1) + " s wall, " + fmt(m.cpu_seconds, 1) +
                  " s CPU)\n";
  m.stages = r.stages;
  for (size_t i = 1; i < r.stages.size(); ++i)
    if (r.stages[i].mean > r.stages[i - 1].mean * 1.0001) m.monotone = false;
  const Eigen::Affine3d truth_from_scan = scan_from_truth.inverse();
  const auto on_truth = [&](const Eigen::Vector3d& p) { return Eigen::Vector3d(truth_from_scan * p); };
  const subdiv::Hierarchy& h = r.hierarchy.hierarchy;
  std::vector<fit::LocatedPoint> ict, lm;
  TriMesh finest;
  if (h.levels() > 0) {
    ict = fit::locate(h, ctx.ict_level_points.empty() ? ctx.ict_points : ctx.ict_level_points);
    lm = fit::locate(h, ctx.lm_points);
    finest = subdiv::hierarchy_level_mesh(h, h.levels());
  } else {
    ict = fit::locate_on_control(r.control, ctx.ict_points);
    lm = fit::locate_on_control(r.control, ctx.lm_points);
    finest = r.control;
  }
  if (!g_dump_dir.empty()) {
    const MeshIndex truth_index(truth_skin_mesh);
    dump_far_points(ctx, name, cloud, r, finest, h.levels(), truth.skin.num_faces(), truth_index,
                    scan_from_truth.inverse());
  }
  // Correspondence after every stage.
  std::vector<std::vector<double>> stage_err;  // per stage, per ICT point (--set worst=N)
  {
    std::vector<std::pair<std::string, RowMatX3d>> meshes;
    const Eigen::Matrix4d& T = r.initial.transform;
    meshes.emplace_back("initial_alignment",
                        RowMatX3d((ctx.model.control.V * T.topLeftCorner<3, 3>().transpose()).rowwise() +
                                  T.topRightCorner<3, 1>().transpose()));
    meshes.emplace_back("local_fitting", r.local.V);
    meshes.emplace_back("global_fitting", r.control.V);
    for (size_t s = 0; s <= meshes.size(); ++s) {
      std::vector<fit::LocatedPoint> pi, pl;
      Measured::StageCorr sc;
      if (s < meshes.size()) {
        TriMesh cm = ctx.model.control;
        cm.V = meshes[s].second;
        pi = fit::locate_on_control(cm, ctx.ict_points);
        pl = fit::locate_on_control(cm, ctx.lm_points);
        sc.stage = meshes[s].first;
      } else {
        if (h.levels() == 0) break;
        pi = ict;
        pl = lm;
        sc.stage = "subdivision";
      }
      double fsum = 0;
      int fn = 0;
      for (int g = 0; g < kNumRegions; ++g) sc.region_vec[g].setZero();
      stage_err.emplace_back(pi.size(), 0.0);
      for (size_t i = 0; i < pi.size(); ++i) {
        const Eigen::Vector3d e = on_truth(pi[i].position) - truth.skin.V.row(static_cast<int>(i)).transpose();
        stage_err.back()[i] = e.norm();
        if (!ctx.covered[i]) continue;
        if (static_cast<int>(i) < kFaceEnd) {
          fsum += e.norm();
          ++fn;
        }
        const int g = ctx.region[i];
        sc.region_mean[g] += e.norm();
        sc.region_vec[g] += head_from_truth * e;
        ++sc.region_count[g];
      }
      for (int g = 0; g < kNumRegions; ++g)
        if (sc.region_count[g] > 0) {
          sc.region_mean[g] /= sc.region_count[g];
          sc.region_vec[g] /= sc.region_count[g];
        }
      sc.face_covered = fn ? fsum / fn : 0.0;
      double lsum = 0;
      for (size_t k = 0; k < pl.size(); ++k)
        lsum += (on_truth(pl[k].position) - truth.skin.V.row(ctx.lm_ict[k]).transpose()).norm();
      sc.lm68 = pl.empty() ? 0.0 : lsum / static_cast<double>(pl.size());
      m.stage_corr.push_back(sc);
    }
  }
  std::vector<double> skin, face, lmerr, skin_c, face_c;
  for (size_t i = 0; i < ict.size(); ++i) {
    const double e = (on_truth(ict[i].position) - truth.skin.V.row(static_cast<int>(i)).transpose()).norm();
    skin.push_back(e);
    if (static_cast<int>(i) < kFaceEnd) face.push_back(e);
    if (!ctx.covered[i]) continue;
    skin_c.push_back(e);
    if (static_cast<int>(i) < kFaceEnd) face_c.push_back(e);
  }
  if (g_worst > 0) {
    // The face vertices with the largest error: error after each stage and
    // the final error vector in the head frame (x left, y up, z forward).
    std::vector<int> order(std::min<size_t>(ict.size(), kFaceEnd));
    for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
    const int n = std::min<int>(g_worst, static_cast<int>(order.size()));
    std::partial_sort(order.begin(), order.begin() + n, order.end(), [&](int a, int b) { return face[a] > face[b]; });
    {
      // Normal and tangential parts of the face error (the true head's vertex normals).
      const RowMatX3d TN = vertex_normals(truth.skin);
      std::vector<double> normal_part, tangential_part;
      for (size_t i = 0; i < order.size(); ++i) {
        const Eigen::Vector3d e = on_truth(ict[i].position) - truth.skin.V.row(static_cast<int>(i)).transpose();
        const Eigen::Vector3d n = TN.row(static_cast<int>(i)).transpose();
        normal_part.push_back(std::abs(n.dot(e)));
        tangential_part.push_back((e - n.dot(e) * n).norm());
      }
      std::cout << "  face error along the true normal: " << fmt4(stats(normal_part)) << "; tangential: "
                << fmt4(stats(tangential_part)) << " (mean / median / p95 / max, mm)\n";
    }
    std::cout << "  worst face vertices (ICT index: error per stage, mm; final error vector x left / y up / z forward):\n";
    for (int k = 0; k < n; ++k) {
      const int i = order[k];
      const Eigen::Vector3d e =
          head_from_truth * (on_truth(ict[i].position) - truth.skin.V.row(i).transpose());
      std::cout << "    " << i << ":";
      for (const auto& se : stage_err) std::cout << " " << fmt(se[i]);
      std::cout << "  (" << fmt(e.x()) << ", " << fmt(e.y()) << ", " << fmt(e.z()) << ")\n";
    }
  }
  m.skin_covered = stats(skin_c);
  m.face_covered = stats(face_c);
  for (size_t k = 0; k < lm.size(); ++k)
    lmerr.push_back((on_truth(lm[k].position) - truth.skin.V.row(ctx.lm_ict[k]).transpose()).norm());
  m.skin = stats(skin);
  m.face = stats(face);
  m.lm68 = stats(lmerr);
  // Scan → surface over the true-skin points (within 2 mm of the true skin,
  // as in the peers' table), in truth units (mm).
  RowMatX3d P(cloud.size(), 3);
  for (int i = 0; i < cloud.size(); ++i) P.row(i) = on_truth(cloud.P.row(i).transpose()).transpose();
  const MeshIndex truth_index(truth_skin_mesh);
  const ClosestPoints to_truth = truth_index.closest_points(P, 2.0);
  RowMatX3d inl(to_truth.num_found, 3);
  for (int i = 0, k = 0; i < cloud.size(); ++i)
    if (to_truth.face(i) >= 0) inl.row(k++) = P.row(i);
  {
    const PointIndex scan_index(P);
    for (size_t i = 0; i < ict.size() && static_cast<int>(i) < kFaceEnd; ++i) {
      if (!ctx.covered[i]) continue;
      const Eigen::Vector3d t = truth.skin.V.row(static_cast<int>(i)).transpose();
      const double e = (on_truth(ict[i].position) - t).norm();
      if (ctx.neck_front[i]) {
        m.face_neck += e;
        ++m.face_neck_count;
      } else {
        m.face_above_neck += e;
        ++m.face_above_neck_count;
      }
      if (scan_index.nearest(t).sq_distance <= kObservedMm * kObservedMm) {
        m.face_observed += e;
        ++m.face_observed_count;
      } else {
        m.face_unobserved += e;
        ++m.face_unobserved_count;
      }
    }
    m.face_observed /= std::max(1, m.face_observed_count);
    m.face_above_neck /= std::max(1, m.face_above_neck_count);
    m.face_neck /= std::max(1, m.face_neck_count);
    m.face_unobserved /= std::max(1, m.face_unobserved_count);
  }
  if (!g_dump_dir.empty()) dump_correspondence_picture(ctx, name, truth, ict, on_truth, head_from_truth);
  TriMesh fin_mm = finest;
  for (int i = 0; i < fin_mm.num_vertices(); ++i) fin_mm.V.row(i) = on_truth(finest.V.row(i).transpose()).transpose();
  const MeshIndex fit_index(fin_mm);
  const ClosestPoints to_fit = fit_index.closest_points(inl);
  m.surface_mean_mm = to_fit.distance.size() ? to_fit.distance.mean() : 0.0;
  m.surface_max_mm = to_fit.distance.size() ? to_fit.distance.maxCoeff() : 0.0;
  m.scan_diagonal = bounding_box(P).diagonal();
  m.surface_mean_pct = 100.0 * m.surface_mean_mm / m.scan_diagonal;
  m.surface_max_pct = 100.0 * m.surface_max_mm / m.scan_diagonal;
  return m;
}

nlohmann::json measured_json(const Measured& m) {
  nlohmann::json stages = nlohmann::json::array();
  for (const auto& s : m.stages)
    stages.push_back({{"name", s.name}, {"mean", s.mean}, {"mean_percent", s.mean_percent}, {"max_percent", s.max_percent},
                      {"inlier_mean_percent", s.inlier_mean_percent}, {"inlier_max_percent", s.inlier_max_percent},
                      {"seconds", s.seconds}});
  return {{"name", m.name},
          {"failure", m.failure},
          {"seconds", m.seconds},
          {"corr_skin_mm", stats_json(m.skin)},
          {"corr_face_mm", stats_json(m.face)},
          {"landmarks68_mm", stats_json(m.lm68)},
          {"corr_skin_covered_mm", stats_json(m.skin_covered)},
          {"corr_face_covered_mm", stats_json(m.face_covered)},
          {"surface_mean_mm", m.surface_mean_mm},
          {"surface_max_mm", m.surface_max_mm},
          {"surface_mean_percent", m.surface_mean_pct},
          {"surface_max_percent", m.surface_max_pct},
          {"stages", stages},
          {"stages_monotone", m.monotone}};
}

void print_header() {
  std::cout << "| run | wall time | corr. error, skin: mean / median / p95 / max | corr. error, face: mean / median / p95 "
               "/ max | 68 landmarks: mean (max) | surface distance, mm | surface distance, % of scan diagonal | fit's "
               "final stage, % of diagonal (mean / max (without isolated points: mean / max)) | covered vertices: skin / face mean |\n"
               "|---|---|---|---|---|---|---|---|---|\n";
}

void print_row(const Measured& m) {
  if (!m.failure.empty()) {
    std::cout << "| " << m.name << " | failed: " << m.failure << " |||||||\n";
    return;
  }
  const fit::StageMetrics* last = m.stages.empty() ? nullptr : &m.stages.back();
  std::cout << "| " << m.name << " | " << fmt(m.seconds, 1) << " s | " << fmt4(m.skin) << " | " << fmt4(m.face) << " | "
            << fmt(m.lm68.mean) << " (" << fmt(m.lm68.max) << ") | " << fmt(m.surface_mean_mm, 3) << " / "
            << fmt(m.surface_max_mm) << " | " << fmt(m.surface_mean_pct, 4) << "% / " << fmt(m.surface_max_pct) << "% | "
            << (last ? fmt(last->mean_percent, 4) + "% / " + fmt(last->max_percent) + "% (" +
                           fmt(last->inlier_mean_percent, 4) + "% / " + fmt(last->inlier_max_percent) + "%)"
                     : "-")
            << (m.monotone ? "" : " (a stage got worse)") << " | " << fmt(m.skin_covered.mean) << " / "
            << fmt(m.face_covered.mean) << " |\n";
}

TriMesh skin_only(const generic::IctHead& h) { return h.skin; }

void print_stage_correspondence(const Measured& m) {
  std::cout << "covered face, finest level: observed by the scan (a scan point within " << fmt(kObservedMm, 1)
            << " mm of the true vertex) " << fmt(m.face_observed) << " mm over " << m.face_observed_count
            << " vertices, unobserved " << fmt(m.face_unobserved) << " mm over " << m.face_unobserved_count
            << "; above the neck " << fmt(m.face_above_neck) << " mm over " << m.face_above_neck_count
            << ", the neck's front (more than " << fmt(kNeckMm, 0) << " mm below the chin) " << fmt(m.face_neck)
            << " mm over " << m.face_neck_count << "\n";
  if (m.stage_corr.empty()) return;
  std::cout << "correspondence after each stage (covered vertices, mm; per region: mean error, and the mean error "
               "vector in the head frame x left / y up / z forward):\n";
  std::cout << "| stage | face | 68 lm |";
  for (int g = 0; g < kNumRegions; ++g) std::cout << " " << kRegions[g] << " |";
  std::cout << "\n|---|---|---|";
  for (int g = 0; g < kNumRegions; ++g) std::cout << "---|";
  std::cout << "\n";
  for (const auto& sc : m.stage_corr) {
    std::cout << "| " << sc.stage << " | " << fmt(sc.face_covered) << " | " << fmt(sc.lm68) << " |";
    for (int g = 0; g < kNumRegions; ++g)
      std::cout << " " << fmt(sc.region_mean[g]) << " (" << fmt(sc.region_vec[g].x(), 1) << ","
                << fmt(sc.region_vec[g].y(), 1) << "," << fmt(sc.region_vec[g].z(), 1) << ") |";
    std::cout << "\n";
  }
}

}  // namespace

/// The peers' template vertex by vertex: the ICT neutral skin as the
/// generic model (the feature boxes of the asset, which shares its frame; no
/// clipping plane, as the peers had none; the 68 landmarks at their ICT
/// vertices; no binding edges or constrained vertices, which are the
/// asset's; stiff rims around the eyes and mouth and the points seen
/// through them left out).
Context ict_template_context(const Context& ctx, const TriMesh& neutral_skin) {
  Context ict_ctx;
  ict_ctx.model.control = neutral_skin;
  if (g_peer_template.clip) ict_ctx.model.clip_planes = ctx.model.clip_planes;
  ict_ctx.model.boxes = ctx.model.boxes;
  for (auto& b : ict_ctx.model.boxes) b.landmarks.clear();  // asset vertex numbers (the default blend does not use them)
  std::vector<int> face_of(static_cast<size_t>(neutral_skin.num_vertices()), -1), corner(face_of.size(), 0);
  for (int f = 0; f < neutral_skin.num_faces(); ++f)
    for (int c = 0; c < 3; ++c)
      if (face_of[neutral_skin.F(f, c)] < 0) {
        face_of[neutral_skin.F(f, c)] = f;
        corner[neutral_skin.F(f, c)] = c;
      }
  for (int i = 0; i < neutral_skin.num_vertices(); ++i)
    ict_ctx.ict_points.push_back({"ict" + std::to_string(i), face_of[i], Eigen::Vector3d::Unit(corner[i])});
  for (size_t k = 0; k < ctx.lm_points.size(); ++k) {
    const int v = ctx.lm_ict[k];
    ict_ctx.lm_points.push_back({ctx.lm_points[k].name, face_of[v], Eigen::Vector3d::Unit(corner[v])});
    ict_ctx.model.landmarks.push_back({ctx.lm_points[k].name, face_of[v], Eigen::Vector3d::Unit(corner[v])});
  }
  ict_ctx.lm_ict = ctx.lm_ict;
  ict_ctx.covered.assign(ict_ctx.ict_points.size(), 1);
  ict_ctx.region = ctx.region;
  ict_ctx.neck_front = ctx.neck_front;
  ict_ctx.model.stiff_vertices = fit::vertices_near_openings(neutral_skin, g_peer_template.open_rings);
  if (g_peer_template.behind_rings >= 0) ict_ctx.model.opening_vertices = fit::vertices_near_openings(neutral_skin, g_peer_template.behind_rings);
  return ict_ctx;
}

/// The fit options of the ICT template (PeerTemplateSettings), control level
/// only (the peers return the template's vertices).
fit::FitOptions ict_template_options(const fit::FitOptions& fo) {
  fit::FitOptions fi = fo;
  fi.levels = 0;
  fi.global.stiff_membrane = g_peer_template.open_membrane;
  fi.global.tolerance = g_peer_template.tolerance;
  fi.affine_icp_landmark_share = g_peer_template.icp_share;
  fi.local.falloff = g_peer_template.falloff;
  fi.global.membrane = g_peer_template.membrane;
  return fi;
}

int main(int argc, char** argv) {
  std::filesystem::path ict;
  ict = headforge::core::shared_data_dir() / "ict";
  int heads = 2, first_head = 0, points = 300000;  // heads first_head .. heads − 1
  bool variants = true, realistic = true;
  std::string json_path;
  bool with_landmarks = false;
  bool no_auto = false;
  bool neutral_shape = false;
  bool ict_template_heads = false;
  scansim::Preset preset = scansim::Preset::Typical;
  fit::FitOptions fo;
  fit::FoundLandmarkOptions flo;
  detect::FaceLandmarkOptions detector_options;  // the default detector's options (--detector-*, --auto-landmark-groups)
  std::vector<std::pair<std::string, double>> scan_set;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&] { return bench::option_value(argc, argv, i); };
    if (a == "--ict") ict = next();
    else if (a == "--heads") heads = std::stoi(next());
    else if (a == "--first-head") first_head = std::stoi(next());
    else if (a == "--points") points = std::stoi(next());
    else if (a == "--no-variants") variants = false;
    else if (a == "--no-realistic") realistic = false;
    else if (a == "--json") json_path = next();
    else if (a == "--dump") g_dump_dir = next();
    else if (a == "--control-correspondence") g_control_correspondence = true;
    else if (a == "--with-landmarks") with_landmarks = true;
    else if (a == "--noisy-landmarks") g_noisy_landmarks_mm = std::stod(next());
    else if (a == "--no-auto-landmarks") no_auto = true;
    // --neutral: the random heads' placements with the ICT neutral's shape
    // (the floor of the method: the generic head asset was made from it).
    else if (a == "--neutral") neutral_shape = true;
    // --ict-template: the random heads also fitted with the ICT neutral skin
    // as the generic model and the 68 exact landmarks (the peers' template),
    // which shares the truth's vertices: how much of the error is the asset's.
    else if (a == "--ict-template") ict_template_heads = true;
    else if (a == "--preset") preset = scansim::parse_preset(next());
    else if (a == "--auto-landmarks") {
    } else if (a == "--auto-landmark-groups") {
      // --auto-landmark-groups W0,W1,W2,W3,W4: the groups' weights (jaw, brows, nose, eyes, mouth).
      std::stringstream ss(next());
      std::string item;
      for (int g = 0; g < detect::kLandmarkGroupCount && std::getline(ss, item, ','); ++g)
        detector_options.group_weights[static_cast<size_t>(g)] = std::stod(item);
    }
    // The detector's views (yaw:pitch,… degrees), lights (right:up,…),
    // view combination and offsets table (as detect_quality's --views,
    // --lights, --view-mean, --offsets).
    else if (a == "--detector-views") detector_options.views = bench::parse_views(next());
    else if (a == "--detector-lights") {
      detector_options.lights.clear();
      for (const Eigen::Vector2d& xy : bench::parse_views(next())) detector_options.lights.emplace_back(xy.x(), xy.y(), 1.0);
    } else if (a == "--detector-view-mean") detector_options.view_median = false;
    // --jaw-outline W: the detector's jaw points held along the outline
    // with weight W (fit::FoundLandmarkOptions::jaw_outline_weight).
    else if (a == "--jaw-outline") flo.jaw_outline_weight = std::stod(next());
    else if (a == "--detector-offsets") detector_options.offsets = bench::read_offsets_table(next());
    else if (a == "--scan-set") {
      // Experiments on the typical scans: --scan-set NAME=VALUE (chin, ears, hair, noise, outliers, misreg).
      const std::string kv = next();
      const size_t eq = kv.find('=');
      scan_set.emplace_back(kv.substr(0, eq), eq == std::string::npos ? 0.0 : std::stod(kv.substr(eq + 1)));
    }
    else if (a == "--set") {
      // Experiments: --set NAME=VALUE for a few fit options.
      const std::string kv = next();
      const size_t eq = kv.find('=');
      const std::string key = kv.substr(0, eq);
      const double v = eq == std::string::npos ? 0.0 : std::stod(kv.substr(eq + 1));
      if (key == "affine_icp") fo.affine_icp_iterations = static_cast<int>(v);
      else if (key == "local") fo.local_fitting = v != 0.0;
      else if (key == "stretch") fo.local.stretch_weight = v;
      else if (key == "smoothness") fo.global.smoothness = v;
      else if (key == "smoothness_initial") fo.global.smoothness_initial = v;
      else if (key == "binding") fo.global.binding = v;
      else if (key == "membrane") fo.global.membrane = v;
      else if (key == "membrane_initial") fo.global.membrane_initial = v;
      else if (key == "max_iterations") fo.global.max_iterations = static_cast<int>(v);
      else if (key == "tolerance") fo.global.tolerance = v;
      else if (key == "min_iterations") fo.global.min_iterations = static_cast<int>(v);
      else if (key == "max_points") fo.global.max_points = static_cast<int>(v);
      else if (key == "falloff") fo.local.falloff = v;
      else if (key == "local_iterations") fo.local.max_iterations = static_cast<int>(v);
      else if (key == "local_point_to_plane") fo.local.point_to_plane = v != 0.0;
      else if (key == "local_max_points") fo.local.max_points = static_cast<int>(v);
      else if (key == "blend_search") fo.local.search_blend = v != 0.0;
      else if (key == "stiff_membrane") fo.global.stiff_membrane = v;
      else if (key == "lm_uncertainty") flo.uncertainty_reference_mm = v;
      else if (key == "point_to_plane") fo.global.point_to_plane = v;
      else if (key == "mesh_to_scan") fo.global.mesh_to_scan = v;
      else if (key == "landmark_weight") fo.global.landmark_weight = v;
      else if (key == "icp_landmark_share") fo.affine_icp_landmark_share = v;
      else if (key == "found_weight") fo.found_landmark_weight = v;
      else if (key == "found_affine_share") fo.found_landmark_affine_share = v;
      // The found landmarks as anchors of global fitting's stiff start
      // (docs/fit.md, "Tried against the slide"): their factor, its decay
      // with κ, each detector group's share of it.
      else if (key == "stiff_lm_factor") fo.found_landmark_stiff_factor = v;
      else if (key == "hold") fo.global.tangential_hold = v;
      else if (key == "release") fo.global.tangential_release_steps = static_cast<int>(v);
      else if (key == "generic_shape") fo.generic_shape_share = v;
      else if (key == "stiff_decay") fo.global.stiff_decay = v;
      else if (key == "anchor_jaw") flo.anchor_groups[0] = v;
      else if (key == "anchor_brows") flo.anchor_groups[1] = v;
      else if (key == "anchor_nose") flo.anchor_groups[2] = v;
      else if (key == "anchor_eyes") flo.anchor_groups[3] = v;
      else if (key == "anchor_mouth") flo.anchor_groups[4] = v;
      else if (key == "drop_box") g_drop_box = static_cast<int>(v);
      else if (key == "levels") fo.levels = static_cast<int>(v);
      else if (key == "open_rings") g_peer_template.open_rings = static_cast<int>(v);
      else if (key == "open_membrane") g_peer_template.open_membrane = v;
      else if (key == "exact_weight") g_exact_landmark_weight = v;
      else if (key == "ict_exact_weight") g_peer_template.exact_weight = v;
      else if (key == "ict_icp_share") g_peer_template.icp_share = v;
      else if (key == "ict_tolerance") g_peer_template.tolerance = v;
      else if (key == "ict_falloff") g_peer_template.falloff = v;
      else if (key == "ict_membrane") g_peer_template.membrane = v;
      else if (key == "ict_clip") g_peer_template.clip = v != 0.0;
      else if (key == "behind_rings") g_peer_template.behind_rings = static_cast<int>(v);
      else if (key == "behind_opening") fo.global.behind_opening = v;
      else if (key == "ict_only") g_ict_only = v != 0.0;
      else if (key == "worst") g_worst = static_cast<int>(v);
      else if (key == "isolation_local") fo.isolation_local_factor = v;
      else if (key == "detail_edge_ratio") fo.detail_edge_ratio = v;
      else if (key == "detail_spike_ratio") fo.detail_spike_ratio = v;
      else if (key == "detail_max_distance") fo.detail_max_distance = v;
      else if (key == "detail_radius") fo.detail_radius_spacings = v;
      else if (key == "control_details") fo.control_details = v != 0.0;
      else {
        std::cerr << "fit_quality: unknown option " << key << "\n";
        return 1;
      }
    } else {
      std::cerr << "usage: fit_quality [--ict DIR] [--heads N] [--first-head K] [--points N] [--no-variants] [--no-realistic] [--json FILE] [--dump DIR] [--control-correspondence] [--with-landmarks] [--no-auto-landmarks] [--neutral] [--preset NAME] [--auto-landmark-groups W,W,W,W,W] [--detector-views Y:P,...] [--detector-lights R:U,...] [--detector-view-mean] [--detector-offsets FILE] [--jaw-outline W] [--noisy-landmarks SIGMA] [--set NAME=VALUE] [--scan-set NAME=VALUE]\n";
      return 1;
    }
  }
  if (!no_auto && !g_auto_source && g_noisy_landmarks_mm < 0.0) {
    // The fit's default (as `headforge fit`): the facial landmark detector.
    std::string why;
    g_auto_source = fit::default_facial_landmark_source(&why, detector_options, flo);
    if (!g_auto_source) std::cout << "fit_quality: " << why << "\n";
  }
  if (!std::filesystem::exists(ict / "generic_neutral_mesh.obj")) {
    std::cout << "fit_quality: ICT data not found in " << ict << "; skipped\n";
    return 0;
  }
  try {
    const generic::GenericHead head = generic::load_generic_head();
    Context ctx;
    ctx.model = fit::fit_model_from(head);
    ctx.face_region.assign(static_cast<size_t>(head.control.num_faces()), "other");
    for (int f = 0; f < head.control.num_faces(); ++f)
      for (const char* rn : kDumpRegions)
        if (const generic::Region* reg = head.annotations.find_region(rn)) {
          int in = 0;
          for (int c = 0; c < 3; ++c)
            in += std::find(reg->vertices.begin(), reg->vertices.end(), head.control.F(f, c)) != reg->vertices.end();
          if (in == 3) {
            ctx.face_region[static_cast<size_t>(f)] = rn;
            break;
          }
        }
    if (g_drop_box >= 0 && g_drop_box < static_cast<int>(ctx.model.boxes.size()))
      ctx.model.boxes.erase(ctx.model.boxes.begin() + g_drop_box);
    const generic::IctHead neutral = generic::load_ict_head(ict);
    ctx.ict_points = fit::ict_points(head.control, neutral);
    // The ICT points read on the fits' finest level are the ones defined on
    // that level of the generic's own hierarchy on the neutral
    // (fit::ict_points_on_level; --control-correspondence: the closest
    // points on the control mesh there too); the control-level rows (the
    // stages before the hierarchy) read the control-mesh ones. The covered
    // set below is the control-level one either way.
    const std::vector<fit::GenericPoint> level_points =
        g_control_correspondence ? std::vector<fit::GenericPoint>{}
                                 : fit::ict_points_on_level(head.control, neutral, std::max(0, fo.levels));
    const generic::LandmarkSet* set = head.annotations.find_landmark_set("multipie68");
    if (!set) throw InvalidInput("the generic head has no multipie68 landmark set");
    for (const std::string& n : set->landmarks) {
      const generic::Landmark* l = head.annotations.find_landmark(n);
      if (!l || l->ict_vertex < 0) throw InvalidInput("landmark " + n + " has no ICT vertex");
      ctx.lm_points.push_back({l->name, l->point.face, l->point.bary});
      ctx.lm_ict.push_back(l->ict_vertex);
    }
    // The floor: the correspondence points on the generic control mesh itself
    // against the ICT neutral's vertices (how well the asset's coarse
    // control mesh can represent an ICT vertex at all).
    {
      const auto on_generic = fit::locate_on_control(head.control, ctx.ict_points);
      std::vector<double> f, s;
      int nc = 0, nfc = 0;
      ctx.covered.assign(on_generic.size(), 0);
      for (size_t i = 0; i < on_generic.size(); ++i) {
        const double e = (on_generic[i].position - neutral.skin.V.row(static_cast<int>(i)).transpose()).norm();
        s.push_back(e);
        if (static_cast<int>(i) < kFaceEnd) f.push_back(e);
        ctx.covered[i] = e <= kCoveredMm;
        nc += ctx.covered[i];
        if (static_cast<int>(i) < kFaceEnd) nfc += ctx.covered[i];
      }
      std::cout << "ICT correspondence on the generic control mesh vs the ICT neutral (no fit), mm: face "
                << fmt4(stats(f)) << ", skin " << fmt4(stats(s)) << "\n";
      // Regions from the annotated landmarks' ICT vertices on the neutral.
      std::vector<std::pair<int, Eigen::Vector3d>> lm_pos;
      double brow_y = 0;
      int brows = 0;
      for (const generic::Landmark& l : head.annotations.landmarks) {
        const int g = landmark_region(l.name);
        if (g < 0 || l.ict_vertex < 0) continue;
        const Eigen::Vector3d x = neutral.skin.V.row(l.ict_vertex).transpose();
        lm_pos.emplace_back(g, x);
        if (g == 1) {
          brow_y += x.y();
          ++brows;
        }
      }
      brow_y /= std::max(1, brows);
      ctx.region.assign(on_generic.size(), kNumRegions - 1);
      for (size_t i = 0; i < on_generic.size(); ++i) {
        const Eigen::Vector3d x = neutral.skin.V.row(static_cast<int>(i)).transpose();
        double best = kRegionMm;
        for (const auto& [g, y] : lm_pos)
          if ((x - y).norm() < best) {
            best = (x - y).norm();
            ctx.region[i] = g;
          }
        if (best >= kRegionMm && static_cast<int>(i) < kFaceEnd && x.y() > brow_y) ctx.region[i] = 7;
      }
      // The ICT face vertices of the neck's front: more than kNeckMm below
      // the chin (Multi-PIE landmark 8) on the neutral.
      const double chin_y = neutral.skin.V(ctx.lm_ict[8], 1);
      ctx.neck_front.assign(on_generic.size(), 0);
      for (size_t i = 0; i < on_generic.size() && static_cast<int>(i) < kFaceEnd; ++i)
        ctx.neck_front[i] = neutral.skin.V(static_cast<int>(i), 1) < chin_y - kNeckMm;
      std::cout << "covered (within " << fmt(kCoveredMm, 1) << " mm): " << nc << " of " << s.size() << " skin, " << nfc
                << " of " << f.size() << " face vertices\n\n";
    }
    ctx.ict_level_points = level_points;
    const Context ict_ctx_heads = ict_template_heads ? ict_template_context(ctx, neutral.skin) : Context{};
    nlohmann::json out = {{"runs", nlohmann::json::array()}};
    std::vector<Measured> rows;
    for (int k = first_head; k < heads; ++k) {
      generic::RandomIctHeadOptions ro;
      ro.seed = 101 + static_cast<unsigned>(k);
      if (neutral_shape) ro.weight_sigma = 0.0;  // same draws, so the same placement
      const generic::RandomIctHead person = generic::random_ict_head(ict, ro);
      const TriMesh surface = generic::ict_scan_surface(person.head);
      scansim::ScanOptions so = scansim::preset_options(preset, points, 7 + static_cast<unsigned>(k));
      so.head_to_mesh = person.placement;
      for (const auto& [key, v] : scan_set) {
        if (key == "chin") so.chin_removal = v;
        else if (key == "ears") so.ear_removal = v;
        else if (key == "hair") so.hair_removal = v;
        else if (key == "noise") so.noise = v;
        else if (key == "outliers") so.outliers = v;
        else if (key == "misreg") so.misregistration_deg = so.misregistration = v;
        else throw InvalidInput("unknown scan option " + key);
      }
      const scansim::ScanResult scan = scansim::simulate_scan(surface, so);
      g_scan_truth = &scan;
      const TriMesh truth_skin = skin_only(person.head);
      std::ostringstream w;
      for (double x : person.weights) w << fmt(x) << " ";
      std::cout << "head " << k << ": seed " << ro.seed << ", yaw " << fmt(person.yaw_deg, 1) << " deg, position ("
                << fmt(person.placement.translation().x(), 0) << ", " << fmt(person.placement.translation().y(), 0)
                << ", " << fmt(person.placement.translation().z(), 0) << ") mm, weights " << w.str() << "\n";
      std::cout << "  scan (" << scansim::preset_name(preset) << "): " << scan.surface_points << " surface + " << scan.outlier_points
                << " outliers, " << fmt(scan.seconds, 2) << " s\n";
      std::vector<std::pair<std::string, Eigen::Affine3d>> variants_list = {{"as placed", Eigen::Affine3d::Identity()}};
      if (variants && k == 0) {
        const Eigen::Vector3d c = bounding_box(scan.cloud.P).center();
        for (int axis = 0; axis < 3; ++axis)
          for (double deg : {90.0, 180.0}) {
            const Eigen::Affine3d M = Eigen::Translation3d(c) *
                                      Eigen::AngleAxisd(deg * M_PI / 180.0, Eigen::Vector3d::Unit(axis)) *
                                      Eigen::Translation3d(-c);
            variants_list.push_back({std::string("rotated ") + fmt(deg, 0) + " about " + "XYZ"[axis], M});
          }
        variants_list.push_back({"in metres", Eigen::Affine3d(Eigen::Scaling(0.001))});
      }
      for (const auto& [vname, M] : variants_list) {
        PointCloud cloud = scan.cloud;
        cloud.scalars.clear();
        for (int i = 0; i < cloud.size(); ++i) cloud.P.row(i) = (M * cloud.P.row(i).transpose()).transpose();
        const std::string name = "head " + std::to_string(k) + ", " + vname;
        Measured m = fit_and_measure(ctx, name, cloud, M, person.head, truth_skin,
                                     person.placement.linear().transpose(), fo, false);
        std::cout << "\n" << name << ":\n" << m.stage_table << "\n";
        print_stage_correspondence(m);
        rows.push_back(m);
        out["runs"].push_back(measured_json(m));
        if (with_landmarks) {
          Measured ml = fit_and_measure(ctx, name + ", 68 exact landmarks", cloud, M, person.head, truth_skin,
                                        person.placement.linear().transpose(), fo, true);
          std::cout << "\n" << ml.name << ":\n" << ml.stage_table << "\n";
          print_stage_correspondence(ml);
          rows.push_back(ml);
          out["runs"].push_back(measured_json(ml));
        }
        if (ict_template_heads) {
          Measured mi = fit_and_measure(ict_ctx_heads, name + ", ICT template, 68 exact landmarks", cloud, M, person.head,
                                        truth_skin, person.placement.linear().transpose(), ict_template_options(fo), true,
                                        g_peer_template.exact_weight);
          std::cout << "\n" << mi.name << ":\n" << mi.stage_table << "\n";
          print_stage_correspondence(mi);
          rows.push_back(mi);
          out["runs"].push_back(measured_json(mi));
        }
      }
      g_scan_truth = nullptr;  // the scan ends with this iteration
    }
    std::cout << "\n" << scansim::preset_name(preset) << " scans, " << points << " points, no landmarks (errors in mm):\n\n";
    print_header();
    for (const Measured& m : rows) print_row(m);

    if (realistic) {
      // The peers' "Realistic scan": identity005 in mm, rotated 8° about +Y
      // then moved by (12, −30, 250) mm; 14 views, 700² depth buffers, hair
      // and neck holes, σ = 0.3 mm, 0.3% outliers.
      std::vector<double> w(6, 0.0);
      w[5] = 1.0;
      generic::IctHead id5 = generic::ict_identity_mix(ict, w);
      const Eigen::Isometry3d place =
          Eigen::Translation3d(12, -30, 250) * Eigen::AngleAxisd(8.0 * M_PI / 180.0, Eigen::Vector3d::UnitY());
      generic::place_ict_head(id5, place);
      const TriMesh surface = generic::ict_scan_surface(id5);
      scansim::ScanOptions so = scansim::preset_options(scansim::Preset::Realistic, 300000, 2);
      // Only the skin occludes (docs/scansim.md): the peers' share of eyeball points.
      for (int f = 0; f < id5.skin.num_faces(); ++f) so.occluder_faces.push_back(f);
      const scansim::ScanResult scan = scansim::simulate_scan(surface, so);
      g_scan_truth = &scan;
      const MeshIndex skin_index(id5.skin);
      const ClosestPoints d = skin_index.closest_points(scan.cloud.P, 2.0);
      double sum = 0;
      for (int i = 0; i < d.distance.size(); ++i)
        if (d.face(i) >= 0) sum += d.distance(i);
      RowMatX3d inl(d.num_found, 3);
      for (int i = 0, k = 0; i < scan.cloud.size(); ++i)
        if (d.face(i) >= 0) inl.row(k++) = scan.cloud.P.row(i);
      std::cout << "\nRealistic scan of identity005 (peers' conditions): " << d.num_found << " of "
                << scan.cloud.size() << " points within 2 mm of the true skin ("
                << fmt(100.0 * d.num_found / scan.cloud.size(), 1) << "%), mean " << fmt(sum / d.num_found, 3)
                << " mm; diagonal " << fmt(bounding_box(scan.cloud.P).diagonal(), 1) << " mm with outliers, "
                << fmt(bounding_box(inl).diagonal(), 1) << " mm inliers, " << fmt(bounding_box(id5.skin.V).diagonal(), 1)
                << " mm true skin; " << fmt(scan.seconds, 2) << " s\n";
      PointCloud cloud = scan.cloud;
      cloud.scalars.clear();
      Measured m;
      std::vector<Measured> mine;
      if (!g_ict_only || !with_landmarks) {
        m = fit_and_measure(ctx, "headforge, no landmarks", cloud, Eigen::Affine3d::Identity(), id5, id5.skin,
                            place.linear().transpose(), fo, false);
        std::cout << "\n" << m.stage_table << "\n";
        print_stage_correspondence(m);
        mine.push_back(m);
      }
      if (with_landmarks) {
        if (!g_ict_only) {
          Measured ml = fit_and_measure(ctx, "headforge, 68 exact landmarks", cloud, Eigen::Affine3d::Identity(), id5,
                                        id5.skin, place.linear().transpose(), fo, true);
          std::cout << "\n" << ml.stage_table << "\n";
          print_stage_correspondence(ml);
          mine.push_back(ml);
          out["realistic_landmarks"] = measured_json(ml);
        }
        const Context ict_ctx = ict_template_context(ctx, neutral.skin);
        const fit::FitOptions fi = ict_template_options(fo);
        Measured mi = fit_and_measure(ict_ctx, "headforge, ICT neutral skin as the generic model, 68 exact landmarks",
                                      cloud, Eigen::Affine3d::Identity(), id5, id5.skin, place.linear().transpose(), fi,
                                      true, g_peer_template.exact_weight);
        std::cout << "\n" << mi.stage_table << "\n";
        print_stage_correspondence(mi);
        mine.push_back(mi);
        out["realistic_ict_template_landmarks"] = measured_json(mi);
      }
      std::cout << "\nRealistic scan (../shared/peers/BASELINES.md form; the peers were given the 68 exact landmarks):\n\n";
      std::cout << "| peer | wall time | corr. error, skin: mean / median / p95 / max | corr. error, face: mean / "
                   "median / p95 / max | 68 landmarks: mean (max) | surface distance, mm | surface distance, % of scan "
                   "diagonal |\n|---|---|---|---|---|---|---|\n";
      std::cout << "| `nricp_amberg` (peers) | 132.1 s | 5.50 / 3.74 / 17.22 / 36.1 | 4.04 / 2.53 / 11.27 / 19.2 | "
                   "2.31 (9.49) | 0.688 / 22.27 | 0.109% / 3.53% |\n";
      std::cout << "| `nricp_sumner` (peers) | 20.3 s | 0.83 / 0.28 / 2.94 / 23.6 | 0.41 / 0.19 / 0.97 / 11.5 | "
                   "0.04 (0.09) | 0.368 / 7.09 | 0.0582% / 1.12% |\n";
      for (const Measured& x : mine)
        if (x.failure.empty())
          std::cout << "| " << x.name << " (covered vertices: skin " << fmt(x.skin_covered.mean) << ", face "
                    << fmt(x.face_covered.mean) << " mm) | " << fmt(x.seconds, 1) << " s | " << fmt4(x.skin) << " | "
                    << fmt4(x.face) << " | " << fmt(x.lm68.mean) << " (" << fmt(x.lm68.max) << ") | "
                    << fmt(x.surface_mean_mm, 3) << " / " << fmt(x.surface_max_mm) << " | "
                    << fmt(x.surface_mean_pct, 4) << "% / " << fmt(x.surface_max_pct) << "% |\n";
        else
          std::cout << "| " << x.name << " | failed: " << x.failure << " ||||||\n";
      out["realistic"] = {{"inliers", d.num_found},
                          {"points", scan.cloud.size()},
                          {"inlier_mean_mm", sum / d.num_found},
                          {"fit", g_ict_only && with_landmarks ? nlohmann::json() : measured_json(m)}};
    }
    if (!json_path.empty()) io::write_file_atomic(json_path, out.dump(2) + "\n");
  } catch (const std::exception& e) {
    std::cerr << "fit_quality: " << e.what() << "\n";
    return 3;
  }
  return 0;
}
