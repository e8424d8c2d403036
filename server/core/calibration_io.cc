#include "server/core/calibration_io.h"

#include <cstdio>
#include <opencv2/core.hpp>
#include <opencv2/core/persistence.hpp>

#include "server/core/atomic_file.h"
#include "server/core/calibration_io_fields.h"

namespace kerf {

Status ParseCalibration(const std::string& text, const std::string& source_name, Camera* camera,
                        CalibrationSource* source) {
  if (camera == nullptr) return Status::Error(source_name + ": no output camera given");
  const size_t first = text.find_first_not_of(" \t\r\n");
  if (first == std::string::npos) return Status::Error(source_name + ": file is empty");
  if (text.find('\0') != std::string::npos) {
    return Status::Error(source_name + ": not a YAML calibration file (binary data)");
  }
  if (text.compare(first, 5, "<?xml") == 0 || text[first] == '{') {
    return Status::Error(source_name +
                         ": XML and JSON FileStorage files are not supported; use YAML");
  }
  YamlNode root;
  KERF_RETURN_IF_ERROR(ParseOpenCvYaml(text, &root)
                           .WithContext(source_name + ": not a valid calibration YAML file"));
  if (root.kind != YamlNode::Kind::kMap) {
    return Status::Error(source_name + ": not a calibration file (expected 'key: value' lines)");
  }
  Camera parsed;
  CalibrationSource parsed_source;
  parsed_source.path = source_name;
  CameraFieldNames names;
  const Status read =
      calibration_internal::LooksLikeKalibr(root)
          ? calibration_internal::ReadKalibr(root, &parsed, &parsed_source, &names)
          : calibration_internal::ReadOpenCvFamily(root, &parsed, &parsed_source, &names);
  KERF_RETURN_IF_ERROR(read.WithContext(source_name));
  CameraCoverage coverage;
  KERF_RETURN_IF_ERROR(CheckCameraPlausible(parsed, names, &coverage).WithContext(source_name));
  if (coverage.fraction_without_ray > 0.0) {
    char note[160];
    std::snprintf(note, sizeof(note),
                  "%.1f%% of the image (its corners) lies beyond the lens model's fold and has "
                  "no ray",
                  100.0 * coverage.fraction_without_ray);
    parsed_source.notes.push_back(note);
  }
  *camera = std::move(parsed);
  if (source != nullptr) *source = std::move(parsed_source);
  return Status::Ok();
}

Status ReadCalibration(const std::string& path, Camera* camera, CalibrationSource* source) {
  std::string text;
  KERF_RETURN_IF_ERROR(ReadFileToString(path, &text, size_t{16} << 20));
  return ParseCalibration(text, path, camera, source);
}

std::string DescribeCameraModel(const Camera& camera) {
  std::string kind;
  if (camera.model == CameraModelType::kFisheye) {
    kind = "fisheye (Kannala-Brandt";
  } else {
    kind = camera.num_distortion == 8 ? "pinhole (rational radial-tangential"
                                      : "pinhole (radial-tangential";
  }
  return kind + ", " + std::to_string(camera.num_distortion) + " coefficients) " +
         std::to_string(camera.width) + "x" + std::to_string(camera.height);
}

std::string DescribeCalibration(const Camera& camera, const CalibrationSource& source) {
  std::string line = "camera: " + DescribeCameraModel(camera) + " from " + source.path;
  if (!source.convention.empty()) line += " (" + source.convention + ")";
  for (const std::string& note : source.notes) line += "; " + note;
  return line;
}

Status FormatCalibration(const Camera& camera, std::string* text) {
  std::string error;
  if (!camera.IsValid(&error)) return Status::Error("cannot write an invalid camera: " + error);
  cv::Mat K =
      (cv::Mat_<double>(3, 3) << camera.fx(), 0, camera.cx(), 0, camera.fy(), camera.cy(), 0, 0, 1);
  const int n = camera.num_distortion;
  cv::Mat D(1, n, CV_64F);
  for (int i = 0; i < n; ++i) D.at<double>(0, i) = camera.params[4 + i];
  try {
    cv::FileStorage fs(".yml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
    fs << "image_width" << camera.width;
    fs << "image_height" << camera.height;
    fs << "camera_matrix" << K;
    fs << "distortion_coefficients" << D;
    fs << "distortion_model" << ToString(camera.model);
    *text = fs.releaseAndGetString();
  } catch (const cv::Exception& e) {
    return Status::Error(std::string("cannot format calibration: ") + e.err);
  }
  return Status::Ok();
}

Status WriteCalibration(const std::string& path, const Camera& camera) {
  std::string text;
  KERF_RETURN_IF_ERROR(FormatCalibration(camera, &text).WithContext(path));
  return WriteFileAtomically(path, text);
}

}  // namespace kerf
