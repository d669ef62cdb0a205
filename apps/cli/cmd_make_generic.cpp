// headforge make-generic [--ict DIR] -o DIR [--json FILE]: builds the generic
// head's control mesh from the ICT Face Model skin and writes
// DIR/control_mesh.ply with its quality and fidelity figures.
#include <nlohmann/json.hpp>

#include <cstdlib>
#include <filesystem>
#include <sstream>

#include "cli_common.h"
#include "headforge/core/errors.h"
#include "headforge/generic/control_mesh.h"
#include "headforge/generic/ict_source.h"
#include "headforge/io/file_util.h"
#include "headforge/io/mesh_io.h"

namespace headforge::cli {

namespace {

struct MakeGenericArgs {
  std::string ict, output, json;
};

/// $HEADFORGE_DATA/ict, or ../shared/data/ict from the current folder.
std::filesystem::path default_ict_dir() {
  if (const char* env = std::getenv("HEADFORGE_DATA"); env && *env) return std::filesystem::path(env) / "ict";
  return std::filesystem::path("..") / "shared" / "data" / "ict";
}

nlohmann::json diagnostics_json(const generic::ControlMesh& c) {
  const generic::ControlMeshDiagnostics& d = c.diagnostics;
  return {{"vertices", d.num_vertices},
          {"faces", d.num_faces},
          {"midline_vertices", d.num_midline_vertices},
          {"boundary_loops", d.num_boundary_loops},
          {"components", d.num_components},
          {"manifold", d.manifold},
          {"neck_cut_y_mm", c.neck_cut_y},
          {"neck_loop_vertices", c.neck_loop.size()},
          {"lip_line_edges", c.lip_line_edges.size()},
          {"mouth_zip_ring", c.mouth_zip_ring},
          {"fraction_min_angle_ge_15", d.fraction_min_angle_ge_15},
          {"min_angle_deg", d.min_angle_deg},
          {"valence_min", d.min_valence},
          {"valence_max", d.max_valence},
          {"degenerate_faces", d.degenerate_faces},
          {"folded_faces", d.folded_faces},
          {"crease_edges", d.crease_edges},
          {"max_mirror_error_rel", d.max_mirror_error},
          {"fidelity_mean_mm", d.fidelity_mean},
          {"fidelity_max_mm", d.fidelity_max},
          {"fidelity_max_ict_vertex", d.fidelity_max_vertex},
          {"ear_fidelity_mean_mm", d.ear_fidelity_mean},
          {"ear_fidelity_max_mm", d.ear_fidelity_max},
          {"visible_fidelity_mean_mm", d.visible_fidelity_mean},
          {"visible_fidelity_max_mm", d.visible_fidelity_max},
          {"visible_fidelity_max_ict_vertex", d.visible_fidelity_max_vertex},
          {"ict_inner_lip_vertices", c.ict_inner_lip_vertices.size()},
          {"ict_vertices_measured", d.num_ict_vertices_measured},
          {"ict_ear_vertices", d.num_ict_ear_vertices}};
}

std::string diagnostics_text(const generic::ControlMesh& c) {
  const generic::ControlMeshDiagnostics& d = c.diagnostics;
  std::ostringstream s;
  s.precision(4);
  s << "control mesh: " << d.num_vertices << " vertices, " << d.num_faces << " triangles, "
    << d.num_midline_vertices << " on the midline, " << d.num_boundary_loops << " boundary loop(s) (neck cut at y = "
    << c.neck_cut_y << " mm), " << d.num_components << " component(s)" << (d.manifold ? ", manifold" : ", NOT manifold")
    << "\n";
  s << "  quality: " << 100.0 * d.fraction_min_angle_ge_15 << "% triangles with min angle >= 15 deg (smallest "
    << d.min_angle_deg << " deg), valence " << d.min_valence << ".." << d.max_valence << ", " << d.degenerate_faces
    << " degenerate, " << d.folded_faces << " folded, mirror error " << d.max_mirror_error << " of the diagonal\n";
  s << "  fidelity (ICT skin above the cut -> mesh): mean " << d.fidelity_mean << " mm, max " << d.fidelity_max
    << " mm; ears mean " << d.ear_fidelity_mean << " mm, max " << d.ear_fidelity_max
    << " mm; without the " << c.ict_inner_lip_vertices.size()
    << " inner-lip vertices behind the closed lips: mean " << d.visible_fidelity_mean << " mm, max " << d.visible_fidelity_max << " mm";
  return s.str();
}

}  // namespace

void register_make_generic_command(CLI::App& app, CliContext& ctx) {
  auto* sub = app.add_subcommand("make-generic", "Build the generic head's control mesh from the ICT Face Model");
  auto a = std::make_shared<MakeGenericArgs>();
  sub->add_option("--ict", a->ict, "ICT FaceXModel folder (default: $HEADFORGE_DATA/ict or ../shared/data/ict)");
  sub->add_option("-o,--output", a->output, "Output folder (control_mesh.ply is written there)")->required();
  sub->add_option("--json", a->json, "Also write the quality and fidelity figures as JSON to this file");
  sub->callback([&ctx, a] {
    run_guarded(ctx, [&] {
      const std::filesystem::path ict_dir = a->ict.empty() ? default_ict_dir() : std::filesystem::path(a->ict);
      const generic::IctHead ict = generic::load_ict_head(ict_dir);
      const generic::ControlMesh control = generic::build_control_mesh(ict);
      const std::filesystem::path out_dir(a->output);
      std::error_code ec;
      std::filesystem::create_directories(out_dir, ec);
      if (!std::filesystem::is_directory(out_dir)) throw IoError("cannot create output folder " + out_dir.string());
      io::write_mesh(generic::control_mesh_asset(control), out_dir / "control_mesh.ply");
      say(ctx, diagnostics_text(control));
      say(ctx, "wrote " + (out_dir / "control_mesh.ply").string());
      if (!a->json.empty()) io::write_file_atomic(a->json, diagnostics_json(control).dump(2) + "\n");
    });
  });
}

}  // namespace headforge::cli
