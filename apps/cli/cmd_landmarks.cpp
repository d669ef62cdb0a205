// headforge landmarks SCAN -o LANDMARKS.json [--image PNG] [--generic DIR]
// [--model FILE] [--all] [--json FILE]: detects the 68 facial landmarks on a
// scan (detect/face_landmarks.h) after placing the generic head on it by the
// silhouette alignment (stage 1 of `headforge fit`), and writes them in the
// form `headforge fit --landmarks` reads.
#include <nlohmann/json.hpp>

#include "cli_common.h"
#include "headforge/core/errors.h"
#include "headforge/detect/face_landmarks.h"
#include "headforge/fit/generic_model.h"
#include "headforge/fit/initial_alignment.h"
#include "headforge/io/file_util.h"
#include "headforge/io/landmarks_io.h"
#include "headforge/io/mesh_io.h"
#include "headforge/viz/image.h"

namespace headforge::cli {

namespace {
struct LandmarksArgs {
  std::string scan, output, image, generic, model, json;
  bool all = false;
  bool no_mirror = false;
};
}  // namespace

void register_landmarks_command(CLI::App& app, CliContext& ctx) {
  auto* sub = app.add_subcommand("landmarks", "Detect the 68 facial landmarks on a head scan");
  auto a = std::make_shared<LandmarksArgs>();
  sub->add_option("SCAN", a->scan, "Point cloud or mesh of a head (any format headforge reads)")->required();
  sub->add_option("-o,--output", a->output, "Landmark file to write (.json, .csv or .pp), for fit --landmarks")
      ->required();
  sub->add_option("--image", a->image, "Also write the render with the detected points as a PNG");
  sub->add_option("--generic", a->generic, "Generic head folder (default: the built-in asset)");
  sub->add_option("--model", a->model,
                  "dlib 68-point shape predictor (default: $HEADFORGE_DLIB_LANDMARK_MODEL or "
                  "/usr/share/dlib/shape_predictor_68_face_landmarks.dat)");
  sub->add_flag("--all", a->all, "Write every point found on the surface, the jaw outline too (default: the reliable groups)");
  sub->add_flag("--no-mirror", a->no_mirror, "Do not average with the prediction on the mirrored render");
  sub->add_option("--json", a->json,
                  "Report: every point's pixel, validity, weight, mirror spread, scatter and uncertainty (scan units); "
                  "the timings");
  sub->callback([&ctx, a] {
    run_guarded(ctx, [&] {
      const io::LandmarkFormat format = io::landmark_format_from_path(a->output);
      detect::FaceLandmarkOptions o;
      o.model_path = a->model;
      o.mirror_average = !a->no_mirror;
      // The model first: a missing file is reported before any work.
      const detect::FaceLandmarkDetector detector(o);
      io::ReadOptions ro;
      ro.read_materials = false;
      const io::Geometry geometry = io::read_geometry(a->scan, ro);
      PointCloud scan;
      scan.P = geometry.mesh.V;
      if (geometry.mesh.has_colors()) scan.C = geometry.mesh.C;
      const std::string name = io::display_name(a->scan);
      if (scan.size() == 0) throw InvalidInput(name + " has no points");
      if (!scan.P.allFinite()) throw InvalidInput(name + " has non-finite point coordinates");
      const generic::GenericHead head =
          a->generic.empty() ? generic::load_generic_head() : generic::load_generic_head(a->generic);
      const fit::FitModel model = fit::fit_model_from(head);
      const RowMatX3d generic68 = detect::multipie68_positions(head.control, head.annotations);
      fit::SilhouetteAlignOptions ao;
      ao.clip_planes = model.clip_planes;
      ao.reporter = ctx.reporter.get();
      detect::FaceLandmarkResult r;
      fit::SilhouetteAlignResult align;
      try {
        align = fit::align_silhouettes(model.control, scan, ao);
        r = detector.detect(scan, align.transform, generic68);
      } catch (const InvalidInput& e) {
        throw InvalidInput(name + ": " + e.what());
      }
      align::LandmarkSet set;
      for (const detect::FaceLandmark& l : r.landmarks)
        if (l.valid && (a->all || l.weight > 0.0)) set.add(l.name, l.position);
      if (set.size() == 0) throw ProcessingError(name + ": no facial landmark was found on the scan's surface");
      io::write_landmarks(a->output, set, format, std::filesystem::path(a->scan).filename().string());
      if (!a->image.empty()) viz::write_png(r.image, a->image);
      if (!a->json.empty()) {
        nlohmann::json pts = nlohmann::json::array();
        for (const detect::FaceLandmark& l : r.landmarks) {
          nlohmann::json p = {{"index", l.index},
                              {"name", l.name},
                              {"group", detect::landmark_group_name(l.group)},
                              {"valid", l.valid},
                              {"weight", l.weight},
                              {"pixel", {l.pixel.x(), l.pixel.y()}},
                              {"spread_px", l.spread_px},
                              {"scatter_px", l.scatter_px},
                              {"uncertainty", l.uncertainty},
                              {"views", l.views},
                              {"view_spread", l.view_spread},
                              {"interpolated", l.interpolated}};
          if (l.valid) p["position"] = {l.position.x(), l.position.y(), l.position.z()};
          pts.push_back(p);
        }
        const nlohmann::json rep = {{"scan", a->scan},
                                    {"points", scan.size()},
                                    {"face_detected", r.face_detected},
                                    {"rectangle", {r.rectangle[0], r.rectangle[1], r.rectangle[2], r.rectangle[3]}},
                                    {"valid", r.valid_count},
                                    {"written", set.size()},
                                    {"xor_score", align.xor_score},
                                    {"seconds",
                                     {{"initial_alignment", align.seconds},
                                      {"model_load", detector.load_seconds()},
                                      {"render", r.render_seconds},
                                      {"face_detection", r.detect_seconds},
                                      {"shape_prediction", r.predict_seconds},
                                      {"back_projection", r.backproject_seconds},
                                      {"detection", r.seconds}}},
                                    {"warnings", r.warnings},
                                    {"landmarks", pts}};
        io::write_file_atomic(a->json, rep.dump(2) + "\n");
      }
      for (const std::string& w : r.warnings) say(ctx, "warning: " + w);
      say(ctx, std::to_string(set.size()) + " of 68 facial landmarks (" + std::to_string(r.valid_count) +
                   " on the surface, face " + (r.face_detected ? "found by the detector" : "from the generic head") +
                   ") -> " + a->output);
    });
  });
}

}  // namespace headforge::cli
