// Camera calibration files in the conventions users already have. The
// convention is recognised from the keys; every file is checked semantically
// (camera_check.h) so a camera that cannot be right is refused at load, with
// the field named.
//
// OpenCV FileStorage YAML (cv::FileStorage, `kerf calibrate`, TSLAM):
//   %YAML:1.0
//   ---
//   image_width: 1280
//   image_height: 720
//   camera_matrix: !!opencv-matrix          # 3x3: fx 0 cx; 0 fy cy; 0 0 1
//      rows: 3
//      cols: 3
//      dt: d
//      data: [ 561.8, 0., 643.5, 0., 561.5, 344.3, 0., 0., 1. ]
//   distortion_coefficients: !!opencv-matrix   # 1xN or Nx1
//      rows: 1
//      cols: 5
//      dt: d
//      data: [ -0.248, 0.0746, 2.0e-04, 2.3e-04, -0.0105 ]
//   distortion_model: fisheye               # optional; default pinhole
// TSLAM / UcoSLAM / OpenCV's calibration sample: the same keys (also
//   `image_Width`, `Camera_Matrix`, `Distortion_Coefficients`) with
//   `fisheye_model: 1` selecting Kannala–Brandt (4 coefficients; TSLAM pads
//   them to 5 with a zero, accepted), `fisheye_model: 0` pinhole.
// ROS camera_info (camera_calibration's output): `camera_name`,
//   `camera_matrix: {rows, cols, data}`, `distortion_model: plumb_bob |
//   rational_polynomial | equidistant`, `distortion_coefficients`,
//   `rectification_matrix`, `projection_matrix`. Kerf reads raw images, so
//   the raw model (camera_matrix + distortion) is used; R and P describe the
//   rectified image and are validated, and noted when they are not trivial.
// Kalibr camchain: `cam0: {camera_model: pinhole, intrinsics: [fu, fv, pu,
//   pv], distortion_model: radtan | equidistant | none, distortion_coeffs,
//   resolution: [w, h]}`; cam0 is read, other cameras are noted.
//
// A key that could change the camera model (its name mentions the model,
// distortion, projection, intrinsics, a mirror, rolling shutter, ...) but is
// not understood makes the file an error naming the key: never skipped.
// Other keys (calibration_time, avg_reprojection_error, rostopic, ...) are
// skipped. Pinhole takes 4, 5 or 8 coefficients (k1 k2 p1 p2 [k3 [k4 k5
// k6]]), fisheye exactly 4 (k1..k4 of cv::fisheye). Skew is not modelled: a
// non-zero camera_matrix(0,1) is an error. Reading uses Kerf's own reader
// (opencv_yaml.h); writing uses cv::FileStorage. XML/JSON are refused.
#pragma once

#include <string>
#include <vector>

#include "server/core/camera.h"
#include "server/core/status.h"

namespace kerf {

// Where a camera came from, for the one line every command prints.
struct CalibrationSource {
  std::string path;
  // "OpenCV", "TSLAM fisheye_model: 1", "ROS camera_info 'narrow_stereo'",
  // "Kalibr cam0", ...
  std::string convention;
  // What the reader decided that a user should know (one clause each).
  std::vector<std::string> notes;
};

// Reads a calibration file. Errors name the file and the field.
Status ReadCalibration(const std::string& path, Camera* camera,
                       CalibrationSource* source = nullptr);

// Parses calibration text (same formats); `source_name` is used in messages.
Status ParseCalibration(const std::string& text, const std::string& source_name, Camera* camera,
                        CalibrationSource* source = nullptr);

// "fisheye (Kannala-Brandt, 4 coefficients) 1280x720".
std::string DescribeCameraModel(const Camera& camera);
// "camera: fisheye (Kannala-Brandt, 4 coefficients) 1280x720 from FILE
// (TSLAM fisheye_model: 1)" and the notes: what commands print on stderr.
std::string DescribeCalibration(const Camera& camera, const CalibrationSource& source);

// The file contents WriteCalibration writes (checks the camera first).
Status FormatCalibration(const Camera& camera, std::string* text);

// Writes the camera atomically (temporary file, fsync, rename); as many
// distortion coefficients as `camera.num_distortion`, doubles at full
// precision, `distortion_model` always present.
Status WriteCalibration(const std::string& path, const Camera& camera);

}  // namespace kerf
