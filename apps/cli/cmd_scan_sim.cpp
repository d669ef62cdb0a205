// headforge scan-sim MESH -o CLOUD.ply [--preset clean|typical|hard|realistic]
// [--points N] [--seed S] [--json FILE]: a virtual range scan of a mesh
// (scansim/scan_sim.h) with the truth of every point as PLY vertex
// properties (source_face, bary0..2, view).
#include <nlohmann/json.hpp>

#include <sstream>

#include "align_common.h"
#include "cli_common.h"
#include "headforge/scansim/scan_sim.h"

namespace headforge::cli {

namespace {
struct ScanSimArgs {
  std::string mesh, output, preset = "typical", json;
  int points = 300000;
  unsigned seed = 1;
};
}  // namespace

void register_scan_sim_command(CLI::App& app, CliContext& ctx) {
  auto* sub = app.add_subcommand("scan-sim", "Simulate a multi-view range scan of a mesh (noise, holes, outliers)");
  auto a = std::make_shared<ScanSimArgs>();
  sub->add_option("MESH", a->mesh, "Mesh to scan (.ply .obj .off)")->required();
  sub->add_option("-o,--output", a->output, "Output point cloud (.ply keeps the truth properties)")->required();
  sub->add_option("--preset", a->preset, "Scanner preset: clean, typical, hard, realistic")
      ->capture_default_str()
      ->check(CLI::IsMember({"clean", "typical", "hard", "realistic"}));
  sub->add_option("--points", a->points, "Number of points (outliers included)")
      ->capture_default_str()
      ->check(CLI::Range(1, 50000000));
  sub->add_option("--seed", a->seed, "Random seed")->capture_default_str();
  sub->add_option("--json", a->json, "Also write the scan's statistics as JSON to this file");
  sub->callback([&ctx, a] {
    run_guarded(ctx, [&] {
      const TriMesh mesh = load_surface(a->mesh);
      const scansim::Preset preset = scansim::parse_preset(a->preset);
      scansim::ScanOptions o = scansim::preset_options(preset, a->points, a->seed);
      o.reporter = ctx.reporter.get();
      scansim::ScanResult r;
      try {
        r = scansim::simulate_scan(mesh, o);
      } catch (const InvalidInput& e) {
        throw InvalidInput(io::display_name(a->mesh) + ": " + e.what());
      }
      io::write_point_cloud(r.cloud, a->output);
      std::ostringstream s;
      s << "scanned " << io::display_name(a->mesh) << " (" << scansim::preset_name(preset) << ", seed " << a->seed
        << "): " << r.surface_points << " surface points + " << r.outlier_points << " outliers from "
        << o.views.size() << " views; " << r.samples_unseen << " samples unseen, " << r.samples_in_holes
        << " in holes; noise sigma " << r.noise_sigma << "; " << r.seconds << " s";
      say(ctx, s.str());
      if (!a->json.empty()) {
        nlohmann::json j = {{"mesh", a->mesh},
                            {"output", a->output},
                            {"preset", scansim::preset_name(preset)},
                            {"seed", a->seed},
                            {"points", r.cloud.size()},
                            {"surface_points", r.surface_points},
                            {"outlier_points", r.outlier_points},
                            {"views", o.views.size()},
                            {"samples_drawn", r.samples_drawn},
                            {"samples_unseen", r.samples_unseen},
                            {"samples_in_holes", r.samples_in_holes},
                            {"diagonal", r.diagonal},
                            {"noise_sigma", r.noise_sigma},
                            {"seconds", r.seconds}};
        io::write_file_atomic(a->json, j.dump(2) + "\n");
      }
    });
  });
}

}  // namespace headforge::cli
