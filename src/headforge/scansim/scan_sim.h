#pragma once
// A virtual range scanner: samples a mesh the way a multi-view
// structured-light or laser scanner captures a head, with the defects such
// scans have, and records for every point where on the mesh it came from,
// so that tests and benchmarks know the truth.
//
// The model, in this order:
//  1. Views. Each view is an orthographic sensor at an azimuth (about the
//     head's up axis, 0° = in front of the face, positive toward the
//     subject's left) and an elevation (positive above). Its visibility is a
//     depth buffer of `resolution`² pixels over the mesh's extent: a surface
//     sample is seen by the view when its depth is within
//     `depth_tolerance` (fraction of the mesh's bounding-box diagonal) of
//     the buffer at its pixel, and the surface faces the sensor at less than
//     `max_incidence_deg` from its normal. With `baseline_deg` > 0 a view is
//     a triangulating pair (camera and projector `baseline_deg` apart in
//     azimuth): a sample must be seen by both, which leaves the shadowed
//     cavities a real scanner misses (inside the lips, behind the ears, the
//     nostrils).
//  2. Samples. Area-weighted uniform samples of the mesh (faces listed in
//     `sample_faces`, or all); one is kept when at least one view sees it
//     and no hole removes it; the view that captured it is drawn uniformly
//     among those that see it.
//  3. Holes, in the head's frame (`head_to_mesh` maps it to mesh
//     coordinates: +Y up, +Z where the face looks, +X the subject's left;
//     c is the centre and [lo, hi] the extent of the mesh's box in that
//     frame):
//       hair: a fraction `hair_removal` of the samples with
//         y > c.y + hair_top·(hi.y − c.y) (top of the head), or with
//         y > c.y + hair_back_above·(hi.y − c.y) and z < c.z (back of the head);
//       neck cut: every sample with y < lo.y + neck_cut·(hi.y − lo.y);
//       under the chin: a fraction `chin_removal` of the samples whose
//         surface normal points down (n_y < −0.5) below the centre with
//         z > c.z (the underside of the jaw);
//       behind the ears: a fraction `ear_removal` of the samples whose
//         normal points backward (n_z < −0.3) in the band
//         |x − c.x| > 0.55·(hi.x − c.x), c.y − 0.3 (hi.y − c.y) < y <
//         c.y + 0.3 (hi.y − c.y).
//  4. Misregistration: every view's points are moved by a small rigid
//     motion of that view (a rotation of `misregistration_deg` about a
//     random axis through the mesh centre and a translation of
//     `misregistration` of the diagonal in a random direction), as when the
//     scanner's views are registered imperfectly.
//  5. Noise: Gaussian, σ = `noise` × diagonal on each coordinate (or
//     `noise_sigma` in mesh units when > 0).
//  6. Outliers: a fraction `outliers` of the `points` are uniform in the
//     mesh's box enlarged by `outlier_margin` × diagonal on every side.
//
// Every random draw comes from one generator seeded by `seed`: the same
// options and mesh give the same cloud, bit for bit (OpenMP only
// parallelises deterministic parts).
//
// Truth: per output point the source face and barycentrics of its noise-free
// surface sample (face −1 and barycentrics −1 for outliers) and the view.
// As PointCloud scalars (written by the PLY writer as vertex properties):
// "source_face", "bary0", "bary1", "bary2", "view".
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

#include "headforge/core/mesh.h"
#include "headforge/core/progress.h"

namespace headforge::scansim {

/// One sensor direction: azimuth about the head's up axis (0 = facing the
/// face, + toward the subject's left), elevation (+ above), degrees.
struct View {
  double azimuth_deg = 0.0;
  double elevation_deg = 0.0;
};

enum class Preset : std::uint8_t {
  Clean,      ///< 8 views, low noise, no outliers, no misregistration, hair hole only
  Typical,    ///< 8 views at two heights, triangulating pairs, all holes, 0.5% outliers
  Hard,       ///< 5 views, more noise, 2% outliers, larger misregistration and holes
  Realistic,  ///< the "Realistic scan" conditions of the peers' baseline (docs/scansim.md)
};
/// "clean", "typical", "hard", "realistic".
const char* preset_name(Preset preset);
/// Throws InvalidInput for an unknown name.
Preset parse_preset(const std::string& name);

struct ScanOptions {
  std::vector<View> views;
  int resolution = 700;                ///< depth buffer pixels per side
  double depth_tolerance = 0.004;      ///< fraction of the diagonal
  double max_incidence_deg = 90.0;     ///< 90: any front-facing or edge-on surface
  double baseline_deg = 0.0;           ///< triangulation baseline between camera and projector
  int points = 300000;                 ///< output points, outliers included
  double noise = 0.0;                  ///< σ per coordinate as a fraction of the diagonal
  double noise_sigma = 0.0;            ///< σ in mesh units (overrides `noise` when > 0)
  double outliers = 0.0;               ///< fraction of `points`
  double outlier_margin = 0.1;         ///< box enlargement per side, fraction of the diagonal
  double misregistration_deg = 0.0;    ///< per-view rotation
  double misregistration = 0.0;        ///< per-view translation, fraction of the diagonal
  double hair_removal = 0.0;           ///< fraction removed in the hair region
  double hair_top = 0.35;
  double hair_back_above = 0.0;
  double neck_cut = 0.0;               ///< fraction of the height cut at the bottom
  double chin_removal = 0.0;
  double ear_removal = 0.0;
  /// Head frame → mesh coordinates (views and holes are defined in the head frame).
  Eigen::Isometry3d head_to_mesh = Eigen::Isometry3d::Identity();
  /// Faces that are sampled (empty: all).
  std::vector<int> sample_faces;
  /// Faces drawn into the depth buffers, i.e. that hide what lies behind
  /// them (empty: all).
  std::vector<int> occluder_faces;
  unsigned seed = 1;
  Reporter* reporter = nullptr;
};

/// The options of a preset for `points` points and a seed.
ScanOptions preset_options(Preset preset, int points = 300000, unsigned seed = 1);

struct ScanResult {
  PointCloud cloud;                 ///< points, with the truth scalars described above
  Eigen::VectorXi source_face;      ///< −1 for outliers
  RowMatX3d bary;                   ///< −1 rows for outliers
  Eigen::VectorXi view;             ///< capturing view, −1 for outliers
  RowMatX3d clean;                  ///< noise- and misregistration-free positions (outliers: as output)
  int surface_points = 0;
  int outlier_points = 0;
  int samples_drawn = 0;            ///< surface samples tried
  int samples_unseen = 0;           ///< ... rejected because no view saw them
  int samples_in_holes = 0;         ///< ... rejected by a hole
  double diagonal = 0.0;            ///< of the mesh's bounding box
  double noise_sigma = 0.0;         ///< σ used, mesh units
  /// Per view, the rigid misregistration applied to its points.
  std::vector<Eigen::Isometry3d> view_motion;
  double seconds = 0.0;
};

/// Scans `mesh`. Throws InvalidInput for an empty mesh, non-finite
/// coordinates, no views, points < 1, fractions outside [0, 1], or when
/// fewer than one sample in 10,000 is kept (the views see nothing).
ScanResult simulate_scan(const TriMesh& mesh, const ScanOptions& options);

/// The view directions (unit, from the head toward the sensor) in mesh
/// coordinates.
Eigen::Vector3d view_direction(const View& view, const Eigen::Isometry3d& head_to_mesh);

/// Per sample point (rows of `points`, with their unit surface normals),
/// whether view `view` sees it under `options` (depth buffer, incidence,
/// triangulation pair). Exposed for tests.
std::vector<char> view_visibility(const TriMesh& mesh, const RowMatX3d& points, const RowMatX3d& normals,
                                  const View& view, const ScanOptions& options);

}  // namespace headforge::scansim
