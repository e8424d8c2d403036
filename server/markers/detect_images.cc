#include "server/markers/detect_images.h"

#include <chrono>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "server/core/calibration_io.h"
#include "server/markers/marker_pose.h"

namespace kerf {

Status DetectImages(const DetectImagesOptions& options, const std::vector<std::string>& images,
                    std::ostream& out, std::ostream& err) {
  Camera camera;
  const bool have_camera = !options.calibration_path.empty();
  if (have_camera) {
    CalibrationSource calibration;
    KERF_RETURN_IF_ERROR(ReadCalibration(options.calibration_path, &camera, &calibration));
    err << DescribeCalibration(camera, calibration) << "\n";
  }
  MarkerDetectorOptions detector_options = options.detector;
  if (have_camera) detector_options.camera = camera;  // straight-edge fits (STag)
  std::unique_ptr<MarkerDetector> detector;
  KERF_RETURN_IF_ERROR(CreateMarkerDetector(detector_options, &detector));
  if (options.marker_size < 0.0) return Status::Error("--marker-size must be > 0");
  if (options.marker_size > 0.0 && !have_camera) {
    return Status::Error("--marker-size needs --calib (poses need the camera model)");
  }
  int failures = 0;
  for (const std::string& path : images) {
    const cv::Mat image = cv::imread(path, cv::IMREAD_GRAYSCALE);
    if (image.empty()) {
      err << "kerf detect: cannot read image '" << path << "'\n";
      ++failures;
      continue;
    }
    if (have_camera && (image.cols != camera.width || image.rows != camera.height)) {
      err << "kerf detect: image '" << path << "' is " << image.cols << "x" << image.rows
          << " but calibration '" << options.calibration_path << "' is " << camera.width << "x"
          << camera.height << "\n";
      ++failures;
      continue;
    }
    const auto t0 = std::chrono::steady_clock::now();
    const std::vector<MarkerDetection> markers = detector->Detect(image);
    const auto t1 = std::chrono::steady_clock::now();
    nlohmann::json line;
    line["image"] = path;
    line["ms"] =
        std::round(std::chrono::duration<double, std::milli>(t1 - t0).count() * 1000) / 1000;
    line["width"] = image.cols;
    line["height"] = image.rows;
    line["markers"] = nlohmann::json::array();
    for (const MarkerDetection& m : markers) {
      nlohmann::json j;
      j["id"] = m.id;
      j["corners"] = nlohmann::json::array();
      for (const Eigen::Vector2d& c : m.corners) j["corners"].push_back({c.x(), c.y()});
      j["hamming"] = m.hamming;
      j["margin"] = m.margin;
      j["quality"] = m.quality;
      if (options.marker_size > 0.0) {
        MarkerPoseSolutions poses;
        if (EstimateMarkerPose(camera, m, options.marker_size, &poses).ok()) {
          const MarkerPoseSolution& best = poses.solutions[0];
          const Eigen::Vector3d t = best.T_camera_marker.translation();
          const auto q = QuaternionXYZW(best.T_camera_marker);
          j["pose"] = {{"t", {t.x(), t.y(), t.z()}},
                       {"q_xyzw", {q[0], q[1], q[2], q[3]}},
                       {"reprojection_px", best.reprojection_rms_px}};
          if (poses.solutions.size() > 1) {
            j["pose"]["alt_reprojection_px"] = poses.solutions[1].reprojection_rms_px;
          }
        }
      }
      line["markers"].push_back(j);
    }
    out << line.dump() << "\n";
    out.flush();
  }
  if (failures > 0) {
    return Status::Error(std::to_string(failures) + " of " + std::to_string(images.size()) +
                         " images failed");
  }
  return Status::Ok();
}

}  // namespace kerf
