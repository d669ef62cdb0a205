// headforge command-line program: argument parsing only; all work is done by
// the library.
#include <iostream>

#include "cli_common.h"

int main(int argc, char** argv) {
  using namespace headforge::cli;
  CLI::App app{"headforge: from raw head captures to animatable, multiresolution, layered head models"};
  app.set_version_flag("--version", std::string("headforge ") + HEADFORGE_VERSION);
  app.require_subcommand(1);
  app.fallthrough();

  CliContext ctx;
  app.add_flag("-v,--verbose", ctx.global.verbose, "Print details of the work");
  app.add_flag("-q,--quiet", ctx.global.quiet, "Print nothing but errors");
  app.add_option("--threads", ctx.global.threads, "Worker threads (0: all cores)")->check(CLI::NonNegativeNumber);
  app.parse_complete_callback([&] {
    apply_thread_option(ctx.global);
    ctx.reporter = make_terminal_reporter(ctx.global);
  });

  register_info_command(app, ctx);
  register_isosurface_command(app, ctx);
  register_anatomy_command(app, ctx);
  register_demo_command(app, ctx);
  register_subdivide_command(app, ctx);
  register_hierarchy_command(app, ctx);
  register_show_generic_command(app, ctx);
  register_register_command(app, ctx);
  register_warp_command(app, ctx);
  register_distance_command(app, ctx);
  register_registration_study_command(app, ctx);
  register_fit_command(app, ctx);
  register_render_command(app, ctx);
  register_make_generic_command(app, ctx);
  register_scan_sim_command(app, ctx);
  register_locate_command(app, ctx);
  register_landmarks_command(app, ctx);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? kOk : kUsage;
  }
  return ctx.exit_code;
}
