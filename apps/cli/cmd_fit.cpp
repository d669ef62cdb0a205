// headforge fit SCAN -o DIR [--generic DIR] [--up AXIS] [--forward AXIS]
// [--levels L] [--clip-back] [--no-local] [--no-auto-landmarks] [--json FILE]: fits the generic
// head to a scan (point cloud or mesh vertices) fully automatically.
#include <nlohmann/json.hpp>

#include <algorithm>
#include <optional>
#include <sstream>

#include "cli_common.h"
#include "detail_stats_json.h"
#include "headforge/core/errors.h"
#include "headforge/fit/found_landmarks.h"
#include "headforge/fit/generic_model.h"
#include "headforge/io/file_util.h"
#include "headforge/io/landmarks_io.h"
#include "headforge/io/mesh_io.h"
#include "headforge/subdiv/hierarchy_io.h"
#include "headforge/viz/image.h"

namespace headforge::cli {

namespace {


// "+x", "-y", "z", or "x,y,z"; an empty optional when the text is neither.
std::optional<Eigen::Vector3d> parse_direction(const std::string& text) {
  std::string s = text;
  s.erase(std::remove(s.begin(), s.end(), ' '), s.end());
  double sign = 1.0;
  if (!s.empty() && (s[0] == '+' || s[0] == '-')) {
    sign = s[0] == '-' ? -1.0 : 1.0;
    s = s.substr(1);
  }
  if (s == "x" || s == "X") return sign * Eigen::Vector3d::UnitX();
  if (s == "y" || s == "Y") return sign * Eigen::Vector3d::UnitY();
  if (s == "z" || s == "Z") return sign * Eigen::Vector3d::UnitZ();
  Eigen::Vector3d v;
  char c1 = 0, c2 = 0;
  std::istringstream in(text);
  if ((in >> v.x() >> c1 >> v.y() >> c2 >> v.z()) && c1 == ',' && c2 == ',' && v.allFinite() && v.norm() > 0.0)
    return v.normalized();
  return std::nullopt;
}

const CLI::Validator kDirection(
    [](std::string& text) {
      return parse_direction(text) ? std::string()
                                   : "expected +x, -y, z ... or three comma-separated numbers, got '" + text + "'";
    },
    "DIRECTION");

nlohmann::json stage_json(const fit::StageMetrics& s) {
  return {{"mean", s.mean},
          {"max", s.max},
          {"mean_percent_of_diagonal", s.mean_percent},
          {"max_percent_of_diagonal", s.max_percent},
          {"inlier_mean", s.inlier_mean},
          {"inlier_mean_percent_of_diagonal", s.inlier_mean_percent},
          {"inlier_max", s.inlier_max},
          {"inlier_max_percent_of_diagonal", s.inlier_max_percent},
          {"seconds", s.seconds}};
}

}  // namespace

void run_fit_to_folder(CliContext& ctx, const FitRunArgs& a) {
  fit::FitOptions o;
  if (!a.up.empty()) o.initial.up = parse_direction(a.up);
  if (!a.forward.empty()) o.initial.forward = parse_direction(a.forward);
  o.levels = a.levels;
  o.local_fitting = !a.no_local;
  o.reporter = ctx.reporter.get();
  if (!a.landmarks.empty()) {
    align::LandmarkSet set = io::read_landmarks(a.landmarks);
    for (const align::Landmark& l : set.points) {
      if (!l.has_position)
        throw InvalidInput(io::display_name(a.landmarks) + ": landmark '" + l.name + "' has no position");
      o.landmarks.emplace_back(l.name, l.position);
    }
  }
  std::string no_detector;
  if (o.landmarks.empty() && !a.no_auto_landmarks) o.landmark_source = fit::default_facial_landmark_source(&no_detector);
  io::ReadOptions ro;
  ro.read_materials = false;
  const io::Geometry geometry = io::read_geometry(a.scan, ro);
  PointCloud scan;
  scan.P = geometry.mesh.V;
  if (geometry.mesh.N.rows() == scan.P.rows()) scan.N = geometry.mesh.N;
  if (geometry.mesh.has_colors()) scan.C = geometry.mesh.C;
  // A mesh scan's triangles give the details (its points stay the data).
  o.scan_faces = geometry.mesh.F;
  const std::string name = io::display_name(a.scan);
  if (scan.size() == 0) throw InvalidInput(name + " has no points");
  if (!scan.P.allFinite()) throw InvalidInput(name + " has non-finite point coordinates");
  const generic::GenericHead head =
      a.generic.empty() ? generic::load_generic_head() : generic::load_generic_head(a.generic);
  fit::GenericModelOptions mo;
  mo.clip_back_of_head = a.clip_back;
  const fit::FitModel model = fit::fit_model_from(head, mo);
  fit::FitResult r;
  try {
    r = fit::fit_scan(model, scan, o);
  } catch (const InvalidInput& e) {
    throw InvalidInput(name + ": " + e.what());
  }
  // Everything is computed; now the files.
  const std::filesystem::path dir(a.output);
  std::filesystem::create_directories(dir);
  io::write_mesh(r.control, dir / "control.ply");
  for (int l = 1; l <= r.hierarchy.hierarchy.levels(); ++l)
    io::write_mesh(subdiv::hierarchy_level_mesh(r.hierarchy.hierarchy, l),
                   dir / ("level" + std::to_string(l) + ".ply"));
  if (r.hierarchy.hierarchy.levels() > 0) subdiv::write_hierarchy(r.hierarchy.hierarchy, dir / "hierarchy.hfh");
  nlohmann::json lm = nlohmann::json::object();
  for (const auto& [lname, p] : r.landmarks) lm[lname] = {p.x(), p.y(), p.z()};
  io::write_file_atomic(dir / "landmarks.json", nlohmann::json{{"landmarks", lm}}.dump(2) + "\n");
  nlohmann::json stages = nlohmann::json::object();
  for (const auto& s : r.stages) stages[s.name] = stage_json(s);
  const Eigen::Vector3d up = r.initial.rotation * Eigen::Vector3d::UnitY();
  const Eigen::Vector3d fwd = r.initial.rotation * Eigen::Vector3d::UnitZ();
  nlohmann::json m = {{"scan", a.scan},
                      {"points", r.points},
                      {"points_measured", r.metric_points},
                      {"landmarks_found", r.found_landmarks},
                      {"landmark_detection_seconds", r.landmark_seconds},
                      {"isolated_points", r.isolated_points},
                      {"diagonal", r.diagonal},
                      {"stages", stages},
                      {"orientation",
                       {{"index", r.initial.orientation_index},
                        {"up", {up.x(), up.y(), up.z()}},
                        {"forward", {fwd.x(), fwd.y(), fwd.z()}},
                        {"xor_score", r.initial.xor_score}}},
                      {"levels", r.hierarchy.hierarchy.levels()},
                      {"detail_levels", detail_levels_json(r.hierarchy.stats, r.hierarchy.hierarchy.d0.size() > 0)},
                      {"seconds", r.seconds},
                      {"warnings", r.warnings}};
  // The generic → scan map of the initial alignment, 3×4 row-major.
  nlohmann::json T = nlohmann::json::array();
  for (int i = 0; i < 3; ++i) {
    nlohmann::json row = nlohmann::json::array();
    for (int j = 0; j < 4; ++j) row.push_back(r.initial.transform(i, j));
    T.push_back(row);
  }
  m["generic_to_scan"] = T;
  const std::string metrics = m.dump(2) + "\n";
  io::write_file_atomic(dir / "metrics.json", metrics);
  if (!a.json.empty()) io::write_file_atomic(a.json, metrics);
  const TriMesh surface = r.hierarchy.hierarchy.levels() > 0
                              ? subdiv::hierarchy_level_mesh(r.hierarchy.hierarchy, r.hierarchy.hierarchy.levels())
                              : r.control;
  viz::write_png(fit::fit_preview(surface, scan, r), dir / "preview.png");
  if (!no_detector.empty()) report_message(ctx.reporter.get(), no_detector, true);
  for (const std::string& w : r.warnings) report_message(ctx.reporter.get(), w, true);
  say(ctx, "fitted " + name + " (" + std::to_string(r.points) + " points) in " + std::to_string(r.seconds) + " s");
  say(ctx, fit::format_stage_table(r));
  say(ctx, "wrote " + (dir / "control.ply").string() + ", levels, landmarks.json, metrics.json, preview.png");
}


void register_fit_command(CLI::App& app, CliContext& ctx) {
  auto* sub = app.add_subcommand("fit", "Fit the generic head to a scan (point cloud or mesh), fully automatically");
  auto a = std::make_shared<FitRunArgs>();
  sub->add_option("SCAN", a->scan, "Scan: point cloud (.ply .xyz .pts .txt) or mesh (.ply .obj .off; its vertices)")
      ->required();
  sub->add_option("-o,--output", a->output, "Output folder")->required();
  sub->add_option("--generic", a->generic, "Generic head folder (control_mesh.ply + annotations.json)");
  sub->add_option("--up", a->up, "The scan's up direction (+x, -y, z, or x,y,z); narrows the orientation search")
      ->check(kDirection);
  sub->add_option("--forward", a->forward, "The direction the scanned face looks (+x, -y, z, or x,y,z)")
      ->check(kDirection);
  sub->add_option("--levels", a->levels, "Subdivision levels of the displaced hierarchy")
      ->capture_default_str()
      ->check(CLI::Range(0, 5));
  sub->add_flag("--clip-back", a->clip_back, "Also clip the back of the head in the initial alignment");
  sub->add_flag("--no-local", a->no_local, "Skip the local feature alignment");
  sub->add_option("--landmarks", a->landmarks,
                  "Named landmark positions on the scan (.json, .csv, MeshLab .pp) constraining the fit")
      ->check(CLI::ExistingFile);
  sub->add_flag("--no-auto-landmarks", a->no_auto_landmarks,
                "Do not detect facial landmarks on the scan (used when no --landmarks are given)");
  sub->add_option("--json", a->json, "Also write metrics.json's content to this file");
  sub->callback([&ctx, a] {
    run_guarded(ctx, [&] { run_fit_to_folder(ctx, *a); });
  });
}

}  // namespace headforge::cli
