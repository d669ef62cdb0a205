// headforge locate FIT_DIR --points POINTS.json|landmarks|ict -o OUT.json
// [--level L] [--generic DIR] [--ict DIR] [--write-points FILE]: points
// defined on the generic control mesh as (triangle, barycentric), read off
// a fitted head (fit/locate.h).
#include <sstream>

#include "cli_common.h"
#include "headforge/core/errors.h"
#include "headforge/fit/locate.h"
#include "headforge/generic/generic_head.h"
#include "headforge/io/file_util.h"
#include "headforge/io/mesh_io.h"
#include "headforge/subdiv/hierarchy_io.h"

namespace headforge::cli {

namespace {
struct LocateArgs {
  std::string fit_dir, points, output, generic, ict, write_points;
  int level = -1;
};

/// The points to read at `level`: the ICT correspondence is the one read
/// off the generic's own hierarchy at that level (fit::ict_points_on_level).
std::vector<fit::GenericPoint> load_points(const LocateArgs& a, int level) {
  if (a.points == "landmarks" || a.points == "ict") {
    const generic::GenericHead head =
        a.generic.empty() ? generic::load_generic_head() : generic::load_generic_head(a.generic);
    if (a.points == "landmarks") return fit::landmark_points(head.annotations);
    if (a.ict.empty()) throw InvalidInput("--points ict needs the ICT data folder (--ict DIR)");
    return fit::ict_points_on_level(head.control, generic::load_ict_head(a.ict), level);
  }
  return fit::read_generic_points(a.points);
}
}  // namespace

void register_locate_command(CLI::App& app, CliContext& ctx) {
  auto* sub = app.add_subcommand("locate", "Read points defined on the generic control mesh off a fitted head");
  auto a = std::make_shared<LocateArgs>();
  sub->add_option("FIT_DIR", a->fit_dir, "Output folder of headforge fit (hierarchy.hfh or control.ply)")->required();
  sub->add_option("--points", a->points,
                  "Points JSON ({\"points\": [{\"name\", \"face\", \"bary\"}]}), or 'landmarks' (the generic "
                  "head's landmarks) or 'ict' (the ICT skin correspondence, needs --ict)")
      ->required();
  sub->add_option("-o,--output", a->output, "Output JSON with the located positions")->required();
  sub->add_option("--level", a->level, "Level to evaluate on (default: the finest)")->check(CLI::Range(0, 8));
  sub->add_option("--generic", a->generic, "Generic head folder for the built-in point sets");
  sub->add_option("--ict", a->ict, "ICT FaceKit folder (generic_neutral_mesh.obj, vertex_indices.json)");
  sub->add_option("--write-points", a->write_points, "Also write the generic points as points JSON to this file");
  sub->callback([&ctx, a] {
    run_guarded(ctx, [&] {
      const std::filesystem::path dir(a->fit_dir);
      const std::filesystem::path hfh = dir / "hierarchy.hfh", control = dir / "control.ply";
      std::vector<fit::GenericPoint> points;
      std::vector<fit::LocatedPoint> located;
      int level = 0;
      if (std::filesystem::is_regular_file(hfh)) {
        const subdiv::Hierarchy h = subdiv::read_hierarchy(hfh);
        level = a->level < 0 ? h.levels() : a->level;
        if (level > h.levels())
          throw InvalidInput(hfh.string() + " has " + std::to_string(h.levels()) + " levels, level " +
                             std::to_string(level) + " was asked");
        points = load_points(*a, level);
        try {
          located = fit::locate(h, points, level);
        } catch (const InvalidInput& e) {
          throw InvalidInput(hfh.string() + ": " + e.what());
        }
      } else if (std::filesystem::is_regular_file(control)) {
        if (a->level > 0) throw InvalidInput(dir.string() + " has no hierarchy.hfh, only level 0 can be located");
        points = load_points(*a, 0);
        const TriMesh m = io::read_mesh(control);
        try {
          located = fit::locate_on_control(m, points);
        } catch (const InvalidInput& e) {
          throw InvalidInput(control.string() + ": " + e.what());
        }
      } else {
        throw IoError(dir.string() + " holds neither hierarchy.hfh nor control.ply");
      }
      io::write_file_atomic(a->output, fit::located_points_to_json(located, level));
      if (!a->write_points.empty()) io::write_file_atomic(a->write_points, fit::generic_points_to_json(points));
      say(ctx, "located " + std::to_string(located.size()) + " points on level " + std::to_string(level) + " of " +
                   dir.string() + " -> " + a->output);
    });
  });
}

}  // namespace headforge::cli
