#include "headforge/anatomy/ct_anatomy.h"

#include <chrono>
#include <limits>
#include <string>

#include "headforge/anatomy/marching_cubes.h"
#include "headforge/core/errors.h"
#include "headforge/core/geometry.h"
#include "headforge/core/mesh_index.h"
#include "headforge/core/topology.h"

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

void place_landmarks(CtAnatomyResult& r) {
  if (!r.face_fit) return;
  for (FaceLandmark& lm : r.face_fit->landmarks) {
    lm.position.setZero();
    for (int k = 0; k < 3; ++k) lm.position += lm.bary[k] * r.face.V.row(r.face.F(lm.face, k)).transpose();
  }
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

  std::optional<IsoValues> tissue_histogram;
  if (need_histogram) tissue_histogram = r.histogram;
  timer.start("outer skin");
  {
    // Tissue threshold between the skin iso-value and the soft-tissue mode
    // (shared CT: 550.5 and ≈ 1075 give ≈ 810, where foam and cloth fall out).
    if (!need_histogram) {
      try {
        tissue_histogram = estimate_iso_values(volume);
      } catch (const ProcessingError&) {
        tissue_histogram.reset();  // no soft-tissue mode (not a CT)
      }
    }
    // No soft-tissue mode: the skin iso-value itself.
    const double soft = tissue_histogram ? tissue_histogram->soft_tissue_mode : r.skin_iso;
    OuterSkinOptions oo = options.outer_skin;
    oo.threshold = 0.5 * (r.skin_iso + std::min(std::max(r.skin_iso, soft), r.bone_iso));
    r.outer_skin = outer_skin(volume, r.skin, oo);
    r.outer_surface = outer_skin_surface(r.skin, r.outer_skin.outer);
  }
  timer.stop();

  std::vector<std::uint8_t> flags = interpolate;
  if (face) {
    timer.start("face mesh");
    r.face = *face;
    r.face_given = true;
  } else if (options.generic_head) {
    timer.start("face fit");
    CtFaceFitOptions fo = options.face_fit;
    if (!fo.reporter) fo.reporter = options.reporter;
    r.face_fit = fit_face_to_skin(r.skin, r.outer_skin.outer, *options.generic_head, fo);
    r.face = r.face_fit->face;
    if (flags.empty()) flags = r.face_fit->interpolate;
    if (options.generic_topology_face) {
      const TriMesh& g = *options.generic_topology_face;
      r.face_registration = register_to_fitted_face(g, *r.face_fit);
      TriMesh moved = g;
      moved.N.resize(0, 3);
      align::transform_mesh(moved, r.face_registration->transform);
      r.face.V = moved.V;
      r.face.N.resize(0, 3);
      r.face_given = true;
      place_landmarks(r);
    }
  } else {
    timer.start("face mesh");
    std::array<int, 3> f{};
    for (int a = 0; a < 3; ++a)
      f[a] = std::max(1, static_cast<int>(std::lround(options.default_face_spacing / volume.spacing[a])));
    r.face = isosurface(downsample(volume, f), r.skin_iso, options.smoothing_iterations, options.threads, "skin");
  }
  timer.stop();

  if (r.face_fit) {
    timer.start("fitted face to skin distance");
    r.face_regions = r.face_fit->regions;
    r.face_to_skin_fitted = face_skin_distance(r.face, r.outer_surface, r.face_regions, options.threads);
    timer.stop();
  }
  if (r.face_fit && options.refine_face) {
    timer.start("face refinement");
    FaceRefineOptions ro = options.refine;
    if (ro.threads == 0) ro.threads = options.threads;
    r.refine = refine_face_to_skin(r.face, r.outer_surface, ro);
    r.face.V = r.refine->V;
    r.face.N.resize(0, 3);
    timer.stop();
  }
  if (r.face_fit) {
    timer.start("snap and unfold");
    if (options.snap_face_to_skin) {
      align::ClosestPointDeformOptions so = options.snap;
      if (so.threads == 0) so.threads = options.threads;
      r.snap = align::closest_point_deform(r.face, *r.outer_surface.index, so);
      r.face.V = r.snap->V;
      r.face.N.resize(0, 3);
    }
    // The fitted mesh folds where details or the snap put neighbouring
    // vertices on the same sheet from both sides of a crease; wedges over
    // a folded fan cannot all be valid.
    r.unfold = unfold_surface(r.face, options.unfold);
    place_landmarks(r);
    timer.stop();
  }
  timer.start("face to skin distance");
  r.face_to_skin = face_skin_distance(r.face, r.outer_surface, r.face_regions, options.threads);
  timer.stop();

  timer.start("skin thickness");
  SkinThicknessOptions to = options.thickness;
  if (to.threads == 0) to.threads = options.threads;
  r.thickness = skin_thickness(r.face, r.exosurface, flags, to);
  timer.stop();

  if (options.measure_tissue_depth && tissue_histogram) {
    timer.start("tissue depth");
    try {
      r.tissue_levels = tissue_levels(*tissue_histogram, r.skin_iso, r.bone_iso, options.tissue_levels);
    } catch (const InvalidInput&) {
      r.tissue_levels.reset();  // iso-values given outside the modes: no levels to search with
    }
    if (r.tissue_levels) {
      TissueDepthOptions o = options.tissue_depth;
      if (o.threads == 0) o.threads = options.threads;
      r.tissue_depth = tissue_depth(r.face, r.thickness.normals, volume, *r.tissue_levels, o);
    }
    timer.stop();
  }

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
  if (r.face_fit)
    for (const FaceLandmark& lm : r.face_fit->landmarks)
    {
      LandmarkThickness t;
      t.name = lm.name;
      t.thickness = value_at(r.face, r.thickness.thickness, lm);
      Eigen::Vector3d n = Eigen::Vector3d::Zero();
      for (int k = 0; k < 3; ++k) {
        if (r.thickness.source[r.face.F(lm.face, k)] == ThicknessSource::Measured) ++t.measured_corners;
        n += lm.bary[k] * r.thickness.normals.row(r.face.F(lm.face, k)).transpose();
      }
      // The range-map pixel under the landmark's inner end.
      if (n.norm() > 0) {
        const Eigen::Vector3d q = lm.position - t.thickness * n.normalized() - r.range_map.frame.origin;
        const double h = q.dot(r.range_map.frame.up);
        const int row = static_cast<int>(std::floor((r.range_map.top - h) / (r.range_map.top - r.range_map.bottom) *
                                                    r.range_map.rows));
        double angle = std::atan2(q.dot(r.range_map.frame.side()), q.dot(r.range_map.frame.front));
        if (angle < 0) angle += 2.0 * M_PI;
        const int column = static_cast<int>(std::lround(angle / (2.0 * M_PI) * r.range_map.columns)) % r.range_map.columns;
        if (row >= 0 && row < r.range_map.rows)
          t.over_membrane = r.masks.fill(row, column) || r.range_map.r(row, column) == 0.0;
        if (r.tissue_levels) {
          TissueDepthOptions o = options.tissue_depth;
          TissueDepthSample s = tissue_depth_along(volume, lm.position, -n.normalized(), *r.tissue_levels, o, 1.0);
          if (s.end == TissueDepthEnd::Bone || s.end == TissueDepthEnd::ThinBone) s.profile.clear();
          t.tissue = std::move(s);
        }
      }
      r.landmark_thickness.push_back(t);
    }
  return r;
}

}  // namespace headforge::anatomy
