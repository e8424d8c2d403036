// Internal to calibration_io: typed reads of YAML nodes with messages that
// name the field, the policy for keys a reader does not use, and the readers
// of each convention (calibration_io_opencv.cc, calibration_io_kalibr.cc).
#pragma once

#include <set>
#include <string>
#include <vector>

#include "server/core/calibration_io.h"
#include "server/core/camera_check.h"
#include "server/core/opencv_yaml.h"

namespace kerf::calibration_internal {

// A whole number in [min, max].
Status ReadInt(const YamlNode& node, const std::string& name, int min, int max, int* value);
// A finite number.
Status ReadNumber(const YamlNode& node, const std::string& name, double* value);
// A flow or block list of finite numbers.
Status ReadNumberList(const YamlNode& node, const std::string& name, std::vector<double>* values);

// An `!!opencv-matrix` (rows, cols, dt, data) or a ROS `{rows, cols, data}`
// map; values row-major. `tagged` says which form it was.
struct Matrix {
  int rows = 0, cols = 0;
  std::vector<double> data;
  bool tagged = false;
  double at(int r, int c) const { return data[static_cast<size_t>(r) * cols + c]; }
};
Status ReadMatrix(const YamlNode& node, const std::string& name, Matrix* matrix);

// Checks the keys of a map against the ones a reader understands and the
// ones known to be informational; any other key whose name suggests it
// could change the camera model is an error naming it (`where` prefixes the
// key, e.g. "cam0."). Other keys are skipped.
Status CheckKeys(const YamlNode& map, const std::set<std::string>& understood,
                 const std::set<std::string>& informational, const std::string& where);
bool CouldChangeCameraModel(const std::string& key);

// OpenCV FileStorage, TSLAM/UcoSLAM (fisheye_model) and ROS camera_info.
Status ReadOpenCvFamily(const YamlNode& root, Camera* camera, CalibrationSource* source,
                        CameraFieldNames* names);
// Kalibr camchain (cam0, cam1, ...).
bool LooksLikeKalibr(const YamlNode& root);
Status ReadKalibr(const YamlNode& root, Camera* camera, CalibrationSource* source,
                  CameraFieldNames* names);

}  // namespace kerf::calibration_internal
