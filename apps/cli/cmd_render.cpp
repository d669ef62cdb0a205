// headforge render MESH -o PNG [--views LIST] [--size N] [--wireframe]
// [--focus X,Y,Z --radius R]: shaded orthographic renders of any mesh (or
// point cloud) side by side, to look at a result without a 3D viewer.
#include <cmath>
#include <cstdlib>
#include <optional>
#include <sstream>

#include "cli_common.h"
#include "headforge/core/errors.h"
#include "headforge/core/geometry.h"
#include "headforge/io/file_util.h"
#include "headforge/io/mesh_io.h"
#include "headforge/viz/image.h"
#include "headforge/viz/render.h"

namespace headforge::cli {

namespace {
struct RenderArgs {
  std::string input, output, views = "front,left,three-quarter-right", focus;
  int size = 512;
  double radius = 0.0;
  bool wireframe = false;
};

std::optional<viz::View> parse_view(const std::string& s) {
  if (s == "front") return viz::View::Front;
  if (s == "back") return viz::View::Back;
  if (s == "left") return viz::View::Left;
  if (s == "right") return viz::View::Right;
  if (s == "top") return viz::View::Top;
  if (s == "bottom") return viz::View::Bottom;
  if (s == "three-quarter-left") return viz::View::ThreeQuarterLeft;
  if (s == "three-quarter-right") return viz::View::ThreeQuarterRight;
  return std::nullopt;
}

std::vector<std::string> split_commas(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

std::optional<Eigen::Vector3d> parse_point(const std::string& s) {
  const auto parts = split_commas(s);
  if (parts.size() != 3) return std::nullopt;
  Eigen::Vector3d f;
  for (int i = 0; i < 3; ++i) {
    char* end = nullptr;
    f[i] = std::strtod(parts[i].c_str(), &end);
    if (end == parts[i].c_str() || *end != '\0' || !std::isfinite(f[i])) return std::nullopt;
  }
  return f;
}
}  // namespace

void register_render_command(CLI::App& app, CliContext& ctx) {
  auto* sub = app.add_subcommand("render", "Shaded orthographic renders of a mesh or point cloud as one PNG");
  auto a = std::make_shared<RenderArgs>();
  sub->add_option("MESH", a->input, "Mesh or point cloud (.ply .obj .off .stl .xyz ...)")->required();
  sub->add_option("-o,--output", a->output, "PNG image")->required();
  sub->add_option("--views", a->views,
                  "Comma-separated views in headforge's head frame (+Y up, +Z face): front, back, left, right, top, "
                  "bottom, three-quarter-left, three-quarter-right")
      ->capture_default_str()
      ->check([](const std::string& text) {
        const auto list = split_commas(text);
        if (list.empty()) return std::string("--views lists no view");
        for (const std::string& v : list)
          if (!parse_view(v))
            return "unknown view '" + v +
                   "' (front, back, left, right, top, bottom, three-quarter-left, three-quarter-right)";
        return std::string();
      });
  sub->add_option("--size", a->size, "Pixels per view (square)")->capture_default_str()->check(CLI::Range(64, 4096));
  sub->add_flag("--wireframe", a->wireframe, "Draw the edges over the shading");
  auto* focus = sub->add_option("--focus", a->focus, "Frame the views around this point X,Y,Z (with --radius)")
                    ->check([](const std::string& text) {
                      return parse_point(text) ? std::string()
                                               : "expected three comma-separated numbers X,Y,Z, got '" + text + "'";
                    });
  auto* radius = sub->add_option("--radius", a->radius, "Half-size of the framed region around --focus")
                     ->check(CLI::PositiveNumber);
  focus->needs(radius);
  radius->needs(focus);
  sub->callback([&ctx, a] {
    run_guarded(ctx, [&] {
      std::vector<viz::View> views;
      for (const std::string& v : split_commas(a->views)) views.push_back(*parse_view(v));
      const std::optional<Eigen::Vector3d> focus = a->focus.empty() ? std::nullopt : parse_point(a->focus);
      const std::string name = io::display_name(a->input);
      const TriMesh mesh = io::read_mesh(a->input);
      if (mesh.num_vertices() == 0) throw InvalidInput(name + " has no vertices to render");
      if (!mesh.V.allFinite()) throw InvalidInput(name + " has non-finite vertex coordinates");
      Aabb box = bounding_box(mesh.V);
      if (focus) {
        box = Aabb();
        box.extend(*focus - Eigen::Vector3d::Constant(a->radius));
        box.extend(*focus + Eigen::Vector3d::Constant(a->radius));
      }
      viz::MeshStyle style;
      style.wireframe = a->wireframe;
      if (mesh.has_colors()) style.vertex_colors = mesh.C;
      viz::Image sheet(a->size * static_cast<int>(views.size()), a->size, viz::kWhite);
      for (size_t i = 0; i < views.size(); ++i) {
        const Eigen::Vector3d up = (views[i] == viz::View::Top || views[i] == viz::View::Bottom)
                                       ? Eigen::Vector3d(0, 0, -1)
                                       : Eigen::Vector3d::UnitY();
        viz::Renderer r(viz::fit_camera(box, viz::view_forward(views[i]), up, a->size, a->size));
        if (mesh.num_faces() > 0)
          r.draw_mesh(mesh, style);
        else
          r.draw_points(mesh.V, viz::Rgb{90, 90, 90}, 1.2);
        sheet.paste(r.image(), a->size * static_cast<int>(i), 0);
      }
      viz::write_png(sheet, a->output);
      say(ctx, "rendered " + name + " (" + std::to_string(mesh.num_vertices()) + " V, " +
                   std::to_string(mesh.num_faces()) + " T) -> " + io::display_name(a->output));
    });
  });
}

}  // namespace headforge::cli
