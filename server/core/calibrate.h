// Camera calibration from images of a planar board (chessboard or ChArUco),
// with per-view reprojection errors and rejection of outlier views.
//
//   BoardSpec board;
//   KERF_RETURN_IF_ERROR(ParseBoardSpec("chessboard:9x6:0.025", &board));
//   CalibrationOptions options;            // pinhole, 5 coefficients
//   CalibrationSummary summary;
//   KERF_RETURN_IF_ERROR(CalibrateFromImages(options, board, "shots/*.jpg", &summary));
//   std::cout << summary.BriefReport();
//   KERF_RETURN_IF_ERROR(WriteCalibration("calib.yml", summary.camera));
//
// The solvers are OpenCV's (cv::calibrateCamera, cv::fisheye::calibrate);
// this file adds board parsing and detection, the outlier loop and reporting.
#pragma once

#include <functional>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "server/core/camera.h"
#include "server/core/geometry.h"
#include "server/core/status.h"

namespace kerf {

struct BoardSpec {
  enum class Type { kChessboard, kCharuco };
  Type type = Type::kChessboard;
  // Chessboard: inner corners per row and column (9x6 for a 10x7-square
  // board). ChArUco: squares per row and column (its inner corners are
  // (cols-1) x (rows-1)).
  int cols = 9;
  int rows = 6;
  double square = 0.025;  // square side, metres
  double marker = 0.0;    // ChArUco marker side, metres (< square)
  // ChArUco dictionary, OpenCV's name: DICT_4X4_50 ... DICT_7X7_1000,
  // DICT_ARUCO_ORIGINAL, DICT_APRILTAG_36h11 (the "DICT_" may be left out,
  // case does not matter).
  std::string dictionary;

  // Board points in the board frame (z = 0, x along cols, y along rows,
  // metres): chessboard corner (i, j) at (i, j) * square; ChArUco corner id k
  // at OpenCV's chessboardCorners[k].
  std::vector<cv::Point3f> AllCorners() const;
  std::string ToString() const;
};

// "chessboard:COLSxROWS:SQUARE" or "charuco:COLSxROWS:SQUARE:MARKER:DICT";
// errors name the part that is wrong.
Status ParseBoardSpec(const std::string& text, BoardSpec* board);

// The board points found in one image.
struct BoardDetection {
  std::vector<cv::Point2f> image_points;   // pixels, OpenCV convention
  std::vector<cv::Point3f> object_points;  // board frame, metres
  std::vector<int> ids;                    // corner index on the board
};

// Detects the board: chessboard via cv::findChessboardCorners (+ cornerSubPix,
// falling back to findChessboardCornersSB), ChArUco via marker detection and
// corner interpolation (at least 6 corners). `found` false (with OK) when the
// board is not in the image.
Status DetectBoard(const BoardSpec& board, const cv::Mat& image, BoardDetection* detection,
                   bool* found);

struct CalibrationOptions {
  CameraModelType model = CameraModelType::kPinholeRadTan;
  // Pinhole distortion coefficients to estimate: 4 (k1 k2 p1 p2), 5 (+k3) or
  // 8 (rational). Fisheye always estimates 4.
  int num_distortion = 5;
  // A view is an outlier when its RMS error exceeds
  // max(outlier_min_rms, outlier_factor * median view RMS), pixels.
  double outlier_factor = 3.0;
  double outlier_min_rms = 0.5;
  // Rounds of reject-and-recalibrate; 0 disables rejection.
  int max_rejection_rounds = 3;
  // Fewest views to calibrate from (rejection never goes below it).
  int min_views = 4;
  // Fewest points a view must have to be used.
  int min_points_per_view = 6;

  Status Check() const;
};

struct CalibrationView {
  std::string name;  // file name, or "view N"
  bool detected = false;
  int num_points = 0;
  double rms = 0.0;   // reprojection RMS under the final camera, pixels
  bool used = false;  // false: not detected, too few points, or rejected
  std::string note;   // why not used
  Rigid3d T_camera_board = Rigid3d::Identity();
};

struct CalibrationSummary {
  Camera camera;
  double rms = 0.0;  // over the used views' points, pixels
  int num_used = 0;
  std::vector<CalibrationView> views;
  // Images that did not decode (empty, corrupt, oversized): skipped, with why.
  std::vector<std::string> skipped_images;
  // Multi-line: the camera, the RMS, then one line per view.
  std::string BriefReport() const;
};

// Calibrates from detections (one per view; views with `found` false carry
// an empty detection). `names` (optional) labels the views.
Status CalibrateFromDetections(const CalibrationOptions& options,
                               const std::vector<BoardDetection>& detections,
                               const cv::Size& image_size, const std::vector<std::string>& names,
                               CalibrationSummary* summary);

// Progress: called after each image with (index, count, name, found).
using CalibrationProgress = std::function<void(int, int, const std::string&, bool)>;

// Reads the images (any ImageSource URI: "DIR/*.jpg", a folder, a video),
// detects the board in each and calibrates. All images must share one size.
Status CalibrateFromImages(const CalibrationOptions& options, const BoardSpec& board,
                           const std::string& images, CalibrationSummary* summary,
                           const CalibrationProgress& progress = nullptr);

}  // namespace kerf
