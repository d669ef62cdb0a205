// headforge warp MESH --from A --to B [--kernel multiquadric|tps|gaussian|biharmonic]
//   -o OUT [--json M]: global RBF warp (seed 003 §4.1) of every vertex of MESH
// that takes landmarks A (on MESH) exactly to landmarks B, matched by name.
#include <nlohmann/json.hpp>

#include <sstream>

#include "align_common.h"
#include "cli_common.h"
#include "headforge/align/rbf_warp.h"

namespace headforge::cli {

namespace {
struct WarpArgs {
  std::string mesh, from, to, output, json, kernel = "multiquadric";
  double rho = 0.0;
  bool no_affine = false;
};
}  // namespace

void register_warp_command(CLI::App& app, CliContext& ctx) {
  auto* sub = app.add_subcommand("warp", "Warp a mesh by radial basis functions through corresponding landmarks");
  auto a = std::make_shared<WarpArgs>();
  sub->add_option("MESH", a->mesh, "Mesh or point set to warp (.ply .obj .off .xyz)")->required();
  sub->add_option("--from", a->from, "Source landmarks on MESH (.json .csv .pp; positions or vertex indices)")
      ->required();
  sub->add_option("--to", a->to, "Target landmark positions, matched by name")->required();
  sub->add_option("--kernel", a->kernel, "Radial basis function")
      ->capture_default_str()
      ->check(CLI::IsMember({"multiquadric", "tps", "gaussian", "biharmonic"}));
  sub->add_option("--rho", a->rho,
                  "Kernel parameter: multiquadric length, Gaussian 1/length^2 (default: from the landmark spacing)")
      ->check(CLI::NonNegativeNumber);
  sub->add_flag("--no-affine", a->no_affine, "Interpolate the displacements without the explicit affine part");
  sub->add_option("-o,--output", a->output, "Warped mesh (.ply .obj .off) or point set (.ply .xyz)")->required();
  sub->add_option("--json", a->json, "Also write the warp's diagnostics as JSON to this file");
  sub->callback([&ctx, a] {
    run_guarded(ctx, [&] {
      const io::Geometry g = io::read_geometry(a->mesh);
      validate_mesh(g.mesh, io::display_name(a->mesh));
      if (g.mesh.num_vertices() == 0) throw InvalidInput(io::display_name(a->mesh) + " has no vertices");
      const align::LandmarkSet from = load_landmarks(a->from, &g.mesh);
      const align::LandmarkSet to = load_landmarks(a->to, nullptr);
      const std::string nf = io::display_name(a->from), nt = io::display_name(a->to);
      const align::LandmarkCorrespondence c = align::match_landmarks(from, to);
      report_unmatched(ctx.reporter.get(), c, nf, nt);

      align::RbfOptions o;
      o.kernel = align::parse_rbf_kernel(a->kernel);
      o.rho = a->rho;
      o.affine = !a->no_affine;
      o.reporter = ctx.reporter.get();
      align::RbfWarpResult r;
      try {
        r = align::rbf_warp_mesh(g.mesh, c.moving, c.fixed, o);
      } catch (const InvalidInput& e) {
        throw InvalidInput(nf + " and " + nt + " (" + std::to_string(c.names.size()) + " shared names): " + e.what());
      }
      if (g.is_point_set()) {
        PointCloud cloud = mesh_vertices_as_cloud(r.mesh);
        io::write_point_cloud(cloud, a->output);
      } else {
        io::write_mesh(r.mesh, a->output);
      }

      std::ostringstream s;
      s.precision(6);
      s << "warped " << io::display_name(a->mesh) << " (" << g.mesh.num_vertices() << " vertices) with "
        << a->kernel << " RBF through " << c.names.size() << " landmarks";
      if (r.warp.rho() > 0.0) s << " (rho " << r.warp.rho() << ")";
      s << ": landmarks reproduced to " << r.warp.landmark_error() << ", displacement mean " << r.mean_displacement
        << ", max " << r.max_displacement << "\n  -> " << io::display_name(a->output);
      say(ctx, s.str());

      if (!a->json.empty()) {
        nlohmann::json j = {{"mesh", a->mesh},
                            {"from", a->from},
                            {"to", a->to},
                            {"output", a->output},
                            {"kernel", a->kernel},
                            {"rho", r.warp.rho()},
                            {"affine", o.affine},
                            {"vertices", g.mesh.num_vertices()},
                            {"landmarks_used", c.names.size()},
                            {"unmatched", {{"only_in_from", c.only_in_a}, {"only_in_to", c.only_in_b}}},
                            {"condition_estimate", r.warp.condition_estimate()},
                            {"landmark_error", r.warp.landmark_error()},
                            {"affine_linear", matrix_json(r.warp.affine_linear())},
                            {"affine_translation",
                             {r.warp.affine_translation().x(), r.warp.affine_translation().y(),
                              r.warp.affine_translation().z()}},
                            {"mean_displacement", r.mean_displacement},
                            {"max_displacement", r.max_displacement},
                            {"warnings", r.warp.warnings()}};
        io::write_file_atomic(a->json, j.dump(2) + "\n");
      }
    });
  });
}

}  // namespace headforge::cli
