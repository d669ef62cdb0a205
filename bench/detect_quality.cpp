// Facial landmark detection on scans (docs/detect.md): random ICT heads in
// arbitrary position and yaw (as bench/fit_quality.cpp draws them), scanned
// by the virtual scanner (`typical`, 300,000 points), the generic head
// placed by the silhouette alignment (stage 1 of the fit, as
// `headforge landmarks` runs it), the 68 points detected on the scan and
// compared with the true head's ICT landmark vertices: 3-D error per group
// (jaw, brows, nose, eyes, mouth) and over all 68, mean / median / max, in
// mm; beside it the error of the generic head's own landmarks placed by
// stage 1 (what the fit starts from without detection), and the timings.
//
//   build/bin/detect_quality [--ict DIR] [--heads N] [--points N] [--first-seed S] [--size PX]
//                            [--face-fraction F] [--no-mirror] [--no-detector] [--images DIR] [--json FILE]
//                            [--views Y:P,Y:P,...] [--lights R:U,R:U,...] [--view-mean] [--close-gaps MM] [--jitter F] [--no-adaptive] [--no-fill-backproject] [--blur PX]
//                            [--offsets FILE] [--calibrate [--write-offsets FILE]]
//
// --calibrate runs without offsets and prints (and writes) each point's mean
// signed error, the table of src/headforge/detect/landmark_offsets.inc:
//   detect_quality --calibrate --first-seed 201 --heads 7 --write-offsets src/headforge/detect/landmark_offsets.inc
// --images writes each head's annotated render and an enlarged close-up of
// the brows and eyes with the detected (green) and true (blue) points.
//
// Needs ../shared/data/ict (or $HEADFORGE_DATA/ict, or --ict) and the dlib
// model file; exits 0 with a message when either is absent.
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "command_line.h"
#include "detector_options.h"
#include "error_stats.h"
#include "headforge/core/build_paths.h"
#include "headforge/core/errors.h"
#include "headforge/detect/face_landmarks.h"
#include "headforge/fit/generic_model.h"
#include "headforge/fit/initial_alignment.h"
#include "headforge/generic/generic_head.h"
#include "headforge/generic/ict_source.h"
#include "headforge/io/file_util.h"
#include "headforge/scansim/scan_sim.h"

namespace {

using namespace headforge;
using Stats = bench::ErrorStats;
using bench::fmt;
Stats stats(std::vector<double> v) { return bench::error_stats(std::move(v)); }

std::string cell(const Stats& s) {
  if (s.count == 0) return "-";
  return fmt(s.mean) + " / " + fmt(s.median) + " / " + fmt(s.max, 1);
}

}  // namespace

int main(int argc, char** argv) {
  std::filesystem::path ict = core::shared_data_dir() / "ict";
  int heads = 3, points = 300000;
  unsigned first_seed = 101;
  detect::FaceLandmarkOptions dopt;
  std::string json_path, images;
  bool calibrate = false;
  std::string offsets_in, offsets_out;  // offsets table to use instead of the built-in one; where --calibrate writes it
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&] { return bench::option_value(argc, argv, i); };
    if (a == "--ict") ict = next();
    else if (a == "--heads") heads = std::stoi(next());
    else if (a == "--points") points = std::stoi(next());
    else if (a == "--first-seed") first_seed = static_cast<unsigned>(std::stoul(next()));
    else if (a == "--size") dopt.image_size = std::stoi(next());
    else if (a == "--face-fraction") dopt.face_fraction = std::stod(next());
    else if (a == "--no-mirror") dopt.mirror_average = false;
    else if (a == "--close-gaps") dopt.close_gaps_mm = std::stod(next());
    else if (a == "--jitter") dopt.prediction_jitter = std::stod(next());
    else if (a == "--no-adaptive") dopt.adaptive_splats = false;
    else if (a == "--no-fill-backproject") dopt.backproject_closed_gaps = false;
    else if (a == "--blur") dopt.shading_blur_px = std::stod(next());
    else if (a == "--no-detector") dopt.use_face_detector = false;
    else if (a == "--views") dopt.views = bench::parse_views(next());
    else if (a == "--lights") {
      dopt.lights.clear();
      for (const Eigen::Vector2d& xy : bench::parse_views(next())) dopt.lights.emplace_back(xy.x(), xy.y(), 1.0);
    } else if (a == "--view-mean") dopt.view_median = false;
    else if (a == "--images") images = next();
    else if (a == "--calibrate") calibrate = true;
    else if (a == "--offsets") offsets_in = next();
    else if (a == "--write-offsets") offsets_out = next();
    else if (a == "--json") json_path = next();
    else {
      std::cerr << "usage: detect_quality [--ict DIR] [--heads N] [--points N] [--first-seed S] [--size PX] "
                   "[--face-fraction F] [--no-mirror] [--no-detector] [--images DIR] [--json FILE] [--views Y:P,...] [--lights R:U,...] "
                   "[--view-mean] [--close-gaps MM] "
                   "[--jitter F] [--no-adaptive] [--no-fill-backproject] [--blur PX] [--offsets FILE] "
                   "[--calibrate [--write-offsets FILE]]\n";
      return 1;
    }
  }
  if (!std::filesystem::exists(ict / "generic_neutral_mesh.obj")) {
    std::cout << "detect_quality: ICT data not found in " << ict << "; skipped\n";
    return 0;
  }
  const std::string model = dopt.model_path.empty() ? detect::default_model_path() : dopt.model_path;
  if (!std::filesystem::exists(model)) {
    std::cout << "detect_quality: dlib landmark model " << model << " not found; skipped\n";
    return 0;
  }
  if (!offsets_in.empty()) {
    try {
      dopt.offsets = bench::read_offsets_table(offsets_in);
    } catch (const std::exception& e) {
      std::cerr << "detect_quality: " << e.what() << "\n";
      return 1;
    }
  }
  if (calibrate) dopt.offsets.clear();
  std::vector<Eigen::Vector3d> signed_sum(detect::kFaceLandmarkCount, Eigen::Vector3d::Zero());
  try {
    const generic::GenericHead head = generic::load_generic_head();
    const fit::FitModel fm = fit::fit_model_from(head);
    const RowMatX3d generic68 = detect::multipie68_positions(head.control, head.annotations);
    const detect::FaceLandmarkDetector detector(dopt);
    std::cout << "model loaded in " << fmt(detector.load_seconds(), 2) << " s; picture " << dopt.image_size
              << " px, face fraction " << fmt(dopt.face_fraction) << ", mirror average "
              << (dopt.mirror_average ? "on" : "off") << ", face detector " << (dopt.use_face_detector ? "on" : "off")
              << "\n\n";
    if (!images.empty()) std::filesystem::create_directories(images);
    std::vector<std::vector<double>> group_err(detect::kLandmarkGroupCount), group_base(detect::kLandmarkGroupCount);
    std::vector<double> all_err, all_base, face_err;
    std::vector<double> per_index_sum(detect::kFaceLandmarkCount, 0.0);
    std::vector<int> per_index_n(detect::kFaceLandmarkCount, 0);
    nlohmann::json out = {{"runs", nlohmann::json::array()}};
    std::cout << "| head | stage 1 s | detect s (render / face / predict) | face found | valid | all 68 | jaw | brows | "
                 "nose | eyes | mouth | stage-1 generic landmarks, all 68 |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    int invalid_total = 0;
    std::vector<double> head_bias_sum(detect::kLandmarkGroupCount, 0.0);
    std::vector<Eigen::Vector3d> bias(detect::kLandmarkGroupCount, Eigen::Vector3d::Zero());
    std::vector<int> bias_n(detect::kLandmarkGroupCount, 0);
    std::vector<Eigen::Vector3d> abs_err(detect::kLandmarkGroupCount, Eigen::Vector3d::Zero());
    std::vector<std::pair<double, double>> spread_err;  // (mirror spread in scan units, error) of the valid points
    std::vector<std::pair<double, double>> scatter_err;  // (scatter of the predictions in scan units, error)
    for (int h = 0; h < heads; ++h) {
      generic::RandomIctHeadOptions ro;
      ro.seed = first_seed + static_cast<unsigned>(h);
      const generic::RandomIctHead person = generic::random_ict_head(ict, ro);
      const TriMesh surface = generic::ict_scan_surface(person.head);
      scansim::ScanOptions so = scansim::preset_options(scansim::Preset::Typical, points, 7 + static_cast<unsigned>(h));
      so.head_to_mesh = person.placement;
      const scansim::ScanResult scan = scansim::simulate_scan(surface, so);
      PointCloud cloud = scan.cloud;
      cloud.scalars.clear();
      fit::SilhouetteAlignOptions ao;
      ao.clip_planes = fm.clip_planes;
      const fit::SilhouetteAlignResult align = fit::align_silhouettes(fm.control, cloud, ao);
      const detect::FaceLandmarkResult r = detector.detect(cloud, align.transform, generic68);
      std::vector<std::vector<double>> ge(detect::kLandmarkGroupCount), gb(detect::kLandmarkGroupCount);
      std::vector<double> ae, ab;
      std::vector<Eigen::Vector3d> head_bias(detect::kLandmarkGroupCount, Eigen::Vector3d::Zero());
      std::vector<int> head_bias_n(detect::kLandmarkGroupCount, 0);
      nlohmann::json per = nlohmann::json::array();
      for (int i = 0; i < detect::kFaceLandmarkCount; ++i) {
        const Eigen::Vector3d truth = person.head.skin.V.row(person.head.landmarks68[static_cast<size_t>(i)]).transpose();
        const Eigen::Vector3d base =
            align.transform.topLeftCorner<3, 3>() * generic68.row(i).transpose() + align.transform.topRightCorner<3, 1>();
        const int g = static_cast<int>(detect::landmark_group(i));
        const double eb = (base - truth).norm();
        gb[static_cast<size_t>(g)].push_back(eb);
        ab.push_back(eb);
        group_base[static_cast<size_t>(g)].push_back(eb);
        all_base.push_back(eb);
        const detect::FaceLandmark& l = r.landmarks[static_cast<size_t>(i)];
        double e = -1;
        if (l.valid) {
          e = (l.position - truth).norm();
          // Signed error in the picture's frame: right, up, toward the camera.
          const Eigen::Vector3d d = l.position - truth;
          bias[static_cast<size_t>(g)] += Eigen::Vector3d(d.dot(r.camera.right), d.dot(r.camera.up), -d.dot(r.camera.view));
          abs_err[static_cast<size_t>(g)] +=
              Eigen::Vector3d(std::abs(d.dot(r.camera.right)), std::abs(d.dot(r.camera.up)), std::abs(d.dot(r.camera.view)));
          if (g != 0) {
            spread_err.emplace_back(l.spread_px / r.camera.pixels_per_unit, e);
            scatter_err.emplace_back(l.scatter_px / r.camera.pixels_per_unit, e);
          }
          ++bias_n[static_cast<size_t>(g)];
          head_bias[static_cast<size_t>(g)] += Eigen::Vector3d(d.dot(r.camera.right), d.dot(r.camera.up), -d.dot(r.camera.view));
          ++head_bias_n[static_cast<size_t>(g)];
          // In generic units (the offsets' units).
          const double sc = std::cbrt(std::abs(align.transform.topLeftCorner<3, 3>().determinant()));
          signed_sum[static_cast<size_t>(i)] +=
              Eigen::Vector3d(d.dot(r.camera.right), d.dot(r.camera.up), -d.dot(r.camera.view)) / sc;
          ge[static_cast<size_t>(g)].push_back(e);
          ae.push_back(e);
          group_err[static_cast<size_t>(g)].push_back(e);
          all_err.push_back(e);
          if (g != 0) face_err.push_back(e);
          per_index_sum[static_cast<size_t>(i)] += e;
          ++per_index_n[static_cast<size_t>(i)];
        } else {
          ++invalid_total;
        }
        per.push_back({{"name", l.name}, {"valid", l.valid}, {"error_mm", e}, {"stage1_error_mm", eb},
                       {"spread_px", l.spread_px}});
      }
      std::cout << "| " << h << " (seed " << ro.seed << ", yaw " << fmt(person.yaw_deg, 0) << "°) | "
                << fmt(align.seconds, 2) << " | " << fmt(r.seconds, 2) << " (" << fmt(r.render_seconds, 2) << " / "
                << fmt(r.detect_seconds, 2) << " / " << fmt(r.predict_seconds, 2) << ") | "
                << (r.face_detected ? "yes" : "no") << " | " << r.valid_count << " | " << cell(stats(ae));
      for (int g = 0; g < detect::kLandmarkGroupCount; ++g) std::cout << " | " << cell(stats(ge[static_cast<size_t>(g)]));
      std::cout << " | " << cell(stats(ab)) << " |\n";
      // The group's mean error vector on this head (what a fit cannot
      // average away), and its length summed over the heads.
      std::cout << "    mean error vector (right / up / toward the camera, mm):";
      for (int g = 0; g < detect::kLandmarkGroupCount; ++g)
        if (head_bias_n[static_cast<size_t>(g)] > 0) {
          const Eigen::Vector3d b = head_bias[static_cast<size_t>(g)] / head_bias_n[static_cast<size_t>(g)];
          head_bias_sum[static_cast<size_t>(g)] += b.norm() / heads;
          std::cout << " " << detect::landmark_group_name(static_cast<detect::LandmarkGroup>(g)) << " (" << fmt(b.x(), 1)
                    << "," << fmt(b.y(), 1) << "," << fmt(b.z(), 1) << ")";
        }
      std::cout << "\n";
      if (!images.empty()) {
        viz::write_png(r.image, std::filesystem::path(images) / ("head" + std::to_string(h) + ".png"));
        // The brows and eyes, enlarged: detected (green) and true (blue) points, joined.
        double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
        for (int i = 17; i <= 47; ++i) {
          if (i >= 27 && i <= 35) continue;
          const Eigen::Vector2d q = r.landmarks[static_cast<size_t>(i)].pixel;
          x0 = std::min(x0, q.x()), y0 = std::min(y0, q.y()), x1 = std::max(x1, q.x()), y1 = std::max(y1, q.y());
        }
        const int zoom = 4, pad = 12;
        const int cx0 = std::max(0, static_cast<int>(x0) - pad), cy0 = std::max(0, static_cast<int>(y0) - pad);
        const int cx1 = std::min(r.render.width() - 1, static_cast<int>(x1) + pad);
        const int cy1 = std::min(r.render.height() - 1, static_cast<int>(y1) + pad);
        viz::Image crop((cx1 - cx0 + 1) * zoom, (cy1 - cy0 + 1) * zoom);
        for (int y = 0; y < crop.height(); ++y)
          for (int x = 0; x < crop.width(); ++x) crop.set(x, y, r.render.at(cx0 + x / zoom, cy0 + y / zoom));
        for (int i = 17; i <= 47; ++i) {
          if (i >= 27 && i <= 35) continue;
          const detect::FaceLandmark& l = r.landmarks[static_cast<size_t>(i)];
          const Eigen::Vector3d t3 =
              r.camera.project(person.head.skin.V.row(person.head.landmarks68[static_cast<size_t>(i)]).transpose());
          const double dx = (l.pixel.x() - cx0) * zoom, dy = (l.pixel.y() - cy0) * zoom;
          const double tx = (t3.x() - cx0) * zoom, ty = (t3.y() - cy0) * zoom;
          crop.draw_line(dx, dy, tx, ty, viz::kYellow);
          crop.draw_disc(tx, ty, 3.0, viz::kBlue);
          crop.draw_disc(dx, dy, 3.0, l.valid ? viz::kGreen : viz::kRed);
        }
        viz::write_png(crop, std::filesystem::path(images) / ("head" + std::to_string(h) + "_eyes.png"));
      }
      out["runs"].push_back({{"seed", ro.seed},
                             {"yaw_deg", person.yaw_deg},
                             {"face_detected", r.face_detected},
                             {"valid", r.valid_count},
                             {"seconds", r.seconds},
                             {"stage1_seconds", align.seconds},
                             {"landmarks", per}});
    }
    std::cout << "\nAll heads (mean / median / max, mm):\n\n| group | detected | stage-1 generic landmarks |\n|---|---|---|\n";
    for (int g = 0; g < detect::kLandmarkGroupCount; ++g)
      std::cout << "| " << detect::landmark_group_name(static_cast<detect::LandmarkGroup>(g)) << " | "
                << cell(stats(group_err[static_cast<size_t>(g)])) << " | " << cell(stats(group_base[static_cast<size_t>(g)]))
                << " |\n";
    std::cout << "\nMean signed error per group in the picture's frame (right / up / toward the camera, mm):\n";
    for (int g = 0; g < detect::kLandmarkGroupCount; ++g) {
      const Eigen::Vector3d b = bias[static_cast<size_t>(g)] / std::max(1, bias_n[static_cast<size_t>(g)]);
      std::cout << "  " << detect::landmark_group_name(static_cast<detect::LandmarkGroup>(g)) << ": " << fmt(b.x())
                << " / " << fmt(b.y()) << " / " << fmt(b.z()) << "\n";
    }
    std::cout << "\nPer-head bias (length of the group's mean error vector on a head, mean over the heads, mm):";
    for (int g = 0; g < detect::kLandmarkGroupCount; ++g)
      std::cout << " " << detect::landmark_group_name(static_cast<detect::LandmarkGroup>(g)) << " "
                << fmt(head_bias_sum[static_cast<size_t>(g)]);
    std::cout << "\n";
    std::cout << "\nMean absolute error per group in the picture's frame (right / up / along the view, mm):\n";
    for (int g = 0; g < detect::kLandmarkGroupCount; ++g) {
      const Eigen::Vector3d b = abs_err[static_cast<size_t>(g)] / std::max(1, bias_n[static_cast<size_t>(g)]);
      std::cout << "  " << detect::landmark_group_name(static_cast<detect::LandmarkGroup>(g)) << ": " << fmt(b.x())
                << " / " << fmt(b.y()) << " / " << fmt(b.z()) << "\n";
    }
    // Are the mirror spread and the scatter a confidence? Mean error of the
    // 51 points without the jaw by quartile of each.
    for (auto* v : {&spread_err, &scatter_err}) {
      if (v->empty()) continue;
      std::sort(v->begin(), v->end());
      std::cout << "\nMean error (mm) without the jaw by " << (v == &spread_err ? "mirror spread" : "scatter")
                << " quartile (its range in mm):";
      const size_t q = v->size();
      for (int k = 0; k < 4; ++k) {
        const size_t a0 = q * static_cast<size_t>(k) / 4, a1 = q * static_cast<size_t>(k + 1) / 4;
        double se = 0;
        for (size_t j = a0; j < a1; ++j) se += (*v)[j].second;
        std::cout << "  [" << fmt((*v)[a0].first) << ", " << fmt((*v)[a1 - 1].first) << "] "
                  << fmt(se / std::max<size_t>(1, a1 - a0));
      }
      std::cout << "\n";
    }
    std::cout << "\n| all 68 | " << cell(stats(all_err)) << " | " << cell(stats(all_base)) << " |\n";
    std::cout << "| 51 without the jaw | " << cell(stats(face_err)) << " | |\n";
    std::cout << "\ninvalid (no surface): " << invalid_total << "\nper landmark mean (mm):";
    for (int i = 0; i < detect::kFaceLandmarkCount; ++i)
      std::cout << (i % 12 == 0 ? "\n  " : " ") << i << ":"
                << (per_index_n[static_cast<size_t>(i)] ? fmt(per_index_sum[static_cast<size_t>(i)] / per_index_n[static_cast<size_t>(i)], 1) : "-");
    std::cout << "\n";
    if (calibrate) {
      // The offsets table (src/headforge/detect/landmark_offsets.inc).
      std::ostringstream table;
      table << "// generated by detect_quality --calibrate --first-seed " << first_seed << " --heads " << heads << "\n";
      for (int i = 0; i < detect::kFaceLandmarkCount; ++i) {
        const int cnt = std::max(1, per_index_n[static_cast<size_t>(i)]);
        const Eigen::Vector3d m = signed_sum[static_cast<size_t>(i)] / cnt;
        table << "{" << fmt(m.x(), 3) << ", " << fmt(m.y(), 3) << ", " << fmt(m.z(), 3) << "}"
              << (i + 1 < detect::kFaceLandmarkCount ? ",\n" : "\n");
      }
      std::cout << "\n" << table.str();
      if (!offsets_out.empty()) std::ofstream(offsets_out) << table.str();
    }
    if (!json_path.empty()) io::write_file_atomic(json_path, out.dump(2) + "\n");
  } catch (const std::exception& e) {
    std::cerr << "detect_quality: " << e.what() << "\n";
    return 3;
  }
  return 0;
}
