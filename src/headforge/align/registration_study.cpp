#include "headforge/align/registration_study.h"

#include <omp.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <map>
#include <numeric>
#include <random>
#include <set>
#include <sstream>
#include <tuple>

#include "headforge/align/closest_point_deform.h"
#include "headforge/align/surface_distance.h"
#include "headforge/core/errors.h"
#include "headforge/core/mesh_index.h"

namespace headforge::align {

std::vector<StudyTransform> default_study_transforms() {
  return {
      {"thesis", {90, 15, 5}, {0, 10, -10}, {1, 1.5, 1.3}},
      {"rigid-90", {90, 15, 5}, {0, 10, -10}, {1, 1, 1}},
      {"rigid-15", {0, 15, 0}, {0, 10, -10}, {1, 1, 1}},
      {"rigid-5", {0, 0, 5}, {0, 10, -10}, {1, 1, 1}},
      {"scale", {0, 0, 0}, {0, 0, 0}, {1, 1.5, 1.3}},
  };
}

bool model_represents(TransformModel model, const StudyTransform& t) {
  const Eigen::Vector3d& s = t.scale;
  const bool uniform = std::abs(s.x() - s.y()) <= 1e-12 * std::abs(s.x()) &&
                       std::abs(s.x() - s.z()) <= 1e-12 * std::abs(s.x()) && s.x() > 0.0;
  switch (model) {
    case TransformModel::Affine: return true;
    case TransformModel::Similarity: return uniform;
    case TransformModel::Rigid: return uniform && std::abs(s.x() - 1.0) <= 1e-12;
  }
  return false;
}

namespace {

/// splitmix64 step: decorrelates the seeds of neighbouring conditions.
std::uint64_t mix(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

std::uint64_t seed_of(std::uint64_t seed, std::uint64_t a, std::uint64_t b, std::uint64_t c) {
  return mix(mix(mix(mix(seed) ^ a) ^ b) ^ c);
}

std::vector<int> used_vertices(const TriMesh& m) {
  std::vector<char> used(m.num_vertices(), 0);
  for (int f = 0; f < m.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) used[m.F(f, k)] = 1;
  std::vector<int> out;
  for (int i = 0; i < m.num_vertices(); ++i)
    if (used[i]) out.push_back(i);
  return out;
}

/// k distinct values of `from`, in random order (partial Fisher–Yates).
std::vector<int> draw(std::vector<int> from, int k, std::mt19937_64& rng) {
  k = std::min<int>(k, static_cast<int>(from.size()));
  for (int i = 0; i < k; ++i) {
    std::uniform_int_distribution<int> u(i, static_cast<int>(from.size()) - 1);
    std::swap(from[i], from[u(rng)]);
  }
  from.resize(k);
  return from;
}

RowMatX3d rows_of(const RowMatX3d& P, const std::vector<int>& idx) {
  RowMatX3d out(static_cast<Eigen::Index>(idx.size()), 3);
  for (size_t i = 0; i < idx.size(); ++i) out.row(static_cast<Eigen::Index>(i)) = P.row(idx[i]);
  return out;
}

/// Sum over the rows of Q of the distance to the surface, where bound[i] is
/// the distance from Q.row(i) to a known point of the surface (an upper
/// bound). The bounded search gives the same exact distance as an unbounded
/// one, much faster; a search that finds nothing within the (rounded) bound
/// means the known point is the closest.
double bounded_distance_sum(const MeshIndex& index, const RowMatX3d& Q, const Eigen::VectorXd& bound) {
  double sum = 0.0;
  for (Eigen::Index i = 0; i < Q.rows(); ++i) {
    const double b = bound[i] * (1.0 + 1e-9) + 1e-300;
    const ClosestPoint c = index.closest_point(Q.row(i).transpose(), b);
    sum += c.found() ? std::min(c.distance, bound[i]) : bound[i];
  }
  return sum;
}

struct Condition {
  const char* sweep;
  double sigma_percent;
  int count;
};

struct Sample {
  bool ok = false;
  double mse = 0.0, isd = 0.0, tre = 0.0;
};

void mean_std(const std::vector<double>& v, double& mean, double& sd) {
  mean = sd = 0.0;
  if (v.empty()) return;
  mean = std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
  if (v.size() < 2) return;
  double s = 0.0;
  for (double x : v) s += (x - mean) * (x - mean);
  sd = std::sqrt(s / static_cast<double>(v.size() - 1));
}

std::string fmt(double v) {
  std::ostringstream s;
  s.precision(3);
  s << v;
  return s.str();
}

void check_options(const std::vector<StudySurface>& surfaces, const RegistrationStudyOptions& o) {
  if (surfaces.empty()) throw InvalidInput("registration study: no surfaces");
  if (o.repeats < 1) throw InvalidInput("registration study: repeats must be at least 1");
  if (o.models.empty() || o.transforms.empty()) throw InvalidInput("registration study: no models or no transforms");
  int largest = o.sigma_sweep_count;
  for (int c : o.counts) {
    if (c < 3) throw InvalidInput("registration study: correspondence counts must be at least 3");
    largest = std::max(largest, c);
  }
  if (o.sigma_sweep_count < 3) throw InvalidInput("registration study: the sigma sweep needs at least 3 correspondences");
  for (double s : o.sigma_percent)
    if (!(s >= 0.0) || !std::isfinite(s)) throw InvalidInput("registration study: noise levels must be finite and >= 0");
  if (!(o.count_sweep_sigma_percent >= 0.0)) throw InvalidInput("registration study: the count sweep's noise must be >= 0");
  for (const StudySurface& s : surfaces) {
    if (s.mesh.num_faces() == 0) throw InvalidInput("registration study: surface '" + s.name + "' has no faces");
    validate_mesh(s.mesh, "registration study surface '" + s.name + "'");
    if (s.landmark_pool.rows() < largest)
      throw InvalidInput("registration study: surface '" + s.name + "' has " + std::to_string(s.landmark_pool.rows()) +
                         " pool points, fewer than the " + std::to_string(largest) + " correspondences asked for");
  }
}

}  // namespace

double spearman_correlation(const std::vector<double>& a, const std::vector<double>& b) {
  const size_t n = a.size();
  if (n != b.size() || n < 2) return 0.0;
  auto ranks = [n](const std::vector<double>& v) {
    std::vector<size_t> order(n);
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](size_t i, size_t j) { return v[i] < v[j]; });
    std::vector<double> r(n);
    for (size_t i = 0; i < n;) {
      size_t j = i;
      while (j + 1 < n && v[order[j + 1]] == v[order[i]]) ++j;
      const double mean_rank = 0.5 * static_cast<double>(i + j);
      for (size_t k = i; k <= j; ++k) r[order[k]] = mean_rank;
      i = j + 1;
    }
    return r;
  };
  const std::vector<double> ra = ranks(a), rb = ranks(b);
  const double ma = std::accumulate(ra.begin(), ra.end(), 0.0) / n, mb = std::accumulate(rb.begin(), rb.end(), 0.0) / n;
  double sab = 0.0, saa = 0.0, sbb = 0.0;
  for (size_t i = 0; i < n; ++i) {
    sab += (ra[i] - ma) * (rb[i] - mb);
    saa += (ra[i] - ma) * (ra[i] - ma);
    sbb += (rb[i] - mb) * (rb[i] - mb);
  }
  return saa > 0.0 && sbb > 0.0 ? sab / std::sqrt(saa * sbb) : 0.0;
}

RowMatX3d farthest_point_landmarks(const TriMesh& mesh, int count, const Eigen::Vector3d& forward,
                                   double radius_fraction) {
  if (count < 1) throw InvalidInput("farthest-point landmarks: count must be positive");
  const std::vector<int> used = mesh.num_faces() > 0 ? used_vertices(mesh) : [&] {
    std::vector<int> all(mesh.num_vertices());
    std::iota(all.begin(), all.end(), 0);
    return all;
  }();
  if (used.empty()) throw InvalidInput("farthest-point landmarks: the mesh has no vertices");
  int tip = used[0];
  for (int i : used)
    if (mesh.V.row(i).dot(forward) > mesh.V.row(tip).dot(forward)) tip = i;
  const double radius = radius_fraction * bounding_box(mesh.V).diagonal();
  std::vector<int> cand;
  for (int i : used)
    if ((mesh.V.row(i) - mesh.V.row(tip)).norm() <= radius) cand.push_back(i);
  if (static_cast<int>(cand.size()) < count)
    throw InvalidInput("farthest-point landmarks: only " + std::to_string(cand.size()) + " vertices near the front, " +
                       std::to_string(count) + " asked for");
  std::vector<double> dmin(cand.size(), std::numeric_limits<double>::infinity());
  RowMatX3d out(count, 3);
  size_t pick = static_cast<size_t>(std::find(cand.begin(), cand.end(), tip) - cand.begin());
  for (int k = 0; k < count; ++k) {
    out.row(k) = mesh.V.row(cand[pick]);
    size_t best = 0;
    for (size_t c = 0; c < cand.size(); ++c) {
      dmin[c] = std::min(dmin[c], (mesh.V.row(cand[c]) - out.row(k)).squaredNorm());
      if (dmin[c] > dmin[best]) best = c;
    }
    pick = best;
  }
  return out;
}

RegistrationStudyResult run_registration_study(const std::vector<StudySurface>& surfaces,
                                               const RegistrationStudyOptions& o) {
  check_options(surfaces, o);
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<Condition> conds;
  for (double s : o.sigma_percent) conds.push_back({"sigma", s, o.sigma_sweep_count});
  for (int c : o.counts) conds.push_back({"count", o.count_sweep_sigma_percent, c});
  const int nc = static_cast<int>(conds.size()), nr = o.repeats, nm = static_cast<int>(o.models.size());
  const int nt = static_cast<int>(o.transforms.size());
  const int nthreads = o.threads > 0 ? o.threads : omp_get_max_threads();
  const bool any_affine = std::find(o.models.begin(), o.models.end(), TransformModel::Affine) != o.models.end();
  // The (transform, condition) pairs run: the noise sweep on every transform,
  // the count sweep on those listed.
  std::vector<std::pair<int, int>> cells;
  for (int ti = 0; ti < nt; ++ti) {
    const auto& names = o.count_sweep_transforms;
    const bool counts_here = names.empty() || std::find(names.begin(), names.end(), o.transforms[ti].name) != names.end();
    for (int ci = 0; ci < nc; ++ci)
      if (std::string(conds[ci].sweep) == "sigma" || counts_here) cells.emplace_back(ti, ci);
  }
  const int ncell = static_cast<int>(cells.size());

  RegistrationStudyResult result;
  const long total = static_cast<long>(surfaces.size()) * ncell * nr;
  std::atomic<long> done{0};

  for (size_t si = 0; si < surfaces.size(); ++si) {
    const StudySurface& surf = surfaces[si];
    const TriMesh& S = surf.mesh;
    std::vector<int> verts = used_vertices(S);
    std::mt19937_64 sample_rng(seed_of(o.seed, si, 0xa11, 0));
    if (o.isd_samples > 0 && o.isd_samples < static_cast<int>(verts.size())) {
      verts = draw(verts, o.isd_samples, sample_rng);
      std::sort(verts.begin(), verts.end());
    }
    const RowMatX3d SK = rows_of(S.V, verts);
    const int m = static_cast<int>(verts.size());
    // Noise and percentages refer to the diagonal of the surface the points
    // were picked on, the same for every transform (an axis-aligned box of a
    // rotated copy would change size with the rotation).
    const double diag_s = bounding_box(S.V).diagonal();
    result.diagonals.push_back(diag_s);
    result.samples_used.push_back(m);
    const MeshIndex source(S.V, S.F);
    std::vector<int> pool_ids(surf.landmark_pool.rows());
    std::iota(pool_ids.begin(), pool_ids.end(), 0);

    // Per transform: the fixed surface T(S), its samples and pool.
    std::vector<RowMatX3d> FK(nt), pool_f(nt);
    std::vector<std::unique_ptr<MeshIndex>> fixed(nt);
    for (int ti = 0; ti < nt; ++ti) {
      const Eigen::Matrix4d T = o.transforms[ti].matrix();
      const RowMatX3d FV = transform_points(T, S.V);
      FK[ti] = transform_points(T, SK);
      pool_f[ti] = transform_points(T, surf.landmark_pool);
      fixed[ti] = std::make_unique<MeshIndex>(FV, S.F);
    }

    std::vector<Sample> samples(static_cast<size_t>(ncell) * nr * nm);
    std::string error;
#pragma omp parallel num_threads(nthreads)
    {
      // Each thread refits its own copy of the registered surface.
      std::unique_ptr<MeshIndex> moving;
      if (any_affine) {
        try {
          EmbreeDevice::Options dev_opts;
          dev_opts.build_threads = 1;
          MeshIndexOptions mo;
          mo.dynamic = true;
          moving = std::make_unique<MeshIndex>(S.V, S.F, mo, EmbreeDevice(dev_opts));
        } catch (const std::exception& e) {
#pragma omp critical(study_error)
          if (error.empty()) error = e.what();
        }
      }
#pragma omp for schedule(dynamic, 4)
      for (int item = 0; item < ncell * nr; ++item) {
        if (any_affine && !moving) continue;
        const int cell = item / nr, r = item % nr;
        const int ti = cells[cell].first, ci = cells[cell].second;
        try {
          // The draws depend on the surface, condition and repeat only, not
          // on the transform or the model.
          std::mt19937_64 rng(seed_of(o.seed, si + 1, static_cast<std::uint64_t>(ci) + 1, static_cast<std::uint64_t>(r)));
          const std::vector<int> idx = draw(pool_ids, conds[ci].count, rng);
          const double sigma = conds[ci].sigma_percent / 100.0 * diag_s;
          std::normal_distribution<double> g(0.0, 1.0);
          const RowMatX3d mov = rows_of(surf.landmark_pool, idx);
          RowMatX3d fix = rows_of(pool_f[ti], idx);
          for (Eigen::Index i = 0; i < fix.rows(); ++i)
            for (int k = 0; k < 3; ++k) fix(i, k) += sigma * g(rng);
          for (int mi = 0; mi < nm; ++mi) {
            Sample& smp = samples[(static_cast<size_t>(cell) * nr + r) * nm + mi];
            RegistrationOptions ro;
            ro.model = o.models[mi];
            RegistrationResult reg;
            try {
              reg = register_landmarks(mov, fix, ro);
            } catch (const DegenerateLandmarks&) {
              continue;
            }
            // Vertex k of the registered surface, MK.row(k), and of the
            // fixed one, FK.row(k), are points of both surfaces: their
            // distance bounds both closest-point searches.
            const RowMatX3d MK = transform_points(reg.transform, SK);
            const Eigen::VectorXd bound = (MK - FK[ti]).rowwise().norm();
            const double ab_sum = bounded_distance_sum(*fixed[ti], MK, bound);
            double ba_sum = 0.0;
            if (o.models[mi] == TransformModel::Affine) {
              // The registered surface itself: refit this thread's BVH.
              moving->update_positions(transform_points(reg.transform, S.V));
              ba_sum = bounded_distance_sum(*moving, FK[ti], bound);
            } else {
              // x -> c R x + t scales every distance by c:
              // d(p, T(S)) = c · d(T⁻¹(p), S), exact on the unmoved index.
              const Eigen::Matrix4d inv = reg.transform.inverse();
              ba_sum = reg.scale * bounded_distance_sum(source, transform_points(inv, FK[ti]), bound / reg.scale);
            }
            smp.ok = true;
            smp.mse = reg.mse;
            smp.isd = (ab_sum + ba_sum) / (2.0 * m);
            smp.tre = std::sqrt(bound.squaredNorm() / m);
          }
        } catch (const std::exception& e) {
#pragma omp critical(study_error)
          if (error.empty()) error = e.what();
        }
        const long d = ++done;
        if (omp_get_thread_num() == 0) report_progress(o.reporter, "registration study", double(d) / double(total));
      }
    }
    if (!error.empty()) throw ProcessingError("registration study on '" + surf.name + "': " + error);

    for (int cell = 0; cell < ncell; ++cell) {
      const int ti = cells[cell].first, ci = cells[cell].second;
      for (int mi = 0; mi < nm; ++mi) {
        StudyRow row;
        row.surface = surf.name;
        row.transform = o.transforms[ti].name;
        row.model = o.models[mi];
        row.sweep = conds[ci].sweep;
        row.sigma_percent = conds[ci].sigma_percent;
        row.sigma = conds[ci].sigma_percent / 100.0 * diag_s;
        row.count = conds[ci].count;
        row.repeats = nr;
        std::vector<double> mse, isd, tre;
        for (int r = 0; r < nr; ++r) {
          const Sample& smp = samples[(static_cast<size_t>(cell) * nr + r) * nm + mi];
          if (!smp.ok) {
            ++row.failures;
            continue;
          }
          mse.push_back(smp.mse);
          isd.push_back(smp.isd);
          tre.push_back(smp.tre);
        }
        mean_std(mse, row.mse_mean, row.mse_std);
        mean_std(isd, row.isd_mean, row.isd_std);
        mean_std(tre, row.tre_mean, row.tre_std);
        row.isd_percent = 100.0 * row.isd_mean / diag_s;
        row.tre_percent = 100.0 * row.tre_mean / diag_s;
        row.rmse_percent = 100.0 * std::sqrt(row.mse_mean) / diag_s;
        result.registrations += static_cast<long>(isd.size());
        result.rows.push_back(row);
      }
    }
  }
  report_progress(o.reporter, "registration study", 1.0);

  // ---- findings ----
  StudyFindings& fi = result.findings;
  std::map<std::string, const StudyTransform*> tf_by_name;
  for (const StudyTransform& t : o.transforms) tf_by_name[t.name] = &t;
  // Count sweeps grouped by (surface, transform, model).
  std::map<std::tuple<std::string, std::string, int>, std::vector<const StudyRow*>> groups;
  for (const StudyRow& r : result.rows)
    if (r.sweep == "count" && r.failures < r.repeats && model_represents(r.model, *tf_by_name[r.transform]))
      groups[{r.surface, r.transform, static_cast<int>(r.model)}].push_back(&r);
  double sum_isd = 0.0, sum_mse = 0.0;
  int ngroups = 0;
  for (const auto& [key, rows] : groups) {
    std::vector<double> isd, mse, tre;
    const StudyRow *r15 = nullptr, *r20 = nullptr, *r30 = nullptr;
    for (const StudyRow* r : rows) {
      isd.push_back(r->isd_mean);
      mse.push_back(r->mse_mean);
      tre.push_back(r->tre_mean);
      if (r->count == 15) r15 = r;
      if (r->count == 20) r20 = r;
      if (r->count == 30) r30 = r;
    }
    if (rows.size() >= 3) {
      sum_isd += spearman_correlation(isd, tre);
      sum_mse += spearman_correlation(mse, tre);
      ++ngroups;
    }
    const StudyRow* r4 = rows.front();
    if (r30 && r4->count < 15 && r4->isd_mean > r30->isd_mean) {
      const double span = r4->isd_mean - r30->isd_mean;
      if (r15) fi.isd_gain_share_15 = std::min(fi.isd_gain_share_15, (r4->isd_mean - r15->isd_mean) / span);
      if (r20) fi.isd_gain_share_20 = std::min(fi.isd_gain_share_20, (r4->isd_mean - r20->isd_mean) / span);
    }
    if (r30 && r30->isd_mean > 0.0) {
      if (r15) fi.isd_ratio_15_to_30 = std::max(fi.isd_ratio_15_to_30, r15->isd_mean / r30->isd_mean);
      if (r20) fi.isd_ratio_20_to_30 = std::max(fi.isd_ratio_20_to_30, r20->isd_mean / r30->isd_mean);
    }
  }
  if (ngroups > 0) {
    fi.isd_tre_rank_correlation = sum_isd / ngroups;
    fi.mse_tre_rank_correlation = sum_mse / ngroups;
  }
  // Spread across transforms, same (surface, model, sweep, sigma, count).
  std::map<std::tuple<std::string, int, std::string, double, int>, std::pair<std::vector<double>, std::vector<double>>>
      across;
  for (const StudyRow& r : result.rows) {
    const StudyTransform& t = *tf_by_name[r.transform];
    if (r.sigma_percent <= 0.0 || r.failures == r.repeats || !model_represents(r.model, t)) continue;
    auto& [rigid, all] = across[{r.surface, static_cast<int>(r.model), r.sweep, r.sigma_percent, r.count}];
    all.push_back(r.isd_percent);
    if (model_represents(TransformModel::Rigid, t)) rigid.push_back(r.isd_percent);
  }
  auto spread = [](const std::vector<double>& v) {
    if (v.size() < 2) return 0.0;
    const auto [lo, hi] = std::minmax_element(v.begin(), v.end());
    const double mean = std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
    return mean > 0.0 ? (*hi - *lo) / mean : 0.0;
  };
  for (const auto& [key, v] : across) {
    fi.misalignment_spread = std::max(fi.misalignment_spread, spread(v.first));
    fi.misalignment_spread_all = std::max(fi.misalignment_spread_all, spread(v.second));
  }
  fi.notes.push_back("rank correlation with the true error over the count sweeps: ISD " +
                     fmt(fi.isd_tre_rank_correlation) + ", MSE " + fmt(fi.mse_tre_rank_correlation));
  fi.notes.push_back("largest ISD ratio to 30 correspondences: 15 -> " + fmt(fi.isd_ratio_15_to_30) + ", 20 -> " +
                     fmt(fi.isd_ratio_20_to_30));
  fi.notes.push_back("smallest share of the ISD reduction from the fewest to 30 correspondences reached at 15: " +
                     fmt(fi.isd_gain_share_15) + ", at 20: " + fmt(fi.isd_gain_share_20));
  fi.notes.push_back("largest relative ISD spread across initial misalignments: rigid transforms " +
                     fmt(fi.misalignment_spread) + ", all representable transforms " +
                     fmt(fi.misalignment_spread_all));
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

std::vector<DissimilarityRow> local_dissimilarity_study(const StudySurface& same, const StudySurface& other,
                                                        const StudyTransform& transform,
                                                        const std::vector<TransformModel>& models) {
  if (same.landmark_pool.rows() != other.landmark_pool.rows())
    throw InvalidInput("local dissimilarity study: the two surfaces need corresponding landmark pools");
  const Eigen::Matrix4d T = transform.matrix();
  std::vector<DissimilarityRow> rows;
  for (const StudySurface* target : {&same, &other}) {
    TriMesh fixed = target->mesh;
    fixed.N.resize(0, 3);
    transform_mesh(fixed, T);
    const MeshIndex fixed_index(fixed);
    const RowMatX3d fixed_pool = transform_points(T, target->landmark_pool);
    TriMesh moving = same.mesh;
    moving.N.resize(0, 3);
    const MeshIndex moving_index(moving);
    const double before = surface_distance(moving_index, fixed_index).isd;
    for (TransformModel model : models) {
      RegistrationOptions ro;
      ro.model = model;
      const RegistrationResult reg = register_landmarks(same.landmark_pool, fixed_pool, ro);
      TriMesh registered = moving;
      transform_mesh(registered, reg.transform);
      const MeshIndex reg_index(registered);
      DissimilarityRow row;
      row.moving = same.name;
      row.fixed = target->name;
      row.transform = transform.name;
      row.model = model;
      row.isd_before = before;
      row.isd_after = surface_distance(reg_index, fixed_index).isd;
      const ClosestPointDeformResult def = closest_point_deform(registered, fixed_index);
      TriMesh deformed = registered;
      deformed.V = def.V;
      row.isd_deformed = surface_distance(MeshIndex(deformed), fixed_index).isd;
      row.diagonal = bounding_box(fixed.V).diagonal();
      rows.push_back(row);
    }
  }
  return rows;
}

}  // namespace headforge::align
