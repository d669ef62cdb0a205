// headforge anatomy VOLUME -o OUT: the CT anatomy pipeline (skin and skull
// surfaces, skull exosurface, skin thickness, prismatic soft-tissue elements)
// with every output a user checks: meshes, range map and masks, a thickness
// heat map, the wedge grid for ParaView, and metrics.json.
#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <sstream>

#include "cli_common.h"
#include "headforge/anatomy/ct_anatomy.h"
#include "headforge/core/errors.h"
#include "headforge/core/geometry.h"
#include "headforge/io/file_util.h"
#include "headforge/io/mesh_io.h"
#include "headforge/io/volume_io.h"
#include "headforge/io/vtu.h"
#include "headforge/viz/colormap.h"
#include "headforge/viz/render.h"

namespace headforge::cli {
namespace {

struct AnatomyArgs {
  std::string volume, output, face, fillmask, discardmask;
  double skin_iso = std::nan(""), bone_iso = std::nan("");
  int rows = 128, columns = 256;
};

/// Front and side views (patient LPS frame: face towards −y, +z superior)
/// of the face mesh coloured by thickness, with a colour bar.
viz::Image thickness_picture(const TriMesh& face, const Eigen::VectorXd& t, double lo, double hi) {
  TriMesh coloured = face;
  coloured.C.resize(face.num_vertices(), 3);
  for (int v = 0; v < face.num_vertices(); ++v) {
    const viz::Rgb c = viz::map_color((t[v] - lo) / std::max(hi - lo, 1e-9));
    coloured.C.row(v) << c.r / 255.0, c.g / 255.0, c.b / 255.0;
  }
  viz::MeshStyle style;
  style.vertex_colors = coloured.C;
  std::vector<viz::Image> views;
  const Aabb box = bounding_box(face.V);
  const std::pair<Eigen::Vector3d, const char*> dirs[] = {{Eigen::Vector3d(0, 1, 0), "front"},
                                                          {Eigen::Vector3d(-1, 0, 0), "left side"}};
  for (const auto& [forward, name] : dirs) {
    viz::Renderer r(viz::fit_camera(box, forward, Eigen::Vector3d::UnitZ(), 480, 560));
    r.draw_mesh(coloured, style);
    views.push_back(viz::with_caption(r.image(), name));
  }
  views.push_back(viz::colorbar(lo, hi, "skin thickness (mm)", viz::Colormap::Viridis, 480));
  return viz::hstack(views);
}

}  // namespace

void register_anatomy_command(CLI::App& app, CliContext& ctx) {
  auto* sub = app.add_subcommand(
      "anatomy", "CT anatomy: skin and skull surfaces, skull exosurface, skin thickness, prismatic elements");
  auto a = std::make_shared<AnatomyArgs>();
  sub->add_option("VOLUME", a->volume, "CT volume: DICOM folder, .nii/.nii.gz, .nrrd, .mha/.mhd or .inr")->required();
  sub->add_option("-o,--output", a->output, "Output folder")->required();
  sub->add_option("--face", a->face,
                  "Face mesh in the volume's patient coordinates (default: the skin isosurface at 4 mm voxels)");
  sub->add_option("--skin-iso", a->skin_iso, "Skin iso-value (default: from the histogram)");
  sub->add_option("--bone-iso", a->bone_iso, "Bone iso-value (default: from the histogram)");
  sub->add_option("--fillmask", a->fillmask, "Fill mask PNG (black: bridge by membrane), range-map sized");
  sub->add_option("--discardmask", a->discardmask, "Discard mask PNG (black: drop), range-map sized");
  sub->add_option("--rows", a->rows, "Range map planes along the axis")->check(CLI::Range(8, 4096));
  sub->add_option("--columns", a->columns, "Range map rays per plane")->check(CLI::Range(8, 4096));
  sub->callback([&ctx, a] {
    run_guarded(ctx, [&] {
      const Volume volume = io::read_volume(a->volume);
      anatomy::CtAnatomyOptions o;
      o.skin_iso = a->skin_iso;
      o.bone_iso = a->bone_iso;
      o.range_rows = a->rows;
      o.range_columns = a->columns;
      o.threads = ctx.global.threads;
      o.reporter = ctx.reporter.get();
      if (!a->fillmask.empty()) o.fill_mask = anatomy::read_mask_png(a->fillmask, a->rows, a->columns);
      if (!a->discardmask.empty()) o.discard_mask = anatomy::read_mask_png(a->discardmask, a->rows, a->columns);
      std::optional<TriMesh> face;
      if (!a->face.empty()) face = io::read_mesh(a->face);
      const anatomy::CtAnatomyResult r = anatomy::build_ct_anatomy(volume, face ? &*face : nullptr, {}, o);

      // Everything is computed: now write (each file atomically).
      const std::filesystem::path out(a->output);
      std::filesystem::create_directories(out);
      io::WriteOptions wo;
      wo.write_normals = false;
      io::write_mesh(r.skin, out / "skin.ply", wo);
      io::write_mesh(r.skull, out / "skull.ply", wo);
      io::write_mesh(r.exosurface, out / "exosurface.ply", wo);
      anatomy::write_range_map_png(r.membrane.r, out / "range_map.png");
      anatomy::write_range_map_png(r.range_map.r, out / "range_map_raw.png");
      anatomy::write_mask_png(r.masks.fill, out / "fillmask.png");
      anatomy::write_mask_png(r.masks.discard, out / "discardmask.png");
      TriMesh thick = r.face;
      thick.vertex_scalars["thickness"] = r.prisms.thickness;
      io::write_mesh(thick, out / "thickness.ply", wo);
      const double lo = 0.0, hi = std::max(1.0, r.thickness.max);
      viz::write_png(thickness_picture(r.face, r.prisms.thickness, lo, hi), out / "thickness.png");
      io::write_vtu(out / "prisms.vtu", anatomy::prism_grid(r.prisms.prisms, r.prisms.thickness));

      nlohmann::json j;
      j["volume"] = a->volume;
      j["dims"] = volume.dims;
      j["spacing_mm"] = {volume.spacing[0], volume.spacing[1], volume.spacing[2]};
      j["coordinates"] = "LPS patient coordinates, millimetres";
      j["iso"] = {{"skin", r.skin_iso},
                  {"bone", r.bone_iso},
                  {"automatic_skin", std::isnan(a->skin_iso)},
                  {"automatic_bone", std::isnan(a->bone_iso)}};
      if (std::isnan(a->skin_iso) || std::isnan(a->bone_iso))
        j["histogram_modes"] = {{"air", r.histogram.air_mode},
                                {"soft_tissue", r.histogram.soft_tissue_mode},
                                {"bone", r.histogram.bone_mode}};
      j["triangles"] = {{"skin", r.skin.num_faces()},
                        {"skull", r.skull.num_faces()},
                        {"exosurface", r.exosurface.num_faces()},
                        {"face", r.face.num_faces()}};
      j["face_mesh"] = r.face_given ? a->face : "skin isosurface at 4 mm voxels";
      j["skull_axis"] = {{"origin", {r.axis.frame.origin.x(), r.axis.frame.origin.y(), r.axis.frame.origin.z()}},
                         {"up", {r.axis.frame.up.x(), r.axis.frame.up.y(), r.axis.frame.up.z()}},
                         {"front", {r.axis.frame.front.x(), r.axis.frame.front.y(), r.axis.frame.front.z()}},
                         {"from_principal_axes", r.axis.from_principal_axes},
                         {"tilt_degrees", r.axis.tilt_degrees}};
      j["range_map"] = {{"rows", r.range_map.rows},
                        {"columns", r.range_map.columns},
                        {"hits", r.range_map.hits},
                        {"bvh_build_seconds", r.range_map.build_seconds},
                        {"cast_seconds", r.range_map.cast_seconds},
                        {"fill_pixels", r.masks.fill_pixels()},
                        {"discard_pixels", r.masks.discard_pixels()},
                        {"masks", r.masks_automatic ? "automatic" : "given"},
                        {"membrane_unknowns", r.membrane.unknowns},
                        {"membrane_seconds", r.membrane.seconds}};
      const auto& t = r.thickness;
      j["thickness_mm"] = {{"mean", t.mean},
                           {"median", t.median},
                           {"min", t.min},
                           {"max", t.max},
                           {"measured", t.measured},
                           {"flagged", t.flagged},
                           {"missed", t.missed},
                           {"back_facing", t.back_facing},
                           {"unreached", t.unreached},
                           {"cast_seconds", t.cast_seconds}};
      j["prisms"] = {{"count", r.prisms.prisms.num_prisms()},
                     {"inverted_before", r.prisms.inverted_before},
                     {"inverted_after", r.prisms.inverted_after},
                     {"repair_iterations", r.prisms.iterations},
                     {"vertices_changed", r.prisms.vertices_changed},
                     {"max_thickness_change_mm", r.prisms.max_thickness_change},
                     {"max_direction_change_degrees", r.prisms.max_direction_change_degrees}};
      nlohmann::json steps = nlohmann::json::array();
      for (const auto& [name, s] : r.seconds) steps.push_back({{"step", name}, {"seconds", s}});
      j["seconds"] = steps;
      j["total_seconds"] = r.total_seconds;
      io::write_file_atomic(out / "metrics.json", j.dump(2) + "\n");

      std::ostringstream s;
      s << "iso-values: skin " << r.skin_iso << ", bone " << r.bone_iso << "\n"
        << "skin " << r.skin.num_faces() << " triangles, skull " << r.skull.num_faces() << ", exosurface "
        << r.exosurface.num_faces() << ", face " << r.face.num_faces() << "\n"
        << "thickness: mean " << t.mean << " mm, median " << t.median << " mm (" << t.measured << " measured, "
        << t.flagged + t.missed + t.back_facing << " interpolated)\n"
        << "prisms: " << r.prisms.prisms.num_prisms() << ", inverted " << r.prisms.inverted_before << " -> "
        << r.prisms.inverted_after << "\n"
        << "total " << r.total_seconds << " s; outputs in " << out.string();
      say(ctx, s.str());
    });
  });
}

}  // namespace headforge::cli
