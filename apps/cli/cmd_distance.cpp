// headforge distance A B [--json M]: inter-surface distance (seed 002 §4.5)
// between two meshes, each direction separately, with RMS and Hausdorff
// distance, in the meshes' units and in percent of their joint diagonal.
#include <nlohmann/json.hpp>

#include <sstream>

#include "align_common.h"
#include "cli_common.h"

namespace headforge::cli {

namespace {
struct DistanceArgs {
  std::string a, b, json;
};
}  // namespace

void register_distance_command(CLI::App& app, CliContext& ctx) {
  auto* sub = app.add_subcommand("distance", "Inter-surface distance (ISD), RMS and Hausdorff distance of two meshes");
  auto a = std::make_shared<DistanceArgs>();
  sub->add_option("A", a->a, "First mesh (.ply .obj .off)")->required();
  sub->add_option("B", a->b, "Second mesh (.ply .obj .off)")->required();
  sub->add_option("--json", a->json, "Also write the distances as JSON to this file");
  sub->callback([&ctx, a] {
    run_guarded(ctx, [&] {
      const TriMesh ma = load_surface(a->a), mb = load_surface(a->b);
      align::SurfaceDistanceOptions o;
      const align::SurfaceDistanceResult r = align::surface_distance(ma, mb, o);
      std::ostringstream s;
      s.precision(6);
      const std::string na = io::display_name(a->a), nb = io::display_name(a->b);
      s << "distance " << na << " <-> " << nb << " (diagonal " << r.diagonal << ")\n";
      s << "  ISD:        " << r.isd << " (" << r.isd_percent << "% of the diagonal)\n";
      s << "  " << na << " -> " << nb << ": mean " << r.a_to_b.mean << ", rms " << r.a_to_b.rms << ", max "
        << r.a_to_b.max << " over " << r.a_to_b.count << " vertices\n";
      s << "  " << nb << " -> " << na << ": mean " << r.b_to_a.mean << ", rms " << r.b_to_a.rms << ", max "
        << r.b_to_a.max << " over " << r.b_to_a.count << " vertices\n";
      s << "  RMS:        " << r.rms << " (" << r.rms_percent << "%)\n";
      s << "  Hausdorff:  " << r.hausdorff << " (" << r.hausdorff_percent << "%)";
      say(ctx, s.str());
      if (!a->json.empty()) {
        nlohmann::json j = distance_json(r);
        j["a"] = a->a;
        j["b"] = a->b;
        io::write_file_atomic(a->json, j.dump(2) + "\n");
      }
    });
  });
}

}  // namespace headforge::cli
