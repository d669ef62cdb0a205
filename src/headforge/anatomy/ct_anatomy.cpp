#include "headforge/anatomy/ct_anatomy.h"

#include <chrono>
#include <string>

#include "headforge/anatomy/marching_cubes.h"
#include "headforge/core/errors.h"
#include "headforge/core/geometry.h"

namespace headforge::anatomy {
namespace {

class StepTimer {
 public:
  StepTimer(CtAnatomyResult& result, Reporter* reporter) : result_(result), reporter_(reporter) {}
  void start(const std::string& name) {
    name_ = name;
    t0_ = std::chrono::steady_clock::now();
    if (reporter_) reporter_->message(name + " ...");
  }
  void stop() {
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
    result_.seconds.emplace_back(name_, s);
    result_.total_seconds += s;
  }

 private:
  CtAnatomyResult& result_;
  Reporter* reporter_;
  std::string name_;
  std::chrono::steady_clock::time_point t0_;
};

TriMesh isosurface(const Volume& volume, double iso, int smoothing, int threads, const char* what) {
  MarchingCubesOptions o;
  o.iso = iso;
  o.largest_component = true;
  o.smoothing_iterations = smoothing;
  o.threads = threads;
  MarchingCubesResult r = marching_cubes(volume, o);
  if (r.mesh.num_faces() == 0)
    throw ProcessingError(std::string("the ") + what + " iso-value " + std::to_string(iso) + " gives an empty surface");
  return std::move(r.mesh);
}

}  // namespace

CtAnatomyResult build_ct_anatomy(const Volume& volume, const TriMesh* face, const std::vector<std::uint8_t>& interpolate,
                                 const CtAnatomyOptions& options) {
  validate_volume(volume, "CT volume");
  CtAnatomyResult r;
  StepTimer timer(r, options.reporter);

  timer.start("iso-values");
  const bool need_histogram = std::isnan(options.skin_iso) || std::isnan(options.bone_iso);
  if (need_histogram) r.histogram = estimate_iso_values(volume);
  r.skin_iso = std::isnan(options.skin_iso) ? r.histogram.skin_iso : options.skin_iso;
  r.bone_iso = std::isnan(options.bone_iso) ? r.histogram.bone_iso : options.bone_iso;
  if (!(r.bone_iso > r.skin_iso))
    throw InvalidInput("the bone iso-value " + std::to_string(r.bone_iso) + " is not above the skin iso-value " +
                       std::to_string(r.skin_iso));
  timer.stop();

  timer.start("skin isosurface");
  r.skin = isosurface(volume, r.skin_iso, options.smoothing_iterations, options.threads, "skin");
  timer.stop();
  timer.start("skull isosurface");
  r.skull = isosurface(volume, r.bone_iso, options.smoothing_iterations, options.threads, "bone");
  timer.stop();

  timer.start("range map");
  r.axis = skull_axis(r.skull, options.axis);
  RangeMapOptions ro;
  ro.rows = options.range_rows;
  ro.columns = options.range_columns;
  ro.threads = options.threads;
  r.range_map = cylindrical_range_map(r.skull, r.axis.frame, ro);
  timer.stop();

  timer.start("masks and membrane");
  r.masks_automatic = !options.fill_mask || !options.discard_mask;
  if (r.masks_automatic) r.masks = automatic_masks(r.range_map, options.auto_masks);
  if (options.fill_mask) r.masks.fill = *options.fill_mask;
  if (options.discard_mask) r.masks.discard = *options.discard_mask;
  r.membrane = membrane_fill(r.range_map, r.masks.fill, r.masks.discard);
  r.exosurface = exosurface_mesh(r.range_map, r.membrane.r, r.masks.discard);
  if (r.exosurface.num_faces() == 0) throw ProcessingError("the skull exosurface is empty (everything discarded?)");
  timer.stop();

  timer.start("face mesh");
  if (face) {
    r.face = *face;
    r.face_given = true;
  } else {
    std::array<int, 3> f{};
    for (int a = 0; a < 3; ++a)
      f[a] = std::max(1, static_cast<int>(std::lround(options.default_face_spacing / volume.spacing[a])));
    r.face = isosurface(downsample(volume, f), r.skin_iso, options.smoothing_iterations, options.threads, "skin");
  }
  timer.stop();

  timer.start("skin thickness");
  SkinThicknessOptions to = options.thickness;
  if (to.threads == 0) to.threads = options.threads;
  r.thickness = skin_thickness(r.face, r.exosurface, interpolate, to);
  timer.stop();

  timer.start("prisms");
  r.prism_surface = r.face;
  if (options.prisms_over_measured_only) {
    const auto usable = [&](int v) {
      const ThicknessSource s = r.thickness.source[v];
      return s == ThicknessSource::Measured || s == ThicknessSource::Flagged;
    };
    for (int f = 0; f < r.face.num_faces(); ++f)
      if (usable(r.face.F(f, 0)) && usable(r.face.F(f, 1)) && usable(r.face.F(f, 2))) r.prism_faces.push_back(f);
    r.prism_surface.F.resize(static_cast<Eigen::Index>(r.prism_faces.size()), 3);
    for (size_t i = 0; i < r.prism_faces.size(); ++i)
      r.prism_surface.F.row(static_cast<Eigen::Index>(i)) = r.face.F.row(r.prism_faces[i]);
  } else {
    for (int f = 0; f < r.face.num_faces(); ++f) r.prism_faces.push_back(f);
  }
  if (r.prism_faces.empty()) throw ProcessingError("no face triangle lies over measured skull: no prisms to build");
  r.prisms = build_prisms(r.prism_surface, r.thickness.thickness, r.thickness.normals, options.prisms);
  timer.stop();
  return r;
}

}  // namespace headforge::anatomy
