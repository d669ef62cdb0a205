#pragma once
// The face mesh of the CT anatomy: the generic head fitted to the CT skin
// isosurface (seed 002 ch. 5 uses "the generic facial mesh adapted to the CT
// data"; the thesis deformed it by hand, here the scan fit of fit/fit_scan.h
// does it with no hand-made input).
//
//  - Scan: the skin isosurface's vertices (those of the outer skin, see
//    head_mask.h: not the walls of the nasal cavity and airway, not the
//    table), evenly subsampled to at most `max_scan_points`.
//  - Orientation: surfaces are in LPS patient coordinates, so the head's up
//    is +z (superior) and its face looks along −y (anterior) whatever the
//    volume's voxel axes; both are passed to the fit's initial alignment
//    (which then tries only that orientation).
//  - Face mesh: level `levels` of the fitted displaced hierarchy (level 2 by
//    default: 66,528 triangles, edges ≈ 2–3 mm, one detail per vertex
//    measured on the skin; the control mesh's 10 mm edges cut chords up to
//    several millimetres deep through the nose and lips).
//  - Flags: the vertices of the generic head's eye, nostril and lower-jaw
//    regions (annotations.json) and the level vertices between two flagged
//    ones get interpolated thickness (seed 002 §5.1).
//  - Landmarks: each named landmark of the annotations, placed on the fitted
//    control mesh by its (triangle, barycentric), is projected to the closest
//    point of the face mesh (a triangle and barycentrics there).
#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "headforge/align/registration.h"
#include "headforge/core/mesh.h"
#include "headforge/core/progress.h"
#include "headforge/fit/fit_scan.h"
#include "headforge/fit/generic_model.h"
#include "headforge/generic/generic_head.h"

namespace headforge::anatomy {

struct CtFaceFitOptions {
  /// Hierarchy levels of the fit; the face mesh is the finest (0: the
  /// fitted control mesh itself).
  int levels = 2;
  /// The scan: at most this many skin vertices (an even subsample).
  int max_scan_points = 120000;
  /// Regions of the annotations whose vertices are flagged for interpolation.
  std::vector<std::string> interpolate_regions = {"eyes", "nostrils", "lower_jaw"};
  /// The head's up and facing directions in the skin's coordinates (LPS).
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d forward = -Eigen::Vector3d::UnitY();
  /// Pass up / forward to the fit (false: the fit's orientation search).
  bool given_orientation = true;
  fit::GenericModelOptions model;
  Reporter* reporter = nullptr;
};

/// A named landmark on the face mesh.
struct FaceLandmark {
  std::string name;
  int face = -1;                                  ///< face-mesh triangle
  Eigen::Vector3d bary = Eigen::Vector3d::Zero(); ///< barycentrics of F(face, 0..2)
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  /// Distance from the landmark on the fitted control mesh to the face mesh.
  double projection_distance = 0.0;
};

struct CtFaceFitResult {
  fit::FitResult fit;
  TriMesh face;   ///< the face mesh (generic topology refined `levels` times)
  int level = 0;
  std::vector<std::uint8_t> interpolate;  ///< per face-mesh vertex
  /// Every region of the annotations carried to the face mesh (as the flags).
  std::vector<std::pair<std::string, std::vector<std::uint8_t>>> regions;
  int flagged = 0;
  std::vector<FaceLandmark> landmarks;
  int scan_points = 0;
  double seconds = 0.0;
};

/// Fits `head` to `skin` (see the file comment); `use` selects the skin
/// vertices the scan is drawn from (empty: all; e.g. the outer skin of
/// head_mask.h). Throws InvalidInput for an empty selection or unknown
/// region names, and what fit_scan throws.
CtFaceFitResult fit_face_to_skin(const TriMesh& skin, const std::vector<std::uint8_t>& use,
                                 const generic::GenericHead& head, const CtFaceFitOptions& options = {});

/// Flags on a mesh refined `levels` times from a coarse one (levels of
/// subdiv/hierarchy.h: level i+1 keeps level i's vertices first and appends
/// one vertex per edge). `meshes[i]` is level i (meshes[0] the coarse one);
/// an edge vertex is flagged when both ends of its edge are. Returns the
/// flags on the finest mesh.
std::vector<std::uint8_t> refine_vertex_flags(const std::vector<TriMesh>& meshes,
                                              const std::vector<std::uint8_t>& coarse_flags);

/// The similarity transform (align/registration.h) that brings `given`, a
/// mesh in the topology of the fitted face `fit.face`, onto it through the
/// fitted head's named landmarks: the same triangle and barycentrics on both
/// meshes give the pairs; landmarks that coincide on either mesh count once.
/// Throws InvalidInput (message starting "the given face mesh") when the
/// topology differs, DegenerateLandmarks as register_landmarks.
align::RegistrationResult register_to_fitted_face(const TriMesh& given, const CtFaceFitResult& fit);

/// Barycentric interpolation of a per-vertex value at a landmark.
double value_at(const TriMesh& mesh, const Eigen::VectorXd& values, const FaceLandmark& landmark);

}  // namespace headforge::anatomy
