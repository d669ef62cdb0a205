// headforge registration-study [--mesh M [--landmarks L]] [--data DIR] -o DIR
//   [--repeats 100] [--seed S] [--isd-samples K] [--json M]:
// the evaluation of landmark registration of seed 002 appendix C on real
// faces (align/registration_study.h). Without --mesh it uses the ICT neutral
// and identity005 skins (their 68 landmark vertices as the picked points) and
// the Lee Perry-Smith scan (40 points by farthest-point sampling of its face)
// from the shared data folder. Writes study.csv, local_dissimilarity.csv,
// findings.json and PNG charts into DIR.
#include <nlohmann/json.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <tuple>

#include "align_common.h"
#include "cli_common.h"
#include "headforge/align/registration_study.h"
#include "headforge/viz/chart.h"
#include "headforge/core/build_paths.h"
#include "headforge/generic/ict_source.h"

namespace headforge::cli {

namespace {

namespace fs = std::filesystem;

struct StudyArgs {
  std::string mesh, landmarks, data, output, json;
  int repeats = 100;
  int isd_samples = align::RegistrationStudyOptions{}.isd_samples;
  unsigned long long seed = 1;
};

fs::path default_data_dir() {
  return core::shared_data_dir();
}

/// An ICT head's skin (vertices 0..11247: face, head and neck) with its 68
/// landmark vertices as the pool.
align::StudySurface ict_surface(const fs::path& obj, const std::vector<int>& landmark_vertices, const std::string& name) {
  constexpr int kSkinVertices = generic::kIctSkinEnd;
  const TriMesh full = io::read_mesh(obj);
  if (full.num_vertices() < kSkinVertices)
    throw InvalidInput(io::display_name(obj) + " has " + std::to_string(full.num_vertices()) +
                       " vertices; the ICT topology has 26719");
  align::StudySurface s;
  s.name = name;
  s.mesh = generic::ict_skin(full);
  s.landmark_pool.resize(static_cast<Eigen::Index>(landmark_vertices.size()), 3);
  for (size_t i = 0; i < landmark_vertices.size(); ++i) {
    if (landmark_vertices[i] < 0 || landmark_vertices[i] >= kSkinVertices)
      throw InvalidInput("ICT landmark vertex " + std::to_string(landmark_vertices[i]) + " is not on the skin");
    s.landmark_pool.row(static_cast<Eigen::Index>(i)) = s.mesh.V.row(landmark_vertices[i]);
  }
  return s;
}

std::string csv_number(double v) {
  std::ostringstream s;
  s.precision(10);
  s << v;
  return s.str();
}

void write_study_csv(const fs::path& path, const align::RegistrationStudyResult& r) {
  std::ostringstream s;
  s << "surface,transform,model,sweep,sigma_percent,sigma,count,repeats,failures,mse_mean,mse_std,isd_mean,isd_std,"
       "tre_mean,tre_std,rmse_percent,isd_percent,tre_percent\n";
  for (const align::StudyRow& w : r.rows)
    s << w.surface << ',' << w.transform << ',' << align::to_string(w.model) << ',' << w.sweep << ','
      << csv_number(w.sigma_percent) << ',' << csv_number(w.sigma) << ',' << w.count << ',' << w.repeats << ','
      << w.failures << ',' << csv_number(w.mse_mean) << ',' << csv_number(w.mse_std) << ',' << csv_number(w.isd_mean)
      << ',' << csv_number(w.isd_std) << ',' << csv_number(w.tre_mean) << ',' << csv_number(w.tre_std) << ','
      << csv_number(w.rmse_percent) << ',' << csv_number(w.isd_percent) << ',' << csv_number(w.tre_percent) << '\n';
  io::write_file_atomic(path, s.str());
}

void write_dissimilarity_csv(const fs::path& path, const std::vector<align::DissimilarityRow>& rows) {
  std::ostringstream s;
  s << "moving,fixed,transform,model,isd_before,isd_after_registration,isd_after_deformation,fixed_diagonal\n";
  for (const align::DissimilarityRow& d : rows)
    s << d.moving << ',' << d.fixed << ',' << d.transform << ',' << align::to_string(d.model) << ','
      << csv_number(d.isd_before) << ',' << csv_number(d.isd_after) << ',' << csv_number(d.isd_deformed) << ','
      << csv_number(d.diagonal) << '\n';
  io::write_file_atomic(path, s.str());
}

/// One value of a row, by what a chart plots.
enum class Metric { Isd, Mse, Tre, IsdPercent, TrePercent, RmsePercent };

double metric(const align::StudyRow& r, Metric m, double* err) {
  switch (m) {
    case Metric::Isd: *err = r.isd_std; return r.isd_mean;
    case Metric::Mse: *err = r.mse_std; return r.mse_mean;
    case Metric::Tre: *err = r.tre_std; return r.tre_mean;
    case Metric::IsdPercent: *err = 0.0; return r.isd_percent;
    case Metric::TrePercent: *err = 0.0; return r.tre_percent;
    case Metric::RmsePercent: *err = 0.0; return r.rmse_percent;
  }
  return 0.0;
}

/// A series over one sweep of the rows that pass `keep`.
viz::Series series(const std::vector<align::StudyRow>& rows, const std::string& name, const std::string& sweep,
                   Metric m, const std::function<bool(const align::StudyRow&)>& keep, bool error_bars) {
  viz::Series s;
  s.name = name;
  for (const align::StudyRow& r : rows) {
    if (r.sweep != sweep || !keep(r) || r.failures == r.repeats) continue;
    double err = 0.0;
    const double y = metric(r, m, &err);
    s.x.push_back(sweep == "sigma" ? r.sigma_percent : r.count);
    s.y.push_back(y);
    if (error_bars) s.y_error.push_back(err);
  }
  return s;
}

void chart(const fs::path& path, const std::vector<viz::Series>& s, const std::string& title, const std::string& x,
           const std::string& y, std::vector<std::string>& written, bool log_y = false) {
  viz::ChartOptions o;
  o.log_y = log_y;
  o.title = title;
  o.x_label = x;
  o.y_label = y;
  viz::write_png(viz::line_chart(s, o), path);
  written.push_back(path.filename().string());
}

std::vector<std::string> write_charts(const fs::path& dir, const align::RegistrationStudyResult& r,
                                      const align::RegistrationStudyOptions& o,
                                      const std::vector<align::StudySurface>& surfaces) {
  std::vector<std::string> written;
  const std::string main_tf = o.transforms.front().name;
  const std::string sigma_x = "noise sigma (% of the diagonal)", count_x = "number of correspondences";
  for (const align::StudySurface& surf : surfaces) {
    const std::string& sn = surf.name;
    // Short titles: the chart's title line holds about 45 characters.
    const std::string at_count = ", " + std::to_string(o.sigma_sweep_count) + " points, " + main_tf;
    const std::string at_sigma = ", sigma " + csv_number(o.count_sweep_sigma_percent) + "%, " + main_tf;
    const std::vector<std::tuple<std::string, std::string, std::string>> sweeps = {{"sigma", sigma_x, at_count},
                                                                                 {"count", count_x, at_sigma}};
    const std::vector<std::tuple<Metric, std::string, std::string>> metrics = {{Metric::Isd, "isd", "ISD (units)"},
                                                                              {Metric::Mse, "mse", "MSE (units^2)"}};
    for (const auto& [sweep, xl, suffix] : sweeps) {
      for (const auto& [m, mname, ylabel] : metrics) {
        // ISD against the count spans two decades (4 points: the affine map
        // interpolates and distorts): a log axis without error bars.
        const bool isd_count = sweep == "count" && m == Metric::Isd;
        std::vector<viz::Series> ss;
        for (align::TransformModel model : o.models)
          ss.push_back(series(r.rows, align::to_string(model), sweep, m,
                              [&](const align::StudyRow& w) {
                                return w.surface == sn && w.transform == main_tf && w.model == model;
                              },
                              !isd_count));
        const std::string upper = mname == "isd" ? "ISD" : "MSE";
        chart(dir / (sn + "_" + mname + "_vs_" + sweep + ".png"), ss, sn + ": " + upper + suffix, xl, ylabel, written,
              isd_count);
      }
    }
    // Initial misalignment: affine (the thesis's model) on every transform.
    std::vector<viz::Series> ss;
    for (const align::StudyTransform& t : o.transforms)
      ss.push_back(series(r.rows, t.name, "sigma", Metric::IsdPercent,
                          [&](const align::StudyRow& w) {
                            return w.surface == sn && w.transform == t.name && w.model == align::TransformModel::Affine;
                          },
                          false));
    chart(dir / (sn + "_misalignment.png"), ss, sn + ": affine ISD per transform", sigma_x,
          "ISD (% of the diagonal)", written);
    // ISD, true error and RMSE against the count (affine).
    auto affine_main = [&](const align::StudyRow& w) {
      return w.surface == sn && w.transform == main_tf && w.model == align::TransformModel::Affine;
    };
    chart(dir / (sn + "_quality_vs_count.png"),
          {series(r.rows, "ISD", "count", Metric::IsdPercent, affine_main, false),
           series(r.rows, "true error (RMS)", "count", Metric::TrePercent, affine_main, false),
           series(r.rows, "landmark residual (RMS)", "count", Metric::RmsePercent, affine_main, false)},
          sn + ": affine" + at_sigma, count_x, "% of the diagonal", written);
  }
  return written;
}

}  // namespace

void register_registration_study_command(CLI::App& app, CliContext& ctx) {
  auto* sub = app.add_subcommand("registration-study",
                                 "Evaluate landmark registration under noise and correspondence counts (seed 002 app. C)");
  auto a = std::make_shared<StudyArgs>();
  sub->add_option("--mesh", a->mesh, "Study this surface instead of the shared data's faces (.ply .obj .off)");
  sub->add_option("--landmarks", a->landmarks,
                  "With --mesh: the points to draw correspondences from (default: 40 by farthest-point sampling of "
                  "the front of the head, +Z)");
  sub->add_option("--data", a->data, "Shared data folder (default: $HEADFORGE_DATA or ../shared/data)");
  sub->add_option("-o,--output", a->output, "Folder for study.csv, findings.json and the charts")->required();
  sub->add_option("--repeats", a->repeats, "Repetitions of every condition")->capture_default_str()->check(CLI::Range(1, 100000));
  sub->add_option("--seed", a->seed, "Seed of every random draw")->capture_default_str();
  sub->add_option("--isd-samples", a->isd_samples, "Vertices per surface used for ISD and true error (0: all)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--json", a->json, "Also write the findings as JSON to this file");
  sub->callback([&ctx, a] {
    run_guarded(ctx, [&] {
      std::vector<align::StudySurface> surfaces;
      bool ict_pair = false;
      if (!a->mesh.empty()) {
        align::StudySurface s;
        s.name = fs::path(a->mesh).stem().string();
        s.mesh = load_surface(a->mesh);
        if (!a->landmarks.empty()) {
          s.landmark_pool = align::landmark_positions(load_landmarks(a->landmarks, &s.mesh));
        } else {
          s.landmark_pool = align::farthest_point_landmarks(s.mesh, 40);
        }
        surfaces.push_back(std::move(s));
      } else {
        if (!a->landmarks.empty()) throw InvalidInput("--landmarks needs --mesh");
        const fs::path data = a->data.empty() ? default_data_dir() : fs::path(a->data);
        const fs::path ict = data / "ict", scan = data / "scans" / "lee_perry_smith" / "LeePerrySmith.obj";
        for (const fs::path& p : {ict / "generic_neutral_mesh.obj", ict / "identity005.obj", ict / "vertex_indices.json", scan})
          if (!fs::exists(p))
            throw InvalidInput("the shared data file " + io::display_name(p) +
                               " is missing; give --data DIR or study your own surface with --mesh");
        const std::vector<int> lm = generic::read_ict_landmarks68(ict / "vertex_indices.json");
        surfaces.push_back(ict_surface(ict / "generic_neutral_mesh.obj", lm, "ict-neutral"));
        surfaces.push_back(ict_surface(ict / "identity005.obj", lm, "ict-identity005"));
        align::StudySurface s;
        s.name = "lee-perry-smith";
        s.mesh = load_surface(scan.string());
        s.landmark_pool = align::farthest_point_landmarks(s.mesh, 40);
        surfaces.push_back(std::move(s));
        ict_pair = true;
      }

      align::RegistrationStudyOptions o;
      o.repeats = a->repeats;
      o.seed = a->seed;
      o.isd_samples = a->isd_samples;
      o.threads = ctx.global.threads;
      o.reporter = ctx.reporter.get();
      const align::RegistrationStudyResult r = align::run_registration_study(surfaces, o);

      std::vector<align::DissimilarityRow> dis;
      if (ict_pair) dis = align::local_dissimilarity_study(surfaces[0], surfaces[1], o.transforms.front(), o.models);

      const fs::path dir(a->output);
      std::error_code ec;
      fs::create_directories(dir, ec);
      if (ec) throw IoError("cannot create the folder " + io::display_name(dir) + ": " + ec.message());
      write_study_csv(dir / "study.csv", r);
      if (!dis.empty()) write_dissimilarity_csv(dir / "local_dissimilarity.csv", dis);
      const std::vector<std::string> charts = write_charts(dir, r, o, surfaces);

      const align::StudyFindings& f = r.findings;
      nlohmann::json surf_json = nlohmann::json::array();
      for (size_t i = 0; i < surfaces.size(); ++i)
        surf_json.push_back({{"name", surfaces[i].name},
                             {"vertices", surfaces[i].mesh.num_vertices()},
                             {"faces", surfaces[i].mesh.num_faces()},
                             {"pool_points", surfaces[i].landmark_pool.rows()},
                             {"diagonal", r.diagonals[i]},
                             {"isd_samples", r.samples_used[i]}});
      nlohmann::json transforms = nlohmann::json::array();
      for (const align::StudyTransform& t : o.transforms)
        transforms.push_back({{"name", t.name},
                              {"rotation_degrees", {t.rotation_degrees.x(), t.rotation_degrees.y(), t.rotation_degrees.z()}},
                              {"translation", {t.translation.x(), t.translation.y(), t.translation.z()}},
                              {"scale", {t.scale.x(), t.scale.y(), t.scale.z()}}});
      nlohmann::json dis_json = nlohmann::json::array();
      for (const align::DissimilarityRow& d : dis)
        dis_json.push_back({{"moving", d.moving},
                            {"fixed", d.fixed},
                            {"model", align::to_string(d.model)},
                            {"isd_before", d.isd_before},
                            {"isd_after_registration", d.isd_after},
                            {"isd_after_deformation", d.isd_deformed}});
      nlohmann::json j = {{"surfaces", surf_json},
                          {"transforms", transforms},
                          {"sigma_percent", o.sigma_percent},
                          {"sigma_sweep_count", o.sigma_sweep_count},
                          {"counts", o.counts},
                          {"count_sweep_sigma_percent", o.count_sweep_sigma_percent},
                          {"repeats", o.repeats},
                          {"seed", o.seed},
                          {"registrations", r.registrations},
                          {"seconds", r.seconds},
                          {"findings",
                           {{"isd_tre_rank_correlation", f.isd_tre_rank_correlation},
                            {"mse_tre_rank_correlation", f.mse_tre_rank_correlation},
                            {"isd_ratio_15_to_30", f.isd_ratio_15_to_30},
                            {"isd_ratio_20_to_30", f.isd_ratio_20_to_30},
                            {"isd_gain_share_15", f.isd_gain_share_15},
                            {"isd_gain_share_20", f.isd_gain_share_20},
                            {"misalignment_spread_rigid", f.misalignment_spread},
                            {"misalignment_spread_all", f.misalignment_spread_all},
                            {"notes", f.notes}}},
                          {"local_dissimilarity", dis_json},
                          {"charts", charts}};
      io::write_file_atomic(dir / "findings.json", j.dump(2) + "\n");
      if (!a->json.empty()) io::write_file_atomic(a->json, j.dump(2) + "\n");

      std::ostringstream s;
      s.precision(4);
      s << "registration study: " << r.registrations << " registrations of " << surfaces.size() << " surfaces in "
        << r.seconds << " s -> " << io::display_name(dir);
      for (const std::string& n : f.notes) s << "\n  " << n;
      for (const align::DissimilarityRow& d : dis)
        s << "\n  " << d.moving << " onto " << d.fixed << " (" << d.transform << ", " << align::to_string(d.model)
          << "): ISD " << d.isd_before << " -> " << d.isd_after << " -> " << d.isd_deformed << " after deformation";
      say(ctx, s.str());
    });
  });
}

}  // namespace headforge::cli
