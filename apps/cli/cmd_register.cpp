// headforge register MOVING FIXED --moving-landmarks A --fixed-landmarks B
//   --model affine|similarity|rigid [--deform closest-point] -o OUT [--json M]:
// landmark registration (seed 002 §4.2, appendix C.1) of MOVING onto FIXED,
// optionally followed by the closest-point deformation (seed 002 §4.4), with
// the inter-surface distance before and after each step.
#include <nlohmann/json.hpp>

#include <cmath>
#include <limits>
#include <sstream>

#include "align_common.h"
#include "cli_common.h"
#include "headforge/align/closest_point_deform.h"
#include "headforge/align/registration.h"
#include "headforge/core/geometry.h"

namespace headforge::cli {

namespace {
struct RegisterArgs {
  std::string moving, fixed, moving_landmarks, fixed_landmarks, output, json;
  std::string model = "affine", deform = "none";
  double max_distance = std::numeric_limits<double>::infinity();
  double min_normal_cosine = 0.5;
  bool two_sided = false;
  int smooth = 0;
};
}  // namespace

void register_register_command(CLI::App& app, CliContext& ctx) {
  auto* sub = app.add_subcommand("register", "Register a mesh onto another through corresponding landmarks");
  auto a = std::make_shared<RegisterArgs>();
  sub->add_option("MOVING", a->moving, "Mesh to move (.ply .obj .off)")->required();
  sub->add_option("FIXED", a->fixed, "Mesh to register onto (.ply .obj .off)")->required();
  sub->add_option("--moving-landmarks", a->moving_landmarks, "Landmarks on MOVING (.json .csv .pp; positions or vertex indices)")
      ->required();
  sub->add_option("--fixed-landmarks", a->fixed_landmarks, "Landmarks on FIXED, matched by name")->required();
  sub->add_option("--model", a->model, "Transform family")
      ->capture_default_str()
      ->check(CLI::IsMember({"affine", "similarity", "rigid"}));
  sub->add_option("--deform", a->deform, "Local deformation after the registration")
      ->capture_default_str()
      ->check(CLI::IsMember({"none", "closest-point"}));
  sub->add_option("--max-distance", a->max_distance, "Closest-point deformation: largest move (mesh units; default no limit)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--min-normal-cosine", a->min_normal_cosine,
                  "Closest-point deformation: least cosine between vertex and target normals (-1: off)")
      ->capture_default_str()
      ->check(CLI::Range(-1.0, 1.0));
  sub->add_flag("--two-sided", a->two_sided, "Closest-point deformation: accept targets facing the other way");
  sub->add_option("--smooth", a->smooth, "Closest-point deformation: smoothing iterations of the displacements")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("-o,--output", a->output, "Registered (and deformed) mesh (.ply .obj .off)")->required();
  sub->add_option("--json", a->json, "Also write transform, residuals and distances as JSON to this file");
  sub->callback([&ctx, a] {
    run_guarded(ctx, [&] {
      const TriMesh moving = load_surface(a->moving);
      const TriMesh fixed = load_surface(a->fixed);
      const align::LandmarkSet lm = load_landmarks(a->moving_landmarks, &moving);
      const align::LandmarkSet lf = load_landmarks(a->fixed_landmarks, &fixed);
      const std::string nlm = io::display_name(a->moving_landmarks), nlf = io::display_name(a->fixed_landmarks);
      const align::LandmarkCorrespondence c = align::match_landmarks(lm, lf);
      report_unmatched(ctx.reporter.get(), c, nlm, nlf);

      align::RegistrationOptions ro;
      ro.model = align::parse_transform_model(a->model);
      ro.reporter = ctx.reporter.get();
      align::RegistrationResult reg;
      try {
        reg = align::register_landmarks(c.moving, c.fixed, ro);
      } catch (const align::DegenerateLandmarks& e) {
        throw InvalidInput(nlm + " and " + nlf + " (" + std::to_string(c.names.size()) + " shared names): " + e.what());
      }

      const MeshIndex fixed_index(fixed);
      const align::SurfaceDistanceResult before = align::surface_distance(MeshIndex(moving), fixed_index);
      TriMesh out = moving;
      align::transform_mesh(out, reg.transform);
      const align::SurfaceDistanceResult after = align::surface_distance(MeshIndex(out), fixed_index);

      nlohmann::json deform_json = nullptr;
      align::SurfaceDistanceResult deformed;
      const bool deform = a->deform == "closest-point";
      if (deform) {
        align::ClosestPointDeformOptions o;
        o.max_distance = a->max_distance;
        o.min_normal_cosine = a->min_normal_cosine;
        o.two_sided = a->two_sided;
        o.smoothing_iterations = a->smooth;
        o.reporter = ctx.reporter.get();
        const align::ClosestPointDeformResult d = align::closest_point_deform(out, fixed_index, o);
        out.V = d.V;
        if (out.has_normals()) out.N = vertex_normals(out);
        deformed = align::surface_distance(MeshIndex(out), fixed_index);
        deform_json = {{"method", "closest-point"},
                       {"max_distance", std::isfinite(a->max_distance) ? nlohmann::json(a->max_distance) : nullptr},
                       {"min_normal_cosine", a->min_normal_cosine},
                       {"two_sided", a->two_sided},
                       {"smoothing_iterations", a->smooth},
                       {"vertices", out.num_vertices()},
                       {"moved", d.num_moved},
                       {"rejected_distance", d.num_rejected_distance},
                       {"rejected_normal", d.num_rejected_normal},
                       {"mean_displacement", d.mean_displacement},
                       {"rms_displacement", d.rms_displacement},
                       {"max_displacement", d.max_displacement}};
      }
      io::write_mesh(out, a->output);

      std::ostringstream s;
      s.precision(6);
      s << "registered " << io::display_name(a->moving) << " onto " << io::display_name(a->fixed) << " (" << a->model
        << ", " << c.names.size() << " landmarks): residual RMS " << reg.rms << ", max " << reg.max_residual
        << ", condition number " << reg.condition_number << "\n";
      s << "  ISD before " << before.isd << " (" << before.isd_percent << "%), after registration " << after.isd << " ("
        << after.isd_percent << "%)";
      if (deform)
        s << ", after deformation " << deformed.isd << " (" << deformed.isd_percent << "%; "
          << deform_json["moved"].get<int>() << " of " << out.num_vertices() << " vertices moved)";
      s << "\n  -> " << io::display_name(a->output);
      say(ctx, s.str());

      if (!a->json.empty()) {
        nlohmann::json residuals = nlohmann::json::array();
        for (size_t i = 0; i < c.names.size(); ++i)
          residuals.push_back({{"name", c.names[i]}, {"residual", reg.residuals[static_cast<Eigen::Index>(i)]}});
        nlohmann::json j = {{"moving", a->moving},
                            {"fixed", a->fixed},
                            {"moving_landmarks", a->moving_landmarks},
                            {"fixed_landmarks", a->fixed_landmarks},
                            {"output", a->output},
                            {"model", a->model},
                            {"landmarks_used", c.names.size()},
                            {"unmatched", {{"only_in_moving", c.only_in_a}, {"only_in_fixed", c.only_in_b}}},
                            {"transform", matrix_json(reg.transform)},
                            {"scale", reg.scale},
                            {"stretches", {reg.stretches.x(), reg.stretches.y(), reg.stretches.z()}},
                            {"condition_number", reg.condition_number},
                            {"residuals", residuals},
                            {"rms", reg.rms},
                            {"mse", reg.mse},
                            {"max_residual", reg.max_residual},
                            {"warnings", reg.warnings},
                            {"deformation", deform_json},
                            {"isd_before", distance_json(before)},
                            {"isd_after_registration", distance_json(after)},
                            {"isd_after_deformation", deform ? distance_json(deformed) : nlohmann::json(nullptr)}};
        io::write_file_atomic(a->json, j.dump(2) + "\n");
      }
    });
  });
}

}  // namespace headforge::cli
