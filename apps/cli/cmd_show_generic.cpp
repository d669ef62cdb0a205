// headforge show-generic [--generic DIR] -o DIR: pictures of the generic head
// and its annotations (regions, wireframe, landmarks, feature boxes, binding
// edges, texture seam, clipping planes), for checking them by eye.
#include <nlohmann/json.hpp>

#include <algorithm>
#include <filesystem>
#include <sstream>

#include "cli_common.h"
#include "headforge/core/mesh_index.h"
#include "headforge/generic/generic_head.h"
#include "headforge/io/file_util.h"
#include "headforge/viz/render.h"

namespace headforge::cli {

namespace {

struct ShowGenericArgs {
  std::string generic;
  std::string output = "generic-out";
  std::string json;
  int size = 900;
};

using generic::GenericHead;
using Vec3 = Eigen::Vector3d;

struct RegionColor {
  const char* name;
  viz::Rgb color;
};
// Later entries paint over earlier ones (sub-regions over the partition).
const RegionColor kRegionColors[] = {
    {"scalp", {150, 120, 95}},   {"face", {235, 205, 180}},   {"neck", {170, 180, 200}},
    {"ears", {240, 160, 90}},    {"forehead", {240, 225, 120}}, {"lower_jaw", {175, 215, 160}},
    {"lips", {225, 90, 100}},    {"nostrils", {190, 80, 200}}, {"eyes", {110, 160, 235}},
};

RowMatX3d region_colors(const GenericHead& head) {
  RowMatX3d C = RowMatX3d::Constant(head.control.num_vertices(), 3, 0.85);
  for (const auto& rc : kRegionColors)
    if (const auto* r = head.annotations.find_region(rc.name))
      for (int v : r->vertices) C.row(v) << rc.color.r / 255.0, rc.color.g / 255.0, rc.color.b / 255.0;
  return C;
}

void draw_box(viz::Renderer& r, const generic::FeatureBox& b, viz::Rgb color) {
  auto corner = [&](int c) {
    Vec3 t;
    for (int k = 0; k < 3; ++k) t(k) = ((c >> k) & 1 ? 1.0 : -1.0) * b.half_extent(k);
    return Vec3(b.center + b.axes * t);
  };
  for (int c = 0; c < 8; ++c)
    for (int k = 0; k < 3; ++k)
      if (!((c >> k) & 1)) r.draw_segment(corner(c), corner(c | (1 << k)), color, 1.5);
}

struct Scene {
  const GenericHead& head;
  RowMatX3d colors;
  MeshIndex index;
};

/// One view: regions + wireframe, boxes, binding edges, seam, landmarks.
viz::Image render_view(const Scene& s, const viz::Camera& cam, const std::string& caption, bool label_names,
                       const std::vector<std::string>& only_landmarks = {}) {
  const TriMesh& m = s.head.control;
  const generic::Annotations& a = s.head.annotations;
  viz::Renderer r(cam);
  viz::MeshStyle style;
  style.vertex_colors = s.colors;
  style.wireframe = true;
  style.wire_alpha = 0.35;
  r.draw_mesh(m, style);
  const double tol = 1.5;  // mm: lines and points on the surface stay visible through rasterisation depth noise
  for (const auto& e : a.binding_edges)
    r.draw_segment(m.V.row(e.a).transpose(), m.V.row(e.b).transpose(), e.is_virtual ? viz::kBlue : viz::kGreen,
                   e.is_virtual ? 2.0 : 2.5, e.is_virtual ? 3 * tol : tol);
  for (size_t i = 0; i + 1 < a.texture_seam.size(); ++i)
    r.draw_segment(m.V.row(a.texture_seam[i]).transpose(), m.V.row(a.texture_seam[i + 1]).transpose(),
                   viz::kMagenta, 3.0, tol);
  for (const auto& b : a.feature_boxes) draw_box(r, b, viz::kRed);
  const Vec3 toward_viewer = -cam.forward.normalized();
  for (const auto& l : a.landmarks) {
    if (!only_landmarks.empty() && std::find(only_landmarks.begin(), only_landmarks.end(), l.name) ==
                                       only_landmarks.end())
      continue;
    // Labelled when nothing of the mesh lies between the point and the viewer.
    Ray ray;
    ray.origin = l.position;
    ray.direction = toward_viewer;
    ray.tnear = 0.5;  // mm: leaves the point's own triangles
    const bool facing = !s.index.first_hit(ray).hit();
    RowMatX3d p(1, 3);
    p.row(0) = l.position.transpose();
    const viz::Rgb c = l.side == generic::Side::Midline ? viz::kBlack : viz::Rgb{200, 150, 0};
    r.draw_points(p, c, 3.5, tol);
    if (facing) r.draw_label(l.position, label_names ? l.name : std::to_string(l.id), viz::kBlack, 1);
  }
  return viz::with_caption(r.image(), caption, 2);
}

viz::Image legend(const GenericHead& head) {
  const generic::Annotations& a = head.annotations;
  const int rows = int(a.landmarks.size() + 1) / 2;
  viz::Image img(760, 40 + 12 * rows + 30 * 7 + 120);
  int y = 10;
  img.draw_text(10, y, "regions", viz::kBlack, 2);
  y += 24;
  for (const auto& rc : kRegionColors) {
    img.fill_rect(10, y, 30, y + 14, rc.color);
    const auto* r = a.find_region(rc.name);
    img.draw_text(40, y + 3, std::string(rc.name) + " (" + std::to_string(r ? r->vertices.size() : 0) + " vertices)",
                  viz::kBlack, 1);
    y += 20;
  }
  y += 6;
  img.draw_line(10, y + 5, 30, y + 5, viz::kGreen, 2.5);
  img.draw_text(40, y + 2, "binding edge (mesh)", viz::kBlack, 1);
  img.draw_line(200, y + 5, 220, y + 5, viz::kBlue, 2.0);
  img.draw_text(230, y + 2, "virtual binding edge (lips)", viz::kBlack, 1);
  img.draw_line(430, y + 5, 450, y + 5, viz::kMagenta, 3.0);
  img.draw_text(460, y + 2, "texture seam", viz::kBlack, 1);
  img.draw_line(570, y + 5, 590, y + 5, viz::kRed, 1.5);
  img.draw_text(600, y + 2, "feature box", viz::kBlack, 1);
  y += 24;
  img.draw_text(10, y, "landmarks (feature id: name)", viz::kBlack, 2);
  y += 24;
  for (size_t i = 0; i < a.landmarks.size(); ++i) {
    const auto& l = a.landmarks[i];
    const int col = int(i) / rows, rr = int(i) % rows;
    img.draw_text(10 + col * 380, y + 12 * rr, std::to_string(l.id) + ": " + l.name, viz::kBlack, 1);
  }
  return img;
}

Aabb box_of_landmarks(const GenericHead& head, const std::vector<std::string>& names, double pad) {
  Aabb b;
  for (const auto& n : names) b.extend(head.annotations.find_landmark(n)->position);
  b.min.array() -= pad;
  b.max.array() += pad;
  return b;
}

}  // namespace

void register_show_generic_command(CLI::App& app, CliContext& ctx) {
  auto* sub = app.add_subcommand("show-generic", "Render the generic head with its annotations (PNG)");
  auto a = std::make_shared<ShowGenericArgs>();
  sub->add_option("--generic", a->generic, "Generic head folder (default: the bundled assets/generic_head)");
  sub->add_option("-o,--output", a->output, "Output folder for the PNG files")->capture_default_str();
  sub->add_option("--size", a->size, "Image size in pixels")->capture_default_str()->check(CLI::Range(200, 4000));
  sub->add_option("--json", a->json, "Also write a summary as JSON to this file");
  sub->callback([&ctx, a] {
    run_guarded(ctx, [&] {
      const std::filesystem::path dir =
          a->generic.empty() ? generic::default_generic_head_dir() : std::filesystem::path(a->generic);
      const GenericHead head = generic::load_generic_head(dir);
      Scene scene{head, region_colors(head), MeshIndex(head.control)};
      const Aabb box = bounding_box(head.control.V);
      const Vec3 up = Vec3::UnitY();
      const int S = a->size;
      std::filesystem::create_directories(a->output);
      const std::filesystem::path out(a->output);
      std::vector<std::string> written;
      auto save = [&](const viz::Image& img, const std::string& name) {
        viz::write_png(img, out / name);
        written.push_back((out / name).string());
      };
      const struct {
        viz::View view;
        const char* file;
        const char* caption;
      } views[] = {{viz::View::Front, "front.png", "front"},
                   {viz::View::Left, "side_left.png", "left side"},
                   {viz::View::Back, "back.png", "back"},
                   {viz::View::ThreeQuarterLeft, "three_quarter_left.png", "three-quarter left"}};
      for (const auto& v : views) {
        const viz::Camera cam = viz::fit_camera(box, viz::view_forward(v.view), up, S, S);
        save(render_view(scene, cam, std::string("generic head: ") + v.caption + " (labels: feature ids)", false),
             v.file);
      }
      // Close-ups labelled with names: the face and the left ear.
      std::vector<std::string> face_names, ear_names;
      for (const auto& l : head.annotations.landmarks) {
        if (l.name.rfind("ear_", 0) == 0) {
          if (l.side == generic::Side::Left) ear_names.push_back(l.name);
        } else if (l.position.z() > 40.0) {
          face_names.push_back(l.name);
        }
      }
      {
        const viz::Camera cam =
            viz::fit_camera(box_of_landmarks(head, face_names, 8.0), viz::view_forward(viz::View::Front), up, S, S);
        save(render_view(scene, cam, "face landmarks", true, face_names), "face_front.png");
        const viz::Camera side = viz::fit_camera(box_of_landmarks(head, face_names, 8.0),
                                                 viz::view_forward(viz::View::Left), up, S, S);
        save(render_view(scene, side, "face profile landmarks", true, face_names), "face_profile.png");
      }
      if (const auto* eb = head.annotations.find_box("ear_left")) {
        Aabb b;
        b.extend(eb->center - eb->half_extent);
        b.extend(eb->center + eb->half_extent);
        const viz::Camera cam = viz::fit_camera(b, viz::view_forward(viz::View::Left), up, S, S);
        std::vector<std::string> names = ear_names;
        names.push_back("preauricular_left");
        names.push_back("zygion_left");
        save(render_view(scene, cam, "left ear: 14 feature points, box, binding edges", true, names), "ear_left.png");
      }
      save(legend(head), "legend.png");
      std::ostringstream msg;
      msg << "generic head " << io::display_name(dir) << ": " << head.control.num_vertices() << " vertices, "
          << head.control.num_faces() << " triangles, " << head.annotations.landmarks.size() << " landmarks; wrote "
          << written.size() << " images to " << io::display_name(out);
      say(ctx, msg.str());
      if (!a->json.empty()) {
        nlohmann::json j = {{"generic", dir.string()},
                            {"vertices", head.control.num_vertices()},
                            {"faces", head.control.num_faces()},
                            {"landmarks", head.annotations.landmarks.size()},
                            {"images", written}};
        io::write_file_atomic(a->json, j.dump(2) + "\n");
      }
    });
  });
}

}  // namespace headforge::cli
