#include "headforge/fit/found_landmarks.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "headforge/core/errors.h"

namespace headforge::fit {

LandmarkSource facial_landmark_source(std::shared_ptr<const detect::FaceLandmarkDetector> detector,
                                      const FoundLandmarkOptions& options) {
  if (!detector) return {};
  return [detector, options](const PointCloud& scan, const Eigen::Matrix4d& generic_to_scan, const FitModel& model) {
    FoundLandmarks found;
    // The model's 68 points in the detector's order, in the generic frame.
    const std::vector<std::string>& names = detect::multipie68_names();
    RowMatX3d generic68(static_cast<Eigen::Index>(names.size()), 3);
    for (size_t k = 0; k < names.size(); ++k) {
      const auto it = std::find_if(model.landmarks.begin(), model.landmarks.end(),
                                   [&](const ModelLandmark& l) { return l.name == names[k]; });
      if (it == model.landmarks.end() || it->face < 0 || it->face >= model.control.num_faces()) {
        found.warnings.push_back("the generic model has no landmark '" + names[k] +
                                 "': no facial landmarks detected");
        return found;
      }
      Eigen::Vector3d g = Eigen::Vector3d::Zero();
      for (int c = 0; c < 3; ++c) g += it->bary[c] * model.control.V.row(model.control.F(it->face, c)).transpose();
      generic68.row(static_cast<Eigen::Index>(k)) = g.transpose();
    }
    detect::FaceLandmarkResult r;
    try {
      r = detector->detect(scan, generic_to_scan, generic68);
    } catch (const ProcessingError& e) {
      found.warnings.push_back(std::string("facial landmarks not detected: ") + e.what());
      return found;
    }
    for (const std::string& w : r.warnings) found.warnings.push_back("facial landmarks: " + w);
    // u₀ in scan units: the stage-1 map's mean scale.
    const double scale = std::cbrt(std::abs(generic_to_scan.topLeftCorner<3, 3>().determinant()));
    const double u0 = options.uncertainty_reference_mm * scale;
    for (const detect::FaceLandmark& l : r.landmarks) {
      if (!l.valid || !(l.weight > 0.0)) continue;
      double w = l.weight;
      if (u0 > 0.0 && std::isfinite(l.uncertainty)) {
        const double f = u0 / std::max(u0, l.uncertainty);
        w *= f * f;
      }
      found.landmarks.emplace_back(l.name, l.position);
      found.weights.push_back(w);
      found.anchors.push_back(options.anchor_groups[static_cast<size_t>(l.group)]);
      found.directions.push_back(Eigen::Vector3d::Zero());
    }
    if (options.jaw_outline_weight > 0.0) {
      // The jaw outline (points 0..16 in order): each held along the
      // polyline's tangent in the picture (central difference, one-sided at
      // the ends); its position's depth does not matter then.
      const detect::FaceCamera& cam = r.camera;
      const int jaw = std::min<int>(17, static_cast<int>(r.landmarks.size()));
      for (int k = 0; k < jaw; ++k) {
        const detect::FaceLandmark& l = r.landmarks[static_cast<size_t>(k)];
        if (l.group != detect::LandmarkGroup::Jaw || l.weight > 0.0) continue;
        const Eigen::Vector2d a = r.landmarks[static_cast<size_t>(std::max(0, k - 1))].pixel;
        const Eigen::Vector2d b = r.landmarks[static_cast<size_t>(std::min(jaw - 1, k + 1))].pixel;
        const Eigen::Vector3d t = (b.x() - a.x()) * cam.right - (b.y() - a.y()) * cam.up;  // pixel y points down
        if (!(t.norm() > 0.0) || !t.allFinite()) continue;
        // Any depth will do: the direction lies in the picture plane.
        const Eigen::Vector3d p = l.valid ? l.position : cam.unproject(l.pixel.x(), l.pixel.y(), 0.0);
        if (!p.allFinite()) continue;
        found.landmarks.emplace_back(l.name, p);
        found.weights.push_back(options.jaw_outline_weight);
        found.anchors.push_back(options.anchor_groups[static_cast<size_t>(l.group)]);
        found.directions.push_back(t.normalized());
      }
    }
    return found;
  };
}

LandmarkSource default_facial_landmark_source(std::string* why_not, const detect::FaceLandmarkOptions& options,
                                              const FoundLandmarkOptions& found) {
  const std::string path = options.model_path.empty() ? detect::default_model_path() : options.model_path;
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    if (why_not) *why_not = "the facial landmark model " + path + " is missing: fitted without landmarks";
    return {};
  }
  try {
    return facial_landmark_source(std::make_shared<const detect::FaceLandmarkDetector>(options), found);
  } catch (const IoError& e) {
    if (why_not) *why_not = std::string("the facial landmark model could not be read (") + e.what() +
                            "): fitted without landmarks";
    return {};
  }
}

}  // namespace headforge::fit
