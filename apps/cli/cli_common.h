#pragma once
// Conventions shared by every subcommand: common flags, the terminal
// reporter, and the mapping from library exceptions to exit codes
//   0 success, 1 usage error, 2 bad input data, 3 failure during processing.
#include <CLI/CLI.hpp>

#include <functional>
#include <memory>
#include <string>

#include "headforge/core/progress.h"

namespace headforge::cli {

enum ExitCode : int { kOk = 0, kUsage = 1, kBadInput = 2, kProcessing = 3 };

/// Options every subcommand understands (set on the top-level app, accepted
/// before or after the subcommand name).
struct GlobalOptions {
  bool verbose = false;
  bool quiet = false;
  int threads = 0;  ///< 0: all hardware threads
};

/// Shared state of one CLI invocation.
struct CliContext {
  GlobalOptions global;
  int exit_code = kOk;
  /// Reporter that draws a progress bar on stderr when it is a terminal and
  /// prints messages unless --quiet.
  std::unique_ptr<Reporter> reporter;
};

/// Runs `body`, converting exceptions into an error message on stderr and an
/// exit code stored in ctx.exit_code.
void run_guarded(CliContext& ctx, const std::function<void()>& body);

/// Applies --threads to OpenMP (the only thread pool the library uses).
void apply_thread_option(const GlobalOptions& options);

/// Creates the stderr reporter for the given options.
std::unique_ptr<Reporter> make_terminal_reporter(const GlobalOptions& options);

/// Informational line on stdout unless --quiet.
void say(const CliContext& ctx, const std::string& text);

/// Registration of every subcommand (one file each in apps/cli/).
void register_info_command(CLI::App& app, CliContext& ctx);
void register_isosurface_command(CLI::App& app, CliContext& ctx);
void register_anatomy_command(CLI::App& app, CliContext& ctx);
void register_demo_command(CLI::App& app, CliContext& ctx);
void register_subdivide_command(CLI::App& app, CliContext& ctx);
void register_hierarchy_command(CLI::App& app, CliContext& ctx);
void register_show_generic_command(CLI::App& app, CliContext& ctx);
void register_register_command(CLI::App& app, CliContext& ctx);
void register_warp_command(CLI::App& app, CliContext& ctx);
void register_distance_command(CLI::App& app, CliContext& ctx);
void register_registration_study_command(CLI::App& app, CliContext& ctx);
void register_fit_command(CLI::App& app, CliContext& ctx);
void register_render_command(CLI::App& app, CliContext& ctx);

/// One scan fit as `headforge fit` runs it (also used by `headforge demo`).
struct FitRunArgs {
  std::string scan, output, generic, up, forward, json, landmarks;
  int levels = 3;
  bool clip_back = false;
  bool no_local = false;
  bool no_auto_landmarks = false;
};
/// Fits the generic head to args.scan and writes the outputs into
/// args.output; throws the library's exceptions (call inside run_guarded).
void run_fit_to_folder(CliContext& ctx, const FitRunArgs& args);
void register_make_generic_command(CLI::App& app, CliContext& ctx);
void register_scan_sim_command(CLI::App& app, CliContext& ctx);
void register_locate_command(CLI::App& app, CliContext& ctx);
void register_landmarks_command(CLI::App& app, CliContext& ctx);

}  // namespace headforge::cli
