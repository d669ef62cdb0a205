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
#include "headforge/fit/fit_scan.h"
#include "headforge/generic/generic_head.h"
#include "headforge/io/file_util.h"
#include "headforge/io/mesh_io.h"
#include "headforge/io/volume_io.h"
#include "headforge/io/vtu.h"
#include "headforge/subdiv/hierarchy.h"
#include "headforge/subdiv/hierarchy_io.h"
#include "headforge/viz/colormap.h"
#include "headforge/viz/render.h"

namespace headforge::cli {
namespace {

struct AnatomyArgs {
  std::string volume, output, face, generic, fillmask, discardmask;
  bool isosurface_face = false, no_snap = false, no_refine = false;
  int refine_rounds = 16;
  int face_levels = 2;
  double skin_iso = std::nan(""), bone_iso = std::nan("");
  int rows = 128, columns = 256;
};

/// Front and side views (patient LPS frame: face towards −y, +z superior)
/// of a mesh coloured by a per-vertex value (NaN: grey), with a colour bar.
viz::Image heat_picture(const TriMesh& face, const Eigen::VectorXd& t, double lo, double hi, const std::string& label) {
  TriMesh coloured = face;
  coloured.C.resize(face.num_vertices(), 3);
  for (int v = 0; v < face.num_vertices(); ++v) {
    if (std::isnan(t[v])) {
      coloured.C.row(v) << 0.6, 0.6, 0.6;
      continue;
    }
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
  views.push_back(viz::colorbar(lo, hi, label, viz::Colormap::Viridis, 480));
  return viz::hstack(views);
}

/// The face given with --face: a `headforge fit` output folder (the level
/// `wanted` of its hierarchy.hfh, or fewer when it has fewer; control.ply
/// alone is level 0) or a mesh in the generic head's topology (its level
/// from the triangle count: the control mesh's times 4^level). Sets `level`.
TriMesh read_generic_topology_face(const std::string& path, const generic::GenericHead& head, int wanted, int& level) {
  const std::filesystem::path p(path);
  if (std::filesystem::is_directory(p)) {
    if (std::filesystem::exists(p / "hierarchy.hfh")) {
      const subdiv::Hierarchy h = subdiv::read_hierarchy(p / "hierarchy.hfh");
      if (h.F0 != head.control.F)
        throw InvalidInput((p / "hierarchy.hfh").string() + " is not a hierarchy of the generic head's control mesh");
      level = std::min(wanted, h.levels());
      return subdiv::hierarchy_level_mesh(h, level);
    }
    if (!std::filesystem::exists(p / "control.ply"))
      throw InvalidInput(path + " is neither a mesh nor a headforge fit folder (no control.ply or hierarchy.hfh in it)");
    level = 0;
    TriMesh m = io::read_mesh(p / "control.ply");
    if (m.F != head.control.F)
      throw InvalidInput((p / "control.ply").string() + " is not in the generic head's topology");
    return m;
  }
  TriMesh m = io::read_mesh(p);
  long long expected = head.control.num_faces();
  for (level = 0; level <= 3; ++level, expected *= 4)
    if (m.num_faces() == expected) return m;  // the faces themselves are compared in build_ct_anatomy
  throw InvalidInput(path + " is not in the generic head's topology (" + std::to_string(m.num_faces()) +
                     " triangles; the control mesh has " + std::to_string(head.control.num_faces()) +
                     " and each subdivision level 4 times as many)");
}

/// The face mesh against the outer skin (anatomy/face_refine.h says which
/// vertices are compared).
nlohmann::json distance_json(const anatomy::FaceSkinDistance& d) {
  nlohmann::json regions = nlohmann::json::object();
  for (const auto& g : d.regions)
    regions[g.name] = {{"isd", g.isd},
                       {"face_to_skin_mean", g.face_to_skin_mean},
                       {"skin_to_face_mean", g.skin_to_face_mean},
                       {"face_vertices", g.face_vertices},
                       {"skin_vertices", g.skin_vertices}};
  return {{"isd", d.isd},
          {"face_to_skin_mean", d.face_to_skin.mean},
          {"face_to_skin_rms", d.face_to_skin.rms},
          {"face_to_skin_max", d.face_to_skin.max},
          {"face_vertices_compared", d.face_to_skin.count},
          {"face_vertices_beyond_volume", d.face_excluded},
          {"skin_to_face_mean", d.skin_to_face.mean},
          {"skin_to_face_rms", d.skin_to_face.rms},
          {"skin_to_face_max", d.skin_to_face.max},
          {"skin_vertices_compared", d.skin_to_face.count},
          {"skin_vertices_beyond_face_boundary", d.skin_excluded},
          {"skin_share_beyond_1mm", d.skin_beyond_1mm},
          {"skin_share_beyond_2mm", d.skin_beyond_2mm},
          {"skin_share_beyond_5mm", d.skin_beyond_5mm},
          {"regions", regions},
          {"compared", "face-mesh vertices to the outer skin (not beyond the volume's cut) and outer-skin vertices "
                       "to the face mesh (not beyond its boundary)"}};
}

}  // namespace

void register_anatomy_command(CLI::App& app, CliContext& ctx) {
  auto* sub = app.add_subcommand(
      "anatomy", "CT anatomy: skin and skull surfaces, skull exosurface, skin thickness, prismatic elements");
  auto a = std::make_shared<AnatomyArgs>();
  sub->add_option("VOLUME", a->volume, "CT volume: DICOM folder, .nii/.nii.gz, .nrrd, .mha/.mhd or .inr")->required();
  sub->add_option("-o,--output", a->output, "Output folder")->required();
  sub->add_option("--face", a->face,
                  "Face in the generic head's topology: a 'headforge fit' output folder or a mesh (control mesh or a "
                  "subdivision level), registered to the CT by the landmarks of the generic head fitted to the skin "
                  "(default: that fitted head itself)");
  sub->add_option("--generic", a->generic, "Generic head folder to fit (control_mesh.ply + annotations.json)");
  sub->add_option("--face-levels", a->face_levels, "Hierarchy level of the fitted generic head used as the face mesh")
      ->check(CLI::Range(0, 3))
      ->capture_default_str();
  sub->add_flag("--no-refine", a->no_refine, "Keep the fitted face mesh as the fit left it (no refinement onto the skin)");
  sub->add_option("--refine-rounds", a->refine_rounds, "Rounds of the face mesh's refinement onto the skin")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  sub->add_flag("--no-snap", a->no_snap, "Keep the fitted face mesh off the skin (no closest-point snap)");
  sub->add_flag("--isosurface-face", a->isosurface_face,
                "Use the skin isosurface at 4 mm voxels as the face mesh instead of the fitted generic head");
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
      if (!a->face.empty() && a->isosurface_face)
        throw InvalidInput("--face and --isosurface-face exclude each other");
      std::optional<TriMesh> face;
      std::optional<generic::GenericHead> head;
      if (!a->isosurface_face) {
        head = a->generic.empty() ? generic::load_generic_head() : generic::load_generic_head(a->generic);
        o.generic_head = &*head;
        o.face_fit.levels = a->face_levels;
        if (!a->face.empty()) {
          face = read_generic_topology_face(a->face, *head, a->face_levels, o.face_fit.levels);
          o.generic_topology_face = &*face;
        }
        o.snap_face_to_skin = !a->no_snap;
        o.refine_face = !a->no_refine;
        o.refine.rounds = a->refine_rounds;
      }
      anatomy::CtAnatomyResult r;
      try {
        r = anatomy::build_ct_anatomy(volume, nullptr, {}, o);
      } catch (const InvalidInput& e) {
        if (a->face.empty() || std::string(e.what()).rfind("the given face mesh", 0) != 0) throw;
        throw InvalidInput(a->face + ": " + e.what());
      }

      // Everything is computed: now write (each file atomically).
      const std::filesystem::path out(a->output);
      std::filesystem::create_directories(out);
      io::WriteOptions wo;
      wo.write_normals = false;
      {
        TriMesh outer = r.skin;  // the skin with a per-vertex 0/1 "outer" property
        Eigen::VectorXd flag(r.skin.num_vertices());
        for (int v = 0; v < r.skin.num_vertices(); ++v) flag[v] = r.outer_skin.outer[static_cast<size_t>(v)];
        outer.vertex_scalars["outer"] = flag;
        io::write_mesh(outer, out / "skin.ply", wo);
      }
      io::write_mesh(r.skull, out / "skull.ply", wo);
      io::write_mesh(r.exosurface, out / "exosurface.ply", wo);
      anatomy::write_range_map_png(r.membrane.r, out / "range_map.png");
      anatomy::write_range_map_png(r.range_map.r, out / "range_map_raw.png");
      anatomy::write_mask_png(r.masks.fill, out / "fillmask.png");
      anatomy::write_mask_png(r.masks.discard, out / "discardmask.png");
      io::write_mesh(r.face, out / "face.ply", wo);
      if (r.face_fit) {
        // The fitted surface beside the skin samples it was fitted to, in the head's frame.
        PointCloud scan;
        scan.P.resize(r.outer_skin.outer_count, 3);
        for (int v = 0, i = 0; v < r.skin.num_vertices(); ++v)
          if (r.outer_skin.outer[static_cast<size_t>(v)]) scan.P.row(i++) = r.skin.V.row(v);
        viz::write_png(fit::fit_preview(r.face, scan, r.face_fit->fit), out / "face_fit.png");
      }
      TriMesh thick = r.face;
      thick.vertex_scalars["thickness"] = r.prisms.thickness;
      if (r.tissue_levels) {
        // Soft-tissue depth to the first bone in the volume (NaN: none found).
        thick.vertex_scalars["tissue_depth"] = r.tissue_depth.depth;
        thick.vertex_scalars["skin_offset"] = r.tissue_depth.skin_offset;
      }
      io::write_mesh(thick, out / "thickness.ply", wo);
      const double lo = 0.0, hi = std::max(1.0, r.thickness.max);
      viz::write_png(heat_picture(r.face, r.prisms.thickness, lo, hi, "skin thickness (mm)"), out / "thickness.png");
      if (r.tissue_levels)  // grey: no bone found (air before it, none within reach, no skin)
        viz::write_png(heat_picture(r.face, r.tissue_depth.depth, lo, hi, "soft-tissue depth to bone (mm)"),
                       out / "tissue_depth.png");
      {
        // The outer skin coloured by its distance to the face mesh (grey: not compared).
        Eigen::VectorXd d = Eigen::VectorXd::Constant(r.skin.num_vertices(), std::nan(""));
        for (size_t i = 0; i < r.outer_surface.vertices.size(); ++i)
          d[r.outer_surface.vertices[i]] = r.face_to_skin.skin_to_face_per_vertex[static_cast<Eigen::Index>(i)];
        TriMesh outer = r.skin;
        outer.F = r.outer_surface.mesh.F;
        viz::write_png(heat_picture(outer, d, 0.0, 5.0, "outer skin to face mesh (mm)"), out / "skin_to_face.png");
      }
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
      j["face_mesh"] = r.face_given ? a->face
                       : r.face_fit ? "generic head fitted to the skin isosurface, level " +
                                          std::to_string(r.face_fit->level)
                                    : "skin isosurface at 4 mm voxels";
      j["face_to_skin_mm"] = distance_json(r.face_to_skin);
      if (r.face_to_skin_fitted) j["face_to_skin_mm"]["as_fitted"] = distance_json(*r.face_to_skin_fitted);
      if (r.refine) {
        nlohmann::json rounds = nlohmann::json::array();
        for (const auto& rd : r.refine->rounds)
          rounds.push_back({{"stiffness", rd.stiffness},
                            {"face_matches", rd.face_matches},
                            {"skin_matches", rd.skin_matches},
                            {"face_to_skin_mean", rd.face_to_skin_mean},
                            {"skin_to_face_mean", rd.skin_to_face_mean}});
        j["face_refinement"] = {{"rounds", rounds},
                                {"mean_move_mm", r.refine->mean_move},
                                {"max_move_mm", r.refine->max_move},
                                {"input_creases", r.refine->creases},
                                {"crease_vertices_smoothed", r.refine->crease_vertices},
                                {"solver_iterations", r.refine->solver_iterations},
                                {"match_seconds", r.refine->match_seconds},
                                {"solve_seconds", r.refine->solve_seconds},
                                {"seconds", r.refine->seconds}};
      }
      if (r.face_fit)
        j["face_snap_and_unfold"] = {{"snapped_vertices", r.snap ? r.snap->num_moved : 0},
                                     {"snap_mean_move_mm", r.snap ? r.snap->mean_displacement : 0.0},
                                     {"folded_vertices_before_unfold", r.unfold.folded_before},
                                     {"folded_vertices_after_smoothing", r.unfold.folded_after_smoothing},
                                     {"folded_vertices_after_unfold", r.unfold.folded_after},
                                     {"unfold_vertices_placed", r.unfold.vertices_placed},
                                     {"unfold_placement_rounds", r.unfold.placement_rounds},
                                     {"folded_without_kernel", r.unfold.folded_without_kernel},
                                     {"unfold_vertices_moved", r.unfold.vertices_moved},
                                     {"unfold_max_move_mm", r.unfold.max_move}};
      if (r.face_registration) {
        const auto& fr = *r.face_registration;
        j["face_registration"] = {{"model", "similarity"},
                                  {"landmarks", static_cast<int>(fr.residuals.size())},
                                  {"scale", fr.scale},
                                  {"rms_mm", fr.rms},
                                  {"max_residual_mm", fr.max_residual}};
      }
      if (r.face_fit) {
        const auto& ff = *r.face_fit;
        nlohmann::json stages = nlohmann::json::array();
        for (const auto& st : ff.fit.stages)
          stages.push_back({{"stage", st.name}, {"mean", st.mean}, {"max", st.max}, {"seconds", st.seconds}});
        j["face_fit"] = {{"scan_points", ff.scan_points},
                         {"level", ff.level},
                         {"vertices", ff.face.num_vertices()},
                         {"flagged_vertices", ff.flagged},
                         {"xor_score", ff.fit.initial.xor_score},
                         {"stages", stages},
                         {"seconds", ff.seconds},
                         {"warnings", ff.fit.warnings}};
        nlohmann::json lt = nlohmann::json::object();
        for (size_t i = 0; i < r.landmark_thickness.size(); ++i) {
          const anatomy::FaceLandmark& lm = ff.landmarks[i];
          const anatomy::LandmarkThickness& t = r.landmark_thickness[i];
          lt[lm.name] = {{"thickness", t.thickness},
                         {"measured_corners", t.measured_corners},
                         {"over_membrane", t.over_membrane},
                         {"position", {lm.position.x(), lm.position.y(), lm.position.z()}}};
          if (r.tissue_levels) {
            // null (NaN) when the search met no bone.
            lt[lm.name]["tissue_depth"] = t.tissue.depth;
            lt[lm.name]["tissue_depth_end"] = anatomy::to_string(t.tissue.end);
            lt[lm.name]["skin_offset"] = t.tissue.skin_offset;
            lt[lm.name]["bone_value"] = t.tissue.bone_value;
            lt[lm.name]["ray_max_value"] = t.tissue.max_value;
            lt[lm.name]["ray_max_value_depth"] = t.tissue.max_value_depth;
            if (!t.tissue.profile.empty()) {
              nlohmann::json prof = nlohmann::json::array();
              for (const auto& [depth, value] : t.tissue.profile) prof.push_back({depth, value});
              lt[lm.name]["profile_depth_value"] = prof;
            }
          }
        }
        j["landmark_thickness_mm"] = lt;
      }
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
      if (r.tissue_levels) {
        const auto& d = r.tissue_depth;
        const auto& l = *r.tissue_levels;
        j["tissue_depth_mm"] = {
            {"what", "skin to the first bone along the inward normal, sampled in the volume (thin bone included)"},
            {"levels",
             {{"skin_iso", l.skin_iso},
              {"soft_tissue_mode", l.soft_tissue},
              {"soft_tissue_sigma", l.soft_sigma},
              {"thin_bone", l.thin_bone},
              {"bone_iso", l.bone_iso}}},
            {"mean", d.mean},
            {"median", d.median},
            {"bone", d.bone},
            {"thin_bone", d.thin_bone},
            {"air_before_bone", d.air_before_bone},
            {"no_bone", d.no_bone},
            {"no_skin", d.no_skin},
            {"seconds", d.seconds}};
      }
      j["prisms"] = {{"count", r.prisms.prisms.num_prisms()},
                     {"inverted_before", r.prisms.inverted_before},
                     {"directions_turned", r.prisms.directions_turned},
                     {"inverted_after_turning", r.prisms.inverted_after_turning},
                     {"inverted_after_smoothing", r.prisms.inverted_after_smoothing},
                     {"inverted_after", r.prisms.inverted_after},
                     {"degenerate_outer_triangles", r.prisms.degenerate_outer},
                     {"repair_iterations", r.prisms.iterations},
                     {"shrink_rounds", r.prisms.shrink_rounds},
                     {"vertices_changed", r.prisms.vertices_changed},
                     {"vertices_shrunk", r.prisms.vertices_shrunk},
                     {"max_thickness_change_mm", r.prisms.max_thickness_change},
                     {"mean_thickness_change_mm", r.prisms.mean_thickness_change},
                     {"max_direction_change_degrees", r.prisms.max_direction_change_degrees},
                     {"min_thickness_mm", r.prisms.min_thickness},
                     {"vertices_thinned_below_a_tenth", r.prisms.thinned_below_tenth}};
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
        << (r.tissue_levels ? "soft-tissue depth to bone: median " + std::to_string(r.tissue_depth.median) + " mm (" +
                                  std::to_string(r.tissue_depth.bone + r.tissue_depth.thin_bone) + " vertices, " +
                                  std::to_string(r.tissue_depth.thin_bone) + " on thin bone)\n"
                            : std::string())
        << "prisms: " << r.prisms.prisms.num_prisms() << ", inverted " << r.prisms.inverted_before << " -> "
        << r.prisms.inverted_after << "\n"
        << "total " << r.total_seconds << " s; outputs in " << out.string();
      say(ctx, s.str());
    });
  });
}

}  // namespace headforge::cli
