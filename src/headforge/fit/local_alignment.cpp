#include "headforge/fit/local_alignment.h"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <unordered_map>

#include "headforge/core/errors.h"
#include "headforge/core/geometry.h"
#include "headforge/core/mesh_index.h"
#include "headforge/core/topology.h"

namespace headforge::fit {

namespace {

using Clock = std::chrono::steady_clock;
using Vec12 = Eigen::Matrix<double, 12, 1>;
using Mat12 = Eigen::Matrix<double, 12, 12>;

bool inside(const FeatureBox& b, const Eigen::Vector3d& x) { return b.contains(x); }

Eigen::Vector3d apply(const Eigen::Matrix4d& T, const Eigen::Vector3d& x) {
  return T.topLeftCorner<3, 3>() * x + T.topRightCorner<3, 1>();
}

// The affine map c + M (x − c) + t as a 4×4 matrix.
Eigen::Matrix4d box_map(const Eigen::Matrix3d& M, const Eigen::Vector3d& t, const Eigen::Vector3d& c) {
  Eigen::Matrix4d A = Eigen::Matrix4d::Identity();
  A.topLeftCorner<3, 3>() = M;
  A.topRightCorner<3, 1>() = c + t - M * c;
  return A;
}

struct BoxFit {
  Eigen::Matrix4d map = Eigen::Matrix4d::Identity();
  FeatureBoxResult report;
};

BoxFit fit_box(const FeatureBox& box, const RowMatX3d& generic_V, const TriMesh& mesh, const RowMatX3d& scan_generic,
               const RowMatX3d& scan_P, double diag, const LocalAlignOptions& o) {
  BoxFit out;
  out.report.name = box.name;
  // The mesh part inside the box, with local indices.
  std::vector<int> local(mesh.num_vertices(), -1), verts;
  for (int v = 0; v < mesh.num_vertices(); ++v)
    if (inside(box, generic_V.row(v).transpose())) {
      local[v] = static_cast<int>(verts.size());
      verts.push_back(v);
    }
  std::vector<Eigen::Vector3i> faces;
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const int a = local[mesh.F(f, 0)], b = local[mesh.F(f, 1)], c = local[mesh.F(f, 2)];
    if (a >= 0 && b >= 0 && c >= 0) faces.emplace_back(a, b, c);
  }
  std::vector<int> pts;
  for (int p = 0; p < scan_generic.rows(); ++p)
    if (inside(box, scan_generic.row(p).transpose())) pts.push_back(p);
  if (o.max_points > 0 && static_cast<int>(pts.size()) > o.max_points) {
    const size_t stride = (pts.size() + static_cast<size_t>(o.max_points) - 1) / static_cast<size_t>(o.max_points);
    size_t k = 0;
    for (size_t i = 0; i < pts.size(); i += stride) pts[k++] = pts[i];
    pts.resize(k);
  }
  out.report.vertices = static_cast<int>(verts.size());
  out.report.points = static_cast<int>(pts.size());
  if (faces.empty() || static_cast<int>(pts.size()) < o.min_points) {
    out.report.skipped = true;
    return out;
  }
  RowMatX3d X(static_cast<int>(verts.size()), 3);
  for (size_t i = 0; i < verts.size(); ++i) X.row(static_cast<int>(i)) = mesh.V.row(verts[i]);
  RowMatX3i F(static_cast<int>(faces.size()), 3);
  for (size_t f = 0; f < faces.size(); ++f) F.row(static_cast<int>(f)) = faces[f].transpose();
  RowMatX3d P(static_cast<int>(pts.size()), 3);
  for (size_t i = 0; i < pts.size(); ++i) P.row(static_cast<int>(i)) = scan_P.row(pts[i]);
  const Topology topo = build_topology(F, static_cast<int>(X.rows()));
  // Edges and rest lengths.
  std::vector<Eigen::Vector3d> edge_vec;
  std::vector<double> rest;
  for (const auto& e : topo.edges) {
    const Eigen::Vector3d d = X.row(e[1]) - X.row(e[0]);
    if (d.norm() > 0.0) {
      edge_vec.push_back(d);
      rest.push_back(d.norm());
    }
  }
  const Eigen::Vector3d c = X.colwise().mean().transpose();
  const double part_diag = bounding_box(X).diagonal();
  const double stretch_scale =
      edge_vec.empty() ? 0.0 : o.stretch_weight * part_diag * part_diag / static_cast<double>(edge_vec.size());
  Eigen::Matrix3d M = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  const double tau = o.huber_scale * diag;
  MeshIndex::Options mio;
  mio.dynamic = true;
  MeshIndex index(X, F, mio);
  const int np = static_cast<int>(P.rows());
  RowMatX3d Q(np, 3);
  RowMatX3d Nq = RowMatX3d::Zero(np, 3);
  Eigen::VectorXd w(np);
  auto weighted_rms = [&](const Eigen::Matrix3d& Mm, const Eigen::Vector3d& tt) {
    double s = 0.0, ws = 0.0;
    for (int p = 0; p < np; ++p) {
      if (w[p] <= 0.0) continue;
      const Eigen::Vector3d r = c + Mm * (Q.row(p).transpose() - c) + tt - P.row(p).transpose();
      s += w[p] * r.squaredNorm();
      ws += w[p];
    }
    return ws > 0.0 ? std::sqrt(s / ws) : 0.0;
  };
  for (int iter = 0; iter < o.max_iterations; ++iter) {
    RowMatX3d Xt = (X.rowwise() - c.transpose()) * M.transpose();
    Xt.rowwise() += (c + t).transpose();
    index.update_positions(Xt);
    const ClosestPoints cp = index.closest_points(P);
    TriMesh part;
    part.V = Xt;
    part.F = F;
    const RowMatX3d FN = o.point_to_plane ? face_normals(part) : RowMatX3d();
    std::vector<double> d(cp.distance.data(), cp.distance.data() + np);
    std::nth_element(d.begin(), d.begin() + np / 2, d.end());
    const double cutoff = std::max(o.outlier_min * diag, o.outlier_factor * d[np / 2]);
    int used = 0;
    for (int p = 0; p < np; ++p) {
      const int f = cp.face[p];
      double wp = 0.0;
      if (f >= 0 && cp.distance[p] <= cutoff) {
        wp = cp.distance[p] > tau ? tau / cp.distance[p] : 1.0;
        for (int k = 0; k < 3; ++k)
          if (topo.is_boundary_edge(topo.face_edges(f, k)) && cp.bary(p, (k + 2) % 3) < 1e-9) wp = 0.0;
        Q.row(p) = cp.bary(p, 0) * X.row(F(f, 0)) + cp.bary(p, 1) * X.row(F(f, 1)) + cp.bary(p, 2) * X.row(F(f, 2));
        if (o.point_to_plane) Nq.row(p) = FN.row(f);
      }
      w[p] = wp;
      used += wp > 0.0;
    }
    if (used < o.min_points) break;
    if (iter == 0) out.report.rms_before = weighted_rms(M, t);
    const double wsum = w.sum();
    Vec12 change = Vec12::Zero();
    for (int gn = 0; gn < o.gauss_newton_steps; ++gn) {
      // Unknowns θ = (M row-major, t).
      Mat12 H = Mat12::Zero();
      Vec12 g = Vec12::Zero();
      for (int p = 0; p < np; ++p) {
        if (w[p] <= 0.0) continue;
        const Eigen::Vector3d q = Q.row(p).transpose() - c;
        const Eigen::Vector3d r = c + M * q + t - P.row(p).transpose();
        const double ww = w[p] / wsum;
        // J row i: ∂r_i/∂M(i,j) = q_j, ∂r_i/∂t_i = 1.
        const double wp = o.point_to_plane ? o.point_share * ww : ww;
        for (int i = 0; i < 3; ++i) {
          Eigen::Matrix<double, 12, 1> J = Eigen::Matrix<double, 12, 1>::Zero();
          J.segment<3>(3 * i) = q;
          J[9 + i] = 1.0;
          H.noalias() += wp * J * J.transpose();
          g.noalias() += wp * r[i] * J;
        }
        if (o.point_to_plane) {
          // Along the projection's face normal n: n·r, J = Σ_i n_i J_i.
          const Eigen::Vector3d n = Nq.row(p).transpose();
          Vec12 J;
          for (int i = 0; i < 3; ++i) {
            J.segment<3>(3 * i) = n[i] * q;
            J[9 + i] = n[i];
          }
          H.noalias() += ww * J * J.transpose();
          g.noalias() += ww * n.dot(r) * J;
        }
      }
      for (size_t e = 0; e < edge_vec.size(); ++e) {
        const Eigen::Vector3d me = M * edge_vec[e];
        const double len = me.norm();
        if (len <= 0.0) continue;
        const double s = (len - rest[e]) / rest[e];
        Vec12 J = Vec12::Zero();
        for (int i = 0; i < 3; ++i) J.segment<3>(3 * i) = (me[i] / (len * rest[e])) * edge_vec[e];
        H.noalias() += stretch_scale * J * J.transpose();
        g.noalias() += stretch_scale * s * J;
      }
      H.diagonal().array() += 1e-12 * H.diagonal().maxCoeff() + 1e-300;
      const Vec12 step = -H.ldlt().solve(g);
      if (!step.allFinite()) break;
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) M(i, j) += step[3 * i + j];
      t += step.tail<3>();
      change += step;
    }
    out.report.iterations = iter + 1;
    const double rel = change.head<9>().norm() + change.tail<3>().norm() / std::max(part_diag, 1e-300);
    if (rel < o.tolerance) break;
  }
  if (!(M.determinant() > 0.0) || !M.allFinite() || !t.allFinite()) {
    // A fold or breakdown: keep the part where stage 1 put it.
    out.report.skipped = true;
    return out;
  }
  out.report.rms_after = weighted_rms(M, t);
  out.map = box_map(M, t, c);
  out.report.transform = out.map;
  return out;
}

}  // namespace

bool FeatureBox::contains(const Eigen::Vector3d& x) const {
  const Eigen::Vector3d t = axes.transpose() * (x - center);
  return (t.cwiseAbs().array() <= half_extent.array()).all();
}

Eigen::Vector3d FeatureBox::clamp(const Eigen::Vector3d& x) const {
  const Eigen::Vector3d t = (axes.transpose() * (x - center)).cwiseMax(-half_extent).cwiseMin(half_extent);
  return center + axes * t;
}

LocalAlignResult align_features(const RowMatX3d& generic_V, const TriMesh& mesh, const PointCloud& scan,
                                const LocalAlignOptions& o) {
  const auto t0 = Clock::now();
  if (generic_V.rows() != mesh.V.rows()) throw InvalidInput("local alignment: generic and mesh vertex counts differ");
  if (mesh.num_faces() == 0) throw InvalidInput("local alignment needs a mesh with faces");
  if (!(o.falloff > 0.0) || !(o.stretch_weight >= 0.0)) throw InvalidInput("local alignment: falloff must be positive and stretch_weight non-negative");
  for (const FeatureBox& b : o.boxes) {
    if (!b.center.allFinite() || !b.half_extent.allFinite() || (b.half_extent.array() <= 0.0).any())
      throw InvalidInput("feature box '" + b.name + "' is empty");
    if (!b.axes.allFinite() || !(b.axes.transpose() * b.axes).isIdentity(1e-6))
      throw InvalidInput("feature box '" + b.name + "' has axes that are not orthonormal");
    for (int l : b.landmarks)
      if (l < 0 || l >= mesh.num_vertices()) throw InvalidInput("feature box '" + b.name + "' has a landmark out of range");
  }
  const Eigen::Matrix4d& T = o.generic_to_scan;
  if (!(std::abs(T.topLeftCorner<3, 3>().determinant()) > 0.0)) throw InvalidInput("the stage-1 transform is singular");
  const Eigen::Matrix4d Tinv = T.inverse();
  // Scan points in the generic frame (for the box tests).
  RowMatX3d scan_P;
  {
    std::vector<int> finite;
    for (int i = 0; i < scan.size(); ++i)
      if (scan.P.row(i).allFinite()) finite.push_back(i);
    scan_P.resize(static_cast<int>(finite.size()), 3);
    for (size_t i = 0; i < finite.size(); ++i) scan_P.row(static_cast<int>(i)) = scan.P.row(finite[i]);
  }
  RowMatX3d scan_generic = (scan_P * Tinv.topLeftCorner<3, 3>().transpose()).rowwise() +
                           Tinv.topRightCorner<3, 1>().transpose();
  const double diag = bounding_box(scan_P).diagonal();
  LocalAlignResult result;
  std::vector<Eigen::Matrix4d> maps;
  for (size_t b = 0; b < o.boxes.size(); ++b) {
    BoxFit bf = fit_box(o.boxes[b], generic_V, mesh, scan_generic, scan_P, diag, o);
    maps.push_back(bf.map);
    result.boxes.push_back(bf.report);
    report_progress(o.reporter, "local fitting", static_cast<double>(b + 1) / o.boxes.size());
  }
  // ---- blending ----
  const int nv = mesh.num_vertices();
  std::vector<int> box_of(nv, -1);
  for (int v = 0; v < nv; ++v)
    for (size_t b = 0; b < o.boxes.size(); ++b)
      if (inside(o.boxes[b], generic_V.row(v).transpose())) {
        box_of[v] = static_cast<int>(b);
        break;
      }
  const double cdist = o.falloff * diag;
  const int nb = static_cast<int>(o.boxes.size());
  // Displacement of every vertex with box b's motion scaled by motion[b]
  // and its fall-off length by falloff[b].
  auto blend = [&](const std::vector<double>& motion, const std::vector<double>& falloff) {
    RowMatX3d D = RowMatX3d::Zero(nv, 3);
    for (int v = 0; v < nv; ++v) {
      const Eigen::Vector3d x = mesh.V.row(v).transpose();
      if (box_of[v] >= 0) {
        D.row(v) = motion[box_of[v]] * (apply(maps[box_of[v]], x) - x).transpose();
        continue;
      }
      Eigen::Vector3d d = Eigen::Vector3d::Zero();
      for (int b = 0; b < nb; ++b) {
        if (result.boxes[b].skipped || motion[b] == 0.0) continue;
        const double cb = falloff[b] * cdist;
        auto fall = [&](double delta) { return cb > 0.0 ? std::exp(-delta / cb) : (delta > 0.0 ? 0.0 : 1.0); };
        if (o.blend == BlendMode::BoxBoundary) {
          const Eigen::Vector3d g = generic_V.row(v).transpose();
          const Eigen::Vector3d gc = o.boxes[b].clamp(g);
          const Eigen::Vector3d y = apply(T, gc);
          const double delta = (apply(T, g) - y).norm();
          d += motion[b] * fall(delta) * (apply(maps[b], y) - y);
        } else {
          for (int l : o.boxes[b].landmarks) {
            const Eigen::Vector3d lp = mesh.V.row(l).transpose();
            d += motion[b] * fall((x - lp).norm()) * (apply(maps[b], lp) - lp);
          }
        }
      }
      D.row(v) = d.transpose();
    }
    return D;
  };
  std::vector<double> motion(nb, 1.0), falloff(nb, 1.0);
  if (o.search_blend && nb > 0) {
    // The stage's measure: the mean distance of the measured points to the
    // blended mesh.
    const RowMatX3d& S = o.measured_points.rows() > 0 ? o.measured_points : scan_P;
    MeshIndex::Options mio;
    mio.dynamic = true;
    MeshIndex index(mesh.V, mesh.F, mio);
    auto measure = [&](const std::vector<double>& m, const std::vector<double>& fo) {
      ++result.search_evaluations;
      index.update_positions(mesh.V + blend(m, fo));
      return index.closest_points(S).distance.mean();
    };
    result.distance_before = measure(std::vector<double>(nb, 0.0), falloff);
    double best = result.distance_full = measure(motion, falloff);
    // While the stage is above stage 1: the box whose next step on the grid
    // `factors` (of its fall-off, or later its motion) lowers the distance
    // most takes that step; stop when no step lowers it.
    auto shorten = [&](std::vector<double>& param, const std::vector<double>& factors) {
      std::vector<size_t> step(nb, 0);  // index into factors of each box's next value
      for (int b = 0; b < nb; ++b)
        while (step[b] < factors.size() && factors[step[b]] >= param[b]) ++step[b];
      while (best > result.distance_before) {
        int pick = -1;
        double pick_value = best;
        for (int b = 0; b < nb; ++b) {
          if (result.boxes[b].skipped || step[b] >= factors.size()) continue;
          const double kept = param[b];
          param[b] = factors[step[b]];
          const double v = measure(motion, falloff);
          param[b] = kept;
          if (v < pick_value) {
            pick = b;
            pick_value = v;
          }
        }
        if (pick < 0) break;
        param[pick] = factors[step[pick]++];
        best = pick_value;
      }
    };
    shorten(falloff, o.falloff_factors);
    shorten(motion, o.motion_factors);
    if (best > result.distance_before) {  // no step helped: stage 1
      std::fill(motion.begin(), motion.end(), 0.0);
      best = result.distance_before;
    }
    result.distance_after = best;
    for (int b = 0; b < nb; ++b) {
      result.boxes[b].falloff_factor = falloff[b];
      result.boxes[b].motion_factor = motion[b];
    }
  }
  const RowMatX3d D = blend(motion, falloff);
  result.V = mesh.V + D;
  // ---- seam measure ----
  const Topology topo = build_topology(mesh);
  for (const auto& e : topo.edges) {
    int i = e[0], j = e[1];
    if ((box_of[i] >= 0) == (box_of[j] >= 0)) continue;
    if (box_of[i] < 0) std::swap(i, j);
    const Eigen::Matrix3d Mb = maps[box_of[i]].topLeftCorner<3, 3>();
    const Eigen::Vector3d dx = (mesh.V.row(j) - mesh.V.row(i)).transpose();
    const Eigen::Vector3d jump =
        (D.row(j) - D.row(i)).transpose() - motion[box_of[i]] * (Mb - Eigen::Matrix3d::Identity()) * dx;
    result.seam = std::max(result.seam, jump.norm());
  }
  result.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  return result;
}

}  // namespace headforge::fit
