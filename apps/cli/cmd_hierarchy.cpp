// headforge hierarchy build CONTROL POINTS -o MODEL.hfh [...]: the displaced
//   Modified Butterfly hierarchy of a control mesh fitted to a point cloud.
// headforge hierarchy export MODEL.hfh -o MESH [--level L] [--all] [--control M0]:
//   a level (or every level) as a mesh, optionally rebuilt on another control
//   mesh of the same topology (an individualised one).
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <random>
#include <sstream>

#include "cli_common.h"
#include "detail_stats_json.h"
#include "headforge/core/errors.h"
#include "headforge/core/point_index.h"
#include "headforge/io/file_util.h"
#include "headforge/io/mesh_io.h"
#include "headforge/subdiv/hierarchy.h"
#include "headforge/subdiv/hierarchy_io.h"

namespace headforge::cli {

namespace {

struct BuildArgs {
  std::string control, points, output, export_mesh, json;
  int levels = 3;
  int export_level = -1;
  double tension = 0.0;
  double max_distance = 0.0;  // 0: 2% of the control mesh's bounding-box diagonal
  double radius = 0.0;        // 0: four times the median point spacing
  int min_points = 3;
  bool level0 = false;
  bool ascii = false;
};

struct ExportArgs {
  std::string model, output, control;
  int level = -1;
  bool all = false;
};

/// Four times the median distance from a point to its nearest neighbour
/// (over up to 2,000 points drawn with a fixed seed): for evenly random
/// samples the cylinder then holds about 11 points on average.
double default_radius(const PointIndex& index) {
  const int n = index.size();
  if (n < 2) return 0.0;
  std::mt19937 rng(1);
  std::uniform_int_distribution<int> pick(0, n - 1);
  std::vector<double> d;
  std::vector<int> idx;
  std::vector<double> sq;
  for (int k = 0; k < std::min(n, 2000); ++k) {
    index.knn(index.points().row(pick(rng)).transpose(), 2, idx, sq);
    if (sq.size() == 2) d.push_back(std::sqrt(sq[1]));
  }
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  return 4.0 * d[d.size() / 2];
}

std::filesystem::path level_path(const std::filesystem::path& p, int level) {
  return p.parent_path() / (p.stem().string() + "_L" + std::to_string(level) + p.extension().string());
}

void write_level(const subdiv::HierarchyEvaluator& ev, const std::vector<RowMatX3d>& V, int level,
                 const std::filesystem::path& path) {
  TriMesh m;
  m.V = V.at(level);
  m.F = ev.subdivider().faces(level);
  io::write_mesh(m, path);
}

void register_build(CLI::App& parent, CliContext& ctx) {
  auto* sub = parent.add_subcommand("build", "Build a displaced hierarchy from a control mesh and a point cloud");
  auto a = std::make_shared<BuildArgs>();
  sub->add_option("CONTROL", a->control, "Control mesh (.ply .obj .off), fitted to the points")->required();
  sub->add_option("POINTS", a->points, "Point cloud (.xyz .pts .txt, or the vertices of .ply .obj .off)")->required();
  sub->add_option("-o,--output", a->output, "Hierarchy file to write (.hfh)");
  sub->add_option("--levels", a->levels, "Refinement levels")->capture_default_str()->check(CLI::Range(0, 6));
  sub->add_option("--tension", a->tension, "Butterfly tension w")->capture_default_str();
  sub->add_option("--max-distance", a->max_distance,
                  "Search distance along each normal (default: 2% of the control mesh's bounding-box diagonal)")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--radius", a->radius,
                  "Radius around the normal line within which points count (default: four times the median "
                  "nearest-neighbour distance)")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--min-points", a->min_points, "Points needed for a detail (else 0)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  sub->add_flag("--level0", a->level0, "Also displace the control vertices to the data");
  sub->add_flag("--ascii", a->ascii, "Write the .hfh payload as text instead of binary");
  sub->add_option("--export", a->export_mesh, "Also write a level as a mesh (.ply .obj .off)");
  sub->add_option("--export-level", a->export_level, "Level to export (default: the finest)");
  sub->add_option("--json", a->json, "Also write per-level statistics as JSON to this file");
  sub->callback([&ctx, a] {
    run_guarded(ctx, [&] {
      if (a->output.empty() && a->export_mesh.empty())
        throw InvalidInput("nothing to write: give -o MODEL.hfh and/or --export MESH");
      if (a->export_level > a->levels)
        throw InvalidInput("--export-level " + std::to_string(a->export_level) + " exceeds --levels " +
                           std::to_string(a->levels));
      const TriMesh control = io::read_mesh(a->control);
      if (control.num_faces() == 0) throw InvalidInput(io::display_name(a->control) + " has no faces");
      const PointCloud cloud = io::read_point_cloud(a->points);
      if (cloud.size() == 0) throw InvalidInput(io::display_name(a->points) + " has no points");
      subdiv::PointCloudTarget::Options po;
      po.max_distance = a->max_distance > 0 ? a->max_distance : 0.02 * bounding_box(control.V).diagonal();
      po.min_points = a->min_points;
      {
        const PointIndex probe(cloud.P);
        po.radius = a->radius > 0 ? a->radius : default_radius(probe);
      }
      if (!(po.radius > 0)) throw InvalidInput(io::display_name(a->points) + ": cannot estimate a point spacing");
      const subdiv::PointCloudTarget target(cloud, po);
      subdiv::HierarchyOptions o;
      o.levels = a->levels;
      o.scheme.tension = a->tension;
      o.level0_details = a->level0;
      o.reporter = ctx.reporter.get();
      std::unique_ptr<subdiv::HierarchyEvaluator> ev;
      try {
        ev = std::make_unique<subdiv::HierarchyEvaluator>(control.F, control.num_vertices(), a->levels, o.scheme);
      } catch (const InvalidInput& e) {
        throw InvalidInput(io::display_name(a->control) + ": " + e.what());
      }
      const subdiv::HierarchyBuildResult r = subdiv::build_hierarchy(*ev, control, target, o);
      if (!a->output.empty()) {
        subdiv::HierarchyWriteOptions w;
        w.binary = !a->ascii;
        subdiv::write_hierarchy(r.hierarchy, a->output, w);
      }
      const int level = a->export_level < 0 ? a->levels : a->export_level;
      if (!a->export_mesh.empty()) write_level(*ev, r.levels, level, a->export_mesh);
      std::ostringstream s;
      s << "hierarchy of " << io::display_name(a->control) << " on " << io::display_name(a->points) << " ("
        << cloud.size() << " points; max distance " << po.max_distance << ", radius " << po.radius << ")\n";
      const nlohmann::json levels = detail_levels_json(r.stats, a->level0);
      for (size_t i = 0; i < r.stats.size(); ++i) {
        const auto& st = r.stats[i];
        if (i == 0 && !a->level0) continue;
        s << "  level " << i << ": " << st.vertices << " details, " << st.measured << " measured (" << st.rejected
          << " too long, " << st.despiked << " spikes, " << st.isolated << " isolated, " << st.unfolded
          << " unfolded), mean |d| " << st.mean_abs << ", max |d| " << st.max_abs << "\n";
      }
      if (!a->output.empty()) s << "  wrote " << io::display_name(a->output) << "\n";
      if (!a->export_mesh.empty()) s << "  wrote level " << level << " to " << io::display_name(a->export_mesh) << "\n";
      std::string text = s.str();
      text.pop_back();
      say(ctx, text);
      if (!a->json.empty()) {
        nlohmann::json j = {{"control", a->control},
                            {"points", a->points},
                            {"max_distance", po.max_distance},
                            {"radius", po.radius},
                            {"levels", levels},
                            {"vertices", r.levels.back().rows()}};
        io::write_file_atomic(a->json, j.dump(2) + "\n");
      }
    });
  });
}

void register_export(CLI::App& parent, CliContext& ctx) {
  auto* sub = parent.add_subcommand("export", "Write a level of a hierarchy file as a mesh");
  auto a = std::make_shared<ExportArgs>();
  sub->add_option("MODEL", a->model, "Hierarchy file (.hfh)")->required();
  sub->add_option("-o,--output", a->output, "Mesh to write (.ply .obj .off); with --all, NAME_L<i>.ext per level")
      ->required();
  sub->add_option("--level", a->level, "Level to write (default: the finest)");
  sub->add_flag("--all", a->all, "Write every level 0..L");
  sub->add_option("--control", a->control,
                  "Rebuild on this control mesh instead (same vertex count and faces): its own frames carry the "
                  "details");
  sub->callback([&ctx, a] {
    run_guarded(ctx, [&] {
      const subdiv::Hierarchy h = subdiv::read_hierarchy(a->model);
      if (a->level > h.levels())
        throw InvalidInput(io::display_name(a->model) + " has levels 0.." + std::to_string(h.levels()) + ", not " +
                           std::to_string(a->level));
      RowMatX3d V0 = h.V0;
      if (!a->control.empty()) {
        const TriMesh c = io::read_mesh(a->control);
        if (c.num_vertices() != h.V0.rows() || c.F != h.F0)
          throw InvalidInput(io::display_name(a->control) + " does not have the topology of " +
                             io::display_name(a->model) + " (" + std::to_string(h.V0.rows()) + " vertices, " +
                             std::to_string(h.F0.rows()) + " faces in the same order)");
        V0 = c.V;
      }
      subdiv::ButterflyOptions o;
      o.tension = h.tension;
      o.creases = h.creases;
      const subdiv::HierarchyEvaluator ev(h.F0, static_cast<int>(h.V0.rows()), h.levels(), o);
      const std::vector<RowMatX3d> V = ev.evaluate(V0, h.d0, h.details);
      if (a->all) {
        for (int i = 0; i <= h.levels(); ++i) {
          write_level(ev, V, i, level_path(a->output, i));
          say(ctx, "wrote level " + std::to_string(i) + " to " + level_path(a->output, i).string());
        }
      } else {
        const int level = a->level < 0 ? h.levels() : a->level;
        write_level(ev, V, level, a->output);
        say(ctx, "wrote level " + std::to_string(level) + " (" + std::to_string(V[level].rows()) + " vertices) to " +
                     io::display_name(a->output));
      }
    });
  });
}

}  // namespace

void register_hierarchy_command(CLI::App& app, CliContext& ctx) {
  auto* sub = app.add_subcommand("hierarchy", "Displaced multiresolution hierarchy: build from a scan, export levels");
  sub->require_subcommand(1);
  register_build(*sub, ctx);
  register_export(*sub, ctx);
}

}  // namespace headforge::cli
