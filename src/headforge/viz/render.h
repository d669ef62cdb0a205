#pragma once
// A software rasteriser for previews: orthographic views of meshes with
// z-buffered, headlight-shaded triangles, wireframes, points, segments and
// labels. Renders are for people to check results by eye; they need no GPU.
#include <limits>
#include <optional>
#include <string>

#include "headforge/core/mesh.h"
#include "headforge/viz/image.h"

namespace headforge::viz {

/// Orthographic camera. `forward` points from the viewer into the scene;
/// `up` is projected to the image's vertical.
struct Camera {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  Eigen::Vector3d forward = -Eigen::Vector3d::UnitZ();
  Eigen::Vector3d up = Eigen::Vector3d::UnitY();
  double pixels_per_unit = 1.0;
  int width = 512;
  int height = 512;
};

/// Named views of a head in headforge's frame (+Y up, +Z the face direction,
/// +X the subject's left).
enum class View { Front, Back, Left, Right, Top, Bottom, ThreeQuarterLeft, ThreeQuarterRight };

/// Direction the viewer looks along for a named view.
Eigen::Vector3d view_forward(View view);

/// A camera that frames the box `box` seen along `forward` in a width×height
/// image with a relative margin.
Camera fit_camera(const Aabb& box, const Eigen::Vector3d& forward, const Eigen::Vector3d& up, int width, int height,
                  double margin = 0.06);

struct MeshStyle {
  Rgb color{200, 180, 160};
  /// Per-vertex colours (#V×3 in [0,1]) used instead of `color` when set.
  std::optional<RowMatX3d> vertex_colors;
  bool shade = true;
  bool wireframe = false;
  Rgb wire_color{60, 60, 60};
  double wire_alpha = 0.5;
};

/// Accumulates drawing into one image with a shared depth buffer.
class Renderer {
 public:
  explicit Renderer(const Camera& camera, Rgb background = kWhite);

  /// Screen position (x right, y down, pixels) and depth along forward.
  Eigen::Vector3d project(const Eigen::Vector3d& p) const;

  void draw_mesh(const TriMesh& mesh, const MeshStyle& style = {});
  /// Points as discs; hidden ones (behind drawn surfaces by more than
  /// `depth_tolerance` units) are skipped unless depth_tolerance < 0.
  void draw_points(const RowMatX3d& points, Rgb color, double radius_px = 1.5, double depth_tolerance = -1,
                   const RowMatX3d* colors = nullptr);
  void draw_segment(const Eigen::Vector3d& a, const Eigen::Vector3d& b, Rgb color, double width_px = 1.5,
                    double depth_tolerance = -1);
  /// Text next to a 3D point (drawn on top).
  void draw_label(const Eigen::Vector3d& p, const std::string& text, Rgb color, int scale = 1);

  const Image& image() const { return image_; }
  Image& image() { return image_; }
  const Camera& camera() const { return camera_; }
  /// The depth buffer at pixel (x, y): depth along forward of the nearest
  /// drawn surface, +inf where nothing was drawn or outside the image.
  double depth(int x, int y) const {
    if (x < 0 || y < 0 || x >= camera_.width || y >= camera_.height) return std::numeric_limits<double>::infinity();
    return depth_[static_cast<size_t>(y) * camera_.width + x];
  }

 private:
  bool visible(const Eigen::Vector3d& screen, double tolerance) const;
  Camera camera_;
  Eigen::Vector3d right_, up_, forward_;
  Image image_;
  std::vector<double> depth_;
};

/// Convenience: one shaded render of a mesh from a named view.
Image render_mesh(const TriMesh& mesh, View view, int size = 512, const MeshStyle& style = {});

/// Adds a caption strip above an image.
Image with_caption(const Image& image, const std::string& caption, int scale = 2);

}  // namespace headforge::viz
