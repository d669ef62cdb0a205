// headforge demo [--scan FILE] [-o DIR]: the main job (headforge fit) on the
// bundled default scan (the scanned mannequin head of Debian's libcgal-demo).
#include <filesystem>

#include "cli_common.h"
#include "headforge/io/packaged_data.h"

namespace headforge::cli {

namespace {
struct DemoArgs {
  std::string scan;
  std::string output = "demo-out";
};
}  // namespace

void register_demo_command(CLI::App& app, CliContext& ctx) {
  auto* sub = app.add_subcommand("demo", "Run headforge on the bundled default scan (or --scan FILE)");
  auto args = std::make_shared<DemoArgs>();
  sub->add_option("--scan", args->scan, "Scan to use instead of the default (any readable mesh or point cloud)");
  sub->add_option("-o,--output", args->output, "Output folder")->capture_default_str();
  sub->callback([&ctx, args] {
    run_guarded(ctx, [&] {
      FitRunArgs f;
      f.scan = args->scan.empty() ? cgal_demo_file("data/meshes/mannequin-devil.off").string() : args->scan;
      f.output = args->output;
      say(ctx, "scan: " + f.scan);
      run_fit_to_folder(ctx, f);
    });
  });
}

}  // namespace headforge::cli
