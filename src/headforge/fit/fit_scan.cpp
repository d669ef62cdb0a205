#include "headforge/fit/fit_scan.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <memory>
#include <sstream>

#include "headforge/align/registration.h"
#include "headforge/core/errors.h"
#include "headforge/core/geometry.h"
#include "headforge/core/mesh_index.h"
#include "headforge/core/topology.h"
#include "headforge/core/point_index.h"
#include "headforge/subdiv/surface_target.h"
#include "headforge/viz/colormap.h"
#include "headforge/viz/render.h"

namespace headforge::fit {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

/// Every stride-th row of P, at most max_points of them; `rows` (if given)
/// receives the rows taken.
RowMatX3d even_subsample(const RowMatX3d& P, int max_points, std::vector<int>* rows = nullptr) {
  const Eigen::Index n = P.rows();
  const Eigen::Index stride = std::max<Eigen::Index>(1, (n + max_points - 1) / std::max(1, max_points));
  RowMatX3d out((n + stride - 1) / stride, 3);
  if (rows) rows->resize(static_cast<size_t>(out.rows()));
  for (Eigen::Index i = 0; i < out.rows(); ++i) {
    out.row(i) = P.row(i * stride);
    if (rows) (*rows)[static_cast<size_t>(i)] = static_cast<int>(i * stride);
  }
  return out;
}

StageMetrics measure(const std::string& name, const TriMesh& mesh, const RowMatX3d& points,
                     const std::vector<char>& isolated, double diag, double seconds) {
  StageMetrics m;
  m.name = name;
  const MeshIndex index(mesh);
  const Eigen::VectorXd d = index.closest_points(points).distance;
  if (d.size() > 0) {
    m.mean = d.mean();
    m.max = d.maxCoeff();
  }
  double inlier_sum = 0.0;
  Eigen::Index inliers = 0;
  for (Eigen::Index i = 0; i < d.size(); ++i)
    if (!isolated[static_cast<size_t>(i)]) {
      m.inlier_max = std::max(m.inlier_max, d[i]);
      inlier_sum += d[i];
      ++inliers;
    }
  if (inliers > 0) m.inlier_mean = inlier_sum / static_cast<double>(inliers);
  m.mean_percent = 100.0 * m.mean / diag;
  m.inlier_mean_percent = 100.0 * m.inlier_mean / diag;
  m.max_percent = 100.0 * m.max / diag;
  m.inlier_max_percent = 100.0 * m.inlier_max / diag;
  m.seconds = seconds;
  return m;
}

// Refines the generic → scan affine map T of stage 1 by affine ICP: each
// scan point kept by the planes is matched to its closest point on the
// mapped mesh (triangle and barycentrics fixed), and the 12 unknowns of T
// minimise Σ w [ (n·(T g − p))² + α |T g − p|² ] (g the generic-frame point,
// n the mapped face normal: point-to-plane with a little point-to-point
// that keeps the tangential directions determined), robust weights as in
// global fitting. Silhouettes leave vertical squashes of 5–11% where the
// scan has holes; the points remove them before any non-rigid stage.
//
// Landmarks (generic-frame point g_l, scan target x_l, weight w_l) add
// W w_l |T g_l − x_l|² with W chosen so that all landmarks together weigh
// `landmark_share` of the total (the points the rest): they pin the face's
// features, which the closest points alone let slide along the surface.
struct AffineLandmark {
  Eigen::Vector3d generic, target;
  double weight = 1.0;
};

Eigen::Matrix4d refine_affine(const TriMesh& generic, const RowMatX3d& points, const Eigen::Matrix4d& T0,
                              double diag, int iterations, double point_share,
                              const std::vector<AffineLandmark>& landmarks = {}, double landmark_share = 0.0) {
  Eigen::Matrix4d T = T0;
  if (iterations <= 0 || points.rows() < 12) return T;
  const Topology topo = build_topology(generic);
  TriMesh mapped = generic;
  mapped.N.resize(0, 3);
  for (int iter = 0; iter < iterations; ++iter) {
    mapped.V = (generic.V * T.topLeftCorner<3, 3>().transpose()).rowwise() + T.topRightCorner<3, 1>().transpose();
    const MeshIndex index(mapped);
    const ClosestPoints cp = index.closest_points(points);
    const RowMatX3d FN = face_normals(mapped);
    std::vector<double> d(cp.distance.data(), cp.distance.data() + cp.distance.size());
    std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
    const double cutoff = std::max(0.01 * diag, 3.0 * d[d.size() / 2]);
    const double tau = 0.002 * diag;
    Eigen::Matrix<double, 12, 12> H = Eigen::Matrix<double, 12, 12>::Zero();
    Eigen::Matrix<double, 12, 1> b = Eigen::Matrix<double, 12, 1>::Zero();
    int used = 0;
    double wsum_points = 0.0;
    for (int p = 0; p < points.rows(); ++p) {
      const int f = cp.face[p];
      if (f < 0 || cp.distance[p] > cutoff) continue;
      bool on_boundary = false;
      for (int k = 0; k < 3; ++k)
        if (topo.is_boundary_edge(topo.face_edges(f, k)) && cp.bary(p, (k + 2) % 3) < 1e-9) on_boundary = true;
      if (on_boundary) continue;
      const double w = cp.distance[p] > tau ? tau / cp.distance[p] : 1.0;
      Eigen::Vector3d g = Eigen::Vector3d::Zero();
      for (int k = 0; k < 3; ++k) g += cp.bary(p, k) * generic.V.row(generic.F(f, k)).transpose();
      const Eigen::Vector3d n = FN.row(f).transpose();
      const Eigen::Vector3d x = points.row(p).transpose();
      // Unknowns: rows of the 3×3 part (9), then t (3). (T g)_i = a_i·g + t_i.
      Eigen::Matrix<double, 12, 1> J;
      for (int i = 0; i < 3; ++i) {
        J.segment<3>(3 * i) = n[i] * g;
        J[9 + i] = n[i];
      }
      H += w * J * J.transpose();
      b += w * J * n.dot(x);
      for (int i = 0; i < 3; ++i) {
        Eigen::Matrix<double, 12, 1> Ji = Eigen::Matrix<double, 12, 1>::Zero();
        Ji.segment<3>(3 * i) = g;
        Ji[9 + i] = 1.0;
        H += point_share * w * Ji * Ji.transpose();
        b += point_share * w * Ji * x[i];
      }
      ++used;
      wsum_points += w;
    }
    double lw_total = 0.0;
    for (const AffineLandmark& l : landmarks) lw_total += l.weight;
    if (landmark_share > 0.0 && landmark_share < 1.0 && lw_total > 0.0 && wsum_points > 0.0) {
      const double W = landmark_share / (1.0 - landmark_share) * wsum_points * (1.0 + point_share) / lw_total;
      for (const AffineLandmark& l : landmarks)
        for (int i = 0; i < 3; ++i) {
          Eigen::Matrix<double, 12, 1> Ji = Eigen::Matrix<double, 12, 1>::Zero();
          Ji.segment<3>(3 * i) = l.generic;
          Ji[9 + i] = 1.0;
          H += W * l.weight * Ji * Ji.transpose();
          b += W * l.weight * Ji * l.target[i];
        }
    }
    if (used < 12) break;
    const Eigen::Matrix<double, 12, 1> u = H.ldlt().solve(b);
    if (!u.allFinite()) break;
    Eigen::Matrix4d Tn = Eigen::Matrix4d::Identity();
    for (int i = 0; i < 3; ++i) {
      Tn.block<1, 3>(i, 0) = u.segment<3>(3 * i).transpose();
      Tn(i, 3) = u[9 + i];
    }
    if (Tn.topLeftCorner<3, 3>().determinant() <= 0.0) break;
    const double change = (Tn - T).topLeftCorner<3, 4>().norm();
    T = Tn;
    if (change < 1e-6 * std::max(1.0, T.norm())) break;
  }
  return T;
}

}  // namespace

std::vector<char> isolated_points(const RowMatX3d& points, const PointIndex& index, const std::vector<int>& measured,
                                  int neighbours, double factor, double local_factor, double local_floor) {
  std::vector<char> isolated(measured.size(), 0);
  if (neighbours <= 0 || points.rows() <= neighbours || measured.empty()) return isolated;
  // Mean distance of each query to its neighbours (the nearest hit, the
  // point itself, left out).
  auto spacing_of = [&](const std::vector<int>& rows, KnnResult& knn) {
    RowMatX3d Q(static_cast<Eigen::Index>(rows.size()), 3);
    for (size_t i = 0; i < rows.size(); ++i) Q.row(static_cast<Eigen::Index>(i)) = points.row(rows[i]);
    knn = index.knn(Q, neighbours + 1);
    std::vector<double> sp(rows.size(), 0.0);
    for (Eigen::Index i = 0; i < knn.sq_distances.rows(); ++i) {
      double sum = 0.0;
      for (Eigen::Index j = 1; j < knn.sq_distances.cols(); ++j) sum += std::sqrt(knn.sq_distances(i, j));
      sp[static_cast<size_t>(i)] = sum / static_cast<double>(knn.sq_distances.cols() - 1);
    }
    return sp;
  };
  KnnResult knn;
  const std::vector<double> spacing = spacing_of(measured, knn);
  std::vector<double> sorted = spacing;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  const double median = sorted[sorted.size() / 2];
  // The local test only for the points above the floor: their neighbours'
  // own spacing.
  std::vector<size_t> candidates;
  std::vector<int> around;
  for (size_t i = 0; i < measured.size(); ++i) {
    isolated[i] = spacing[i] > factor * median;
    if (isolated[i] || !(local_factor > 0.0) || !(spacing[i] > local_floor * median)) continue;
    candidates.push_back(i);
    for (Eigen::Index j = 1; j < knn.indices.cols(); ++j) around.push_back(knn.indices(static_cast<Eigen::Index>(i), j));
  }
  if (candidates.empty()) return isolated;
  KnnResult knn_around;
  const std::vector<double> around_spacing = spacing_of(around, knn_around);
  const size_t per = static_cast<size_t>(knn.indices.cols() - 1);
  std::vector<double> local(per);
  for (size_t c = 0; c < candidates.size(); ++c) {
    std::copy(around_spacing.begin() + static_cast<std::ptrdiff_t>(c * per),
              around_spacing.begin() + static_cast<std::ptrdiff_t>((c + 1) * per), local.begin());
    std::nth_element(local.begin(), local.begin() + local.size() / 2, local.end());
    isolated[candidates[c]] = spacing[candidates[c]] > local_factor * local[local.size() / 2];
  }
  return isolated;
}

FitResult fit_scan(const FitModel& model, const PointCloud& scan, const FitOptions& options) {
  const auto t_start = Clock::now();
  FitResult result;
  result.points = scan.size();
  if (model.control.num_faces() == 0) throw InvalidInput("the generic model has no faces");
  if (scan.size() == 0) throw InvalidInput("the scan has no points");
  if (!(options.generic_shape_share >= 0.0 && options.generic_shape_share <= 1.0))
    throw InvalidInput("the generic shape's share must lie in [0, 1]");
  if (!scan.P.allFinite()) throw InvalidInput("the scan has non-finite point coordinates");
  result.diagonal = bounding_box(scan.P).diagonal();
  const double diag = result.diagonal;
  if (!(diag > 0.0)) throw InvalidInput("the scan's points all coincide");

  // ---- stage 1 ----
  auto t = Clock::now();
  SilhouetteAlignOptions o1 = options.initial;
  o1.clip_planes = model.clip_planes;
  if (!o1.reporter) o1.reporter = options.reporter;
  if (options.scan_faces.rows() > 0 &&
      (options.scan_faces.minCoeff() < 0 || options.scan_faces.maxCoeff() >= scan.size()))
    throw InvalidInput("the scan's triangles refer to points that do not exist");
  // Landmarks (given, or found on the scan after stage 1): matched by name
  // to the model's.
  std::vector<SurfaceTarget> landmark_targets;
  RowMatX3d lm_generic(0, 3), lm_scan(0, 3);
  auto match_landmarks = [&](const std::vector<std::pair<std::string, Eigen::Vector3d>>& given,
                             const std::vector<double>& weights, const std::vector<double>& anchors = {},
                             const std::vector<Eigen::Vector3d>& directions = {}) {
    if (!weights.empty() && weights.size() != given.size())
      throw InvalidInput("the landmark weights do not match the landmarks in number");
    if (!anchors.empty() && anchors.size() != given.size())
      throw InvalidInput("the landmark anchors do not match the landmarks in number");
    if (!directions.empty() && directions.size() != given.size())
      throw InvalidInput("the landmark directions do not match the landmarks in number");
    for (size_t li = 0; li < given.size(); ++li) {
      const auto& [name, target] = given[li];
      const double lw = weights.empty() ? 1.0 : weights[li];
      if (!(lw >= 0.0) || !std::isfinite(lw)) throw InvalidInput("landmark '" + name + "' has a negative weight");
      if (lw == 0.0) continue;
      const auto it = std::find_if(model.landmarks.begin(), model.landmarks.end(),
                                   [&](const ModelLandmark& l) { return l.name == name; });
      if (it == model.landmarks.end()) {
        result.warnings.push_back("landmark '" + name + "' is not a landmark of the generic model: ignored");
        continue;
      }
      if (it->face < 0 || it->face >= model.control.num_faces() || !target.allFinite())
        throw InvalidInput("landmark '" + name + "' has a face out of range or a non-finite target");
      const Eigen::Vector3d along = directions.empty() ? Eigen::Vector3d::Zero() : directions[li];
      if (!along.allFinite()) throw InvalidInput("landmark '" + name + "' has a non-finite direction");
      landmark_targets.push_back({it->face, it->bary, target, lw, anchors.empty() ? 1.0 : anchors[li], along});
      Eigen::Vector3d g = Eigen::Vector3d::Zero();
      for (int k = 0; k < 3; ++k) g += it->bary[k] * model.control.V.row(model.control.F(it->face, k)).transpose();
      lm_generic.conservativeResize(lm_generic.rows() + 1, 3);
      lm_scan.conservativeResize(lm_scan.rows() + 1, 3);
      lm_generic.row(lm_generic.rows() - 1) = g.transpose();
      lm_scan.row(lm_scan.rows() - 1) = target.transpose();
    }
  };
  match_landmarks(options.landmarks, options.landmark_weights);
  const bool user_landmarks = !landmark_targets.empty();
  if (landmark_targets.size() >= 4) {
    // Stage 1 from the landmarks: the similarity through them.
    align::RegistrationOptions ro;
    ro.model = align::TransformModel::Similarity;
    const align::RegistrationResult reg = align::register_landmarks(lm_generic, lm_scan, ro);
    result.initial = SilhouetteAlignResult{};
    result.initial.transform = reg.transform;
    result.initial.rotation = reg.linear / reg.scale;
    result.initial.orientation = result.initial.rotation;
    result.initial.scale = Eigen::Vector3d::Constant(reg.scale);
    result.initial.translation = reg.translation;
    for (const ClipPlane& p : model.clip_planes) result.initial.final_scan_planes.push_back(transform_plane(p, reg.transform));
    for (const ClipPlane& p : options.initial.scan_clip_planes) result.initial.final_scan_planes.push_back(p);
  } else {
    result.initial = align_silhouettes(model.control, scan, o1);
  }
  if (!user_landmarks && options.max_silhouette_mismatch > 0.0 &&
      result.initial.xor_score > options.max_silhouette_mismatch) {
    std::ostringstream e;
    e << "the scan does not look like a head: its silhouettes differ from the generic head's by "
      << 100.0 * result.initial.xor_score << "% after the initial alignment (at most "
      << 100.0 * options.max_silhouette_mismatch << "% accepted)";
    throw InvalidInput(e.str());
  }
  auto affine_icp = [&]() {
    if (options.affine_icp_iterations <= 0) return;
    // Points kept by the planes of the current alignment, subsampled.
    std::vector<int> idx;
    for (int i = 0; i < scan.size(); ++i)
      if (kept_by_planes(result.initial.final_scan_planes, scan.P.row(i).transpose())) idx.push_back(i);
    const size_t stride = std::max<size_t>(1, idx.size() / 20000);
    RowMatX3d sub((idx.size() + stride - 1) / stride, 3);
    for (Eigen::Index i = 0; i < sub.rows(); ++i) sub.row(i) = scan.P.row(idx[static_cast<size_t>(i) * stride]);
    std::vector<AffineLandmark> alm;
    for (size_t i = 0; i < landmark_targets.size(); ++i)
      if (landmark_targets[i].along.squaredNorm() == 0.0)
        alm.push_back({lm_generic.row(static_cast<Eigen::Index>(i)).transpose(), landmark_targets[i].target,
                     landmark_targets[i].weight});
    result.initial.transform =
        refine_affine(model.control, sub, result.initial.transform, diag, options.affine_icp_iterations,
                      options.affine_icp_point_share, alm,
                      user_landmarks ? options.affine_icp_landmark_share : options.found_landmark_affine_share);
    result.initial.final_scan_planes.clear();
    for (const ClipPlane& p : model.clip_planes) result.initial.final_scan_planes.push_back(transform_plane(p, result.initial.transform));
    for (const ClipPlane& p : options.initial.scan_clip_planes) result.initial.final_scan_planes.push_back(p);
  };
  affine_icp();
  // Landmarks found on the scan (no landmarks given): the map then moves
  // again, now with them.
  if (!user_landmarks && options.landmark_source) {
    const auto t_detect = Clock::now();
    const FoundLandmarks found = options.landmark_source(scan, result.initial.transform, model);
    for (const std::string& w : found.warnings) result.warnings.push_back(w);
    std::vector<double> weights = found.weights;
    if (weights.empty()) weights.assign(found.landmarks.size(), 1.0);
    for (double& w : weights) w *= options.found_landmark_weight;
    match_landmarks(found.landmarks, weights, found.anchors, found.directions);
    result.found_landmarks = static_cast<int>(landmark_targets.size());
    if (!landmark_targets.empty() && options.found_landmark_affine_share > 0.0) affine_icp();
    result.landmark_seconds = seconds_since(t_detect);
  }
  TriMesh current = model.control;
  current.N.resize(0, 3);
  current.V = (model.control.V * result.initial.transform.topLeftCorner<3, 3>().transpose()).rowwise() +
              result.initial.transform.topRightCorner<3, 1>().transpose();
  const double s1 = seconds_since(t);
  const RowMatX3d placed = current.V;  // the generic's shape under the stage-1 map
  // Points the table is measured on: those the planes keep.
  RowMatX3d kept;
  std::vector<int> kept_rows;  // scan index of each kept point
  {
    kept_rows.reserve(static_cast<size_t>(scan.size()));
    for (int i = 0; i < scan.size(); ++i)
      if (kept_by_planes(result.initial.final_scan_planes, scan.P.row(i).transpose())) kept_rows.push_back(i);
    if (kept_rows.empty()) throw ProcessingError("the clipping planes placed by the initial alignment keep no scan point");
    kept.resize(static_cast<int>(kept_rows.size()), 3);
    for (size_t i = 0; i < kept_rows.size(); ++i) kept.row(static_cast<int>(i)) = scan.P.row(kept_rows[i]);
  }
  std::vector<int> metric_rows;  // row in kept of each measured point
  const RowMatX3d metric = even_subsample(kept, options.metric_points, &metric_rows);
  result.metric_points = static_cast<int>(metric.rows());
  for (int r : metric_rows) result.metric_indices.push_back(kept_rows[static_cast<size_t>(r)]);
  const PointIndex kept_index(kept);
  const std::vector<char> isolated = isolated_points(kept, kept_index, metric_rows, options.isolation_neighbours,
                                                    options.isolation_factor, options.isolation_local_factor,
                                                    options.isolation_local_floor);
  for (char c : isolated) result.isolated_points += c;
  result.metric_isolated = isolated;
  result.stages.push_back(measure("initial_alignment", current, metric, isolated, diag, s1));

  // ---- stage 2 ----
  t = Clock::now();
  if (options.local_fitting && !model.boxes.empty()) {
    LocalAlignOptions o2 = options.local;
    o2.boxes = model.boxes;
    o2.generic_to_scan = result.initial.transform;
    o2.measured_points = metric;
    if (!o2.reporter) o2.reporter = options.reporter;
    result.local = align_features(model.control.V, current, scan, o2);
    current.V = result.local.V;
  } else {
    result.local.V = current.V;
    if (model.boxes.empty()) result.warnings.push_back("the generic model has no feature boxes: local fitting skipped");
  }
  result.stages.push_back(measure("local_fitting", current, metric, isolated, diag, seconds_since(t)));

  // ---- stage 3 ----
  t = Clock::now();
  GlobalFitOptions o3 = options.global;
  o3.binding_edges = model.binding_edges;
  o3.constrained_vertices = model.constrained_vertices;
  o3.stiff_vertices = model.stiff_vertices;
  if (!user_landmarks) o3.stiff_landmark_factor = options.found_landmark_stiff_factor;
  o3.opening_vertices = model.opening_vertices;
  o3.scan_clip_planes = result.initial.final_scan_planes;
  o3.landmarks = landmark_targets;
  if (options.generic_shape_share > 0.0)
    o3.reference_shape = options.generic_shape_share * placed + (1.0 - options.generic_shape_share) * current.V;
  if (!o3.reporter) o3.reporter = options.reporter;
  result.global = fit_global(current, scan, o3);
  current.V = result.global.V;
  result.control = current;
  result.stages.push_back(measure("global_fitting", current, metric, isolated, diag, seconds_since(t)));

  // ---- stage 4: the displaced hierarchy ----
  if (options.levels > 0) {
    t = Clock::now();
    std::unique_ptr<subdiv::DetailTarget> target;
    // A mesh scan's details come from its own triangles, without those the
    // clipping planes cut away (the bust below the neck, which global
    // fitting leaves out too): the normal lines of the neck's open edge
    // would otherwise reach it and fold the edge out onto it. When the
    // planes keep no whole triangle, the kept points serve as for a cloud.
    std::vector<int> kept_faces;
    if (options.scan_faces.rows() > 0) {
      std::vector<char> kept_point(static_cast<size_t>(scan.size()), 0);
      for (int r : kept_rows) kept_point[static_cast<size_t>(r)] = 1;
      for (Eigen::Index f = 0; f < options.scan_faces.rows(); ++f)
        if (kept_point[options.scan_faces(f, 0)] && kept_point[options.scan_faces(f, 1)] &&
            kept_point[options.scan_faces(f, 2)])
          kept_faces.push_back(static_cast<int>(f));
      if (kept_faces.empty())
        result.warnings.push_back("the clipping planes keep no whole triangle of the scan: details from its points");
    }
    if (!kept_faces.empty()) {
      TriMesh surface;
      surface.V = scan.P;
      surface.F.resize(static_cast<Eigen::Index>(kept_faces.size()), 3);
      for (size_t i = 0; i < kept_faces.size(); ++i)
        surface.F.row(static_cast<Eigen::Index>(i)) = options.scan_faces.row(kept_faces[i]);
      subdiv::SurfaceTarget::Options so;
      so.max_distance = options.detail_max_distance * diag;
      target = std::make_unique<subdiv::SurfaceTarget>(surface, so);
    } else {
      PointCloud target_cloud;
      target_cloud.P = kept;
      // Median spacing of the scan points (from a few thousand of them).
      const RowMatX3d probes = even_subsample(kept, 4000);
      const KnnResult knn = kept_index.knn(probes, 2);
      std::vector<double> spacing;
      for (Eigen::Index i = 0; i < knn.sq_distances.rows(); ++i)
        if (knn.sq_distances.cols() > 1) spacing.push_back(std::sqrt(knn.sq_distances(i, 1)));
      double median = diag * 1e-3;
      if (!spacing.empty()) {
        std::nth_element(spacing.begin(), spacing.begin() + spacing.size() / 2, spacing.end());
        median = std::max(spacing[spacing.size() / 2], 1e-9 * diag);
      }
      subdiv::PointCloudTarget::Options to;
      to.max_distance = options.detail_max_distance * diag;
      to.radius = options.detail_radius_spacings * median;
      target = std::make_unique<subdiv::PointCloudTarget>(target_cloud, to);
    }
    subdiv::HierarchyOptions ho;
    ho.levels = options.levels;
    // Control vertices are displaced onto the data too (seed 000 §5):
    // otherwise they stay at the global fit's residual distance while every
    // newer vertex lands on the surface, and the finest level shows a pit or
    // bump at each of them.
    ho.level0_details = options.control_details.value_or(!kept_faces.empty());
    ho.reporter = options.reporter;
    ho.max_detail_edge_ratio = options.detail_edge_ratio;
    ho.detail_spike_ratio = options.detail_spike_ratio;
    ho.unfold_rounds = options.detail_unfold_rounds;
    result.hierarchy = subdiv::build_hierarchy(current, *target, ho);
    // The build already holds the finest level: no second evaluation of the hierarchy.
    TriMesh finest;
    finest.V = result.hierarchy.levels.back();
    finest.F = result.hierarchy.faces;
    result.stages.push_back(measure("subdivision", finest, metric, isolated, diag, seconds_since(t)));
  }

  // ---- landmarks ----
  for (const ModelLandmark& l : model.landmarks) {
    if (l.face < 0 || l.face >= current.num_faces()) throw InvalidInput("landmark '" + l.name + "' names a face out of range");
    const Eigen::Vector3d p = l.bary[0] * current.V.row(current.F(l.face, 0)).transpose() +
                              l.bary[1] * current.V.row(current.F(l.face, 1)).transpose() +
                              l.bary[2] * current.V.row(current.F(l.face, 2)).transpose();
    result.landmarks.emplace_back(l.name, p);
  }
  for (const std::string& w : result.initial.warnings) result.warnings.push_back(w);
  // Each stage should be no worse than the one before (mean distance).
  for (size_t i = 1; i < result.stages.size(); ++i)
    if (result.stages[i].mean > 1.05 * result.stages[i - 1].mean)
      result.warnings.push_back("stage " + result.stages[i].name + " increased the mean distance");
  result.seconds = seconds_since(t_start);
  return result;
}

std::string format_stage_table(const FitResult& r) {
  std::ostringstream out;
  out << std::left << std::setw(20) << "stage" << std::right << std::setw(12) << "mean" << std::setw(12) << "max"
      << std::setw(10) << "mean %" << std::setw(10) << "max %" << std::setw(12) << "inl. mean %" << std::setw(12)
      << "inl. max %" << std::setw(10) << "time s" << "\n";
  for (const StageMetrics& s : r.stages) {
    out << std::left << std::setw(20) << s.name << std::right << std::setprecision(4) << std::setw(12) << s.mean
        << std::setw(12) << s.max << std::fixed << std::setprecision(3) << std::setw(10) << s.mean_percent
        << std::setw(10) << s.max_percent << std::setw(12) << s.inlier_mean_percent << std::setw(12)
        << s.inlier_max_percent << std::setprecision(2)
        << std::setw(10) << s.seconds << "\n";
    out.unsetf(std::ios::fixed);
  }
  out << "(inl.: over the " << r.metric_points - r.isolated_points << " of " << r.metric_points
      << " points that are not isolated)\n";
  return out.str();
}

viz::Image fit_preview(const TriMesh& surface, const PointCloud& scan, const FitResult& r) {
  const Eigen::Vector3d up = r.initial.rotation * Eigen::Vector3d::UnitY();
  const Eigen::Vector3d face = r.initial.rotation * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d left = r.initial.rotation * Eigen::Vector3d::UnitX();
  const Aabb box = bounding_box(surface.V);
  const int size = 360;
  auto render_surface = [&](const Eigen::Vector3d& forward) {
    viz::Renderer rr(viz::fit_camera(box, forward, up, size, size));
    rr.draw_mesh(surface);
    return rr.image();
  };
  auto render_points = [&](const Eigen::Vector3d& forward, const RowMatX3d* colors) {
    viz::Renderer rr(viz::fit_camera(box, forward, up, size, size));
    rr.draw_points(scan.P, viz::kGray, 0.8, -1, colors);
    return rr.image();
  };
  // Distances of (a subsample of) the scan points to the fitted surface.
  const int stride = std::max(1, scan.size() / 60000);
  PointCloud sub;
  sub.P.resize((scan.size() + stride - 1) / stride, 3);
  for (int i = 0; i < sub.P.rows(); ++i) sub.P.row(i) = scan.P.row(i * stride);
  const MeshIndex index(surface);
  const ClosestPoints cp = index.closest_points(sub.P);
  // Points the clipping planes cut away (the bust below the neck) are not
  // fitted and not measured: grey, and left out of the colour scale.
  std::vector<char> kept(static_cast<size_t>(sub.P.rows()));
  std::vector<double> sorted;
  for (int i = 0; i < sub.P.rows(); ++i) {
    kept[static_cast<size_t>(i)] = kept_by_planes(r.initial.final_scan_planes, sub.P.row(i).transpose());
    if (kept[static_cast<size_t>(i)]) sorted.push_back(cp.distance[i]);
  }
  std::sort(sorted.begin(), sorted.end());
  const double top = std::max(sorted.empty() ? 0.0 : sorted[static_cast<size_t>(0.95 * (sorted.size() - 1))], 1e-12);
  RowMatX3d colors(sub.P.rows(), 3);
  for (int i = 0; i < sub.P.rows(); ++i) {
    const viz::Rgb c = kept[static_cast<size_t>(i)] ? viz::map_color(cp.distance[i] / top) : viz::Rgb{200, 200, 200};
    colors.row(i) << c.r / 255.0, c.g / 255.0, c.b / 255.0;
  }
  auto render_heat = [&](const Eigen::Vector3d& forward) {
    viz::Renderer rr(viz::fit_camera(box, forward, up, size, size));
    rr.draw_points(sub.P, viz::kGray, 1.2, -1, &colors);
    return rr.image();
  };
  const viz::Image row1 = viz::hstack({viz::with_caption(render_surface(-face), "fit, front"),
                                       viz::with_caption(render_surface(-left), "fit, side"),
                                       viz::with_caption(render_points(-face, nullptr), "scan, front"),
                                       viz::with_caption(render_points(-left, nullptr), "scan, side")});
  const viz::Image row2 =
      viz::hstack({viz::with_caption(render_heat(-face), "distance to fit, front"),
                   viz::with_caption(render_heat(-left), "side; grey: clipped"),
                   viz::colorbar(0.0, top, "distance (scan units, 95th percentile of the fitted points at top)",
                                 viz::Colormap::Viridis, size)});
  return viz::vstack({row1, row2});
}

}  // namespace headforge::fit
