#include "server/core/calibrate.h"

#include <algorithm>
#include <cctype>
#include <cfloat>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <opencv2/aruco.hpp>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "server/core/image_source.h"

namespace kerf {
namespace {

std::vector<std::string> Split(const std::string& text, char sep) {
  std::vector<std::string> parts;
  std::string part;
  std::istringstream in(text);
  while (std::getline(in, part, sep)) parts.push_back(part);
  if (!text.empty() && text.back() == sep) parts.push_back("");
  return parts;
}

bool ParseDouble(const std::string& s, double* v) {
  if (s.empty()) return false;
  char* end = nullptr;
  *v = std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size() && std::isfinite(*v);
}

bool ParseSize(const std::string& s, int* cols, int* rows) {
  const size_t x = s.find_first_of("xX");
  if (x == std::string::npos) return false;
  char* end = nullptr;
  const std::string a = s.substr(0, x), b = s.substr(x + 1);
  if (a.empty() || b.empty()) return false;
  *cols = static_cast<int>(std::strtol(a.c_str(), &end, 10));
  if (end != a.c_str() + a.size()) return false;
  *rows = static_cast<int>(std::strtol(b.c_str(), &end, 10));
  return end == b.c_str() + b.size();
}

std::string Upper(std::string s) {
  for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

// OpenCV's predefined dictionaries by name ("DICT_4X4_50" or "4x4_50").
bool DictionaryId(const std::string& name, int* id) {
  static const std::map<std::string, int> kIds = {
      {"4X4_50", cv::aruco::DICT_4X4_50},
      {"4X4_100", cv::aruco::DICT_4X4_100},
      {"4X4_250", cv::aruco::DICT_4X4_250},
      {"4X4_1000", cv::aruco::DICT_4X4_1000},
      {"5X5_50", cv::aruco::DICT_5X5_50},
      {"5X5_100", cv::aruco::DICT_5X5_100},
      {"5X5_250", cv::aruco::DICT_5X5_250},
      {"5X5_1000", cv::aruco::DICT_5X5_1000},
      {"6X6_50", cv::aruco::DICT_6X6_50},
      {"6X6_100", cv::aruco::DICT_6X6_100},
      {"6X6_250", cv::aruco::DICT_6X6_250},
      {"6X6_1000", cv::aruco::DICT_6X6_1000},
      {"7X7_50", cv::aruco::DICT_7X7_50},
      {"7X7_100", cv::aruco::DICT_7X7_100},
      {"7X7_250", cv::aruco::DICT_7X7_250},
      {"7X7_1000", cv::aruco::DICT_7X7_1000},
      {"ARUCO_ORIGINAL", cv::aruco::DICT_ARUCO_ORIGINAL},
      {"APRILTAG_16H5", cv::aruco::DICT_APRILTAG_16h5},
      {"APRILTAG_25H9", cv::aruco::DICT_APRILTAG_25h9},
      {"APRILTAG_36H10", cv::aruco::DICT_APRILTAG_36h10},
      {"APRILTAG_36H11", cv::aruco::DICT_APRILTAG_36h11},
  };
  std::string key = Upper(name);
  if (key.rfind("DICT_", 0) == 0) key = key.substr(5);
  auto it = kIds.find(key);
  if (it == kIds.end()) return false;
  *id = it->second;
  return true;
}

cv::Ptr<cv::aruco::CharucoBoard> MakeCharucoBoard(const BoardSpec& board) {
  int id = 0;
  DictionaryId(board.dictionary, &id);
  return cv::aruco::CharucoBoard::create(board.cols, board.rows, static_cast<float>(board.square),
                                         static_cast<float>(board.marker),
                                         cv::aruco::getPredefinedDictionary(id));
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

Rigid3d RigidFromRvecTvec(const cv::Vec3d& rvec, const cv::Vec3d& tvec) {
  Rigid3d T = Rigid3d::Identity();
  T.linear() = RotationFromAngleAxis(Eigen::Vector3d(rvec[0], rvec[1], rvec[2]));
  T.translation() = Eigen::Vector3d(tvec[0], tvec[1], tvec[2]);
  return T;
}

// Sum of squared reprojection errors of one view under `camera`; points the
// camera cannot project count as a 1000 px error.
double SquaredError(const Camera& camera, const Rigid3d& T_camera_board,
                    const BoardDetection& detection) {
  double sum = 0.0;
  for (size_t i = 0; i < detection.image_points.size(); ++i) {
    const cv::Point3f& o = detection.object_points[i];
    Eigen::Vector2d px;
    if (!camera.Project(T_camera_board * Eigen::Vector3d(o.x, o.y, o.z), &px)) {
      sum += 1e6;
      continue;
    }
    const double dx = px.x() - detection.image_points[i].x;
    const double dy = px.y() - detection.image_points[i].y;
    sum += dx * dx + dy * dy;
  }
  return sum;
}

// Pose of a view not in the final solve (a rejected one): PnP on the
// undistorted points, so it works for every model.
bool EstimatePose(const Camera& camera, const BoardDetection& detection, Rigid3d* T) {
  std::vector<cv::Point2d> normalized;
  std::vector<cv::Point3d> object;
  for (size_t i = 0; i < detection.image_points.size(); ++i) {
    Eigen::Vector2d n;
    if (!camera.Undistort(Eigen::Vector2d(detection.image_points[i].x, detection.image_points[i].y),
                          &n)) {
      continue;
    }
    normalized.emplace_back(n.x(), n.y());
    object.emplace_back(detection.object_points[i]);
  }
  if (normalized.size() < 4) return false;
  cv::Vec3d rvec, tvec;
  try {
    if (!cv::solvePnP(object, normalized, cv::Mat::eye(3, 3, CV_64F), cv::noArray(), rvec, tvec)) {
      return false;
    }
  } catch (const cv::Exception&) {
    return false;
  }
  *T = RigidFromRvecTvec(rvec, tvec);
  return true;
}

// One solve over the given views; fills the camera and each view's pose.
Status Solve(const CalibrationOptions& options, const std::vector<BoardDetection>& detections,
             const std::vector<int>& used, const cv::Size& size, Camera* camera,
             std::vector<Rigid3d>* poses) {
  std::vector<std::vector<cv::Point3f>> object;
  std::vector<std::vector<cv::Point2f>> image;
  for (int v : used) {
    object.push_back(detections[v].object_points);
    image.push_back(detections[v].image_points);
  }
  std::vector<cv::Vec3d> rvecs, tvecs;
  cv::Mat K, D;
  const cv::TermCriteria criteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 200,
                                  DBL_EPSILON);
  try {
    if (options.model == CameraModelType::kFisheye) {
      const int flags = cv::fisheye::CALIB_RECOMPUTE_EXTRINSIC | cv::fisheye::CALIB_FIX_SKEW;
      cv::fisheye::calibrate(object, image, size, K, D, rvecs, tvecs, flags, criteria);
    } else {
      int flags = 0;
      if (options.num_distortion == 4) flags |= cv::CALIB_FIX_K3;
      if (options.num_distortion == 8) flags |= cv::CALIB_RATIONAL_MODEL;
      cv::calibrateCamera(object, image, size, K, D, rvecs, tvecs, flags, criteria);
    }
  } catch (const cv::Exception& e) {
    return Status::Error(std::string("the OpenCV solver failed: ") + e.err);
  }
  K.convertTo(K, CV_64F);
  D.convertTo(D, CV_64F);
  std::vector<double> coeffs(D.begin<double>(), D.end<double>());
  if (options.model == CameraModelType::kFisheye) {
    coeffs.resize(4, 0.0);
    *camera = Camera::Fisheye(size.width, size.height, K.at<double>(0, 0), K.at<double>(1, 1),
                              K.at<double>(0, 2), K.at<double>(1, 2), coeffs);
  } else {
    coeffs.resize(static_cast<size_t>(options.num_distortion), 0.0);
    *camera = Camera::Pinhole(size.width, size.height, K.at<double>(0, 0), K.at<double>(1, 1),
                              K.at<double>(0, 2), K.at<double>(1, 2), coeffs);
  }
  std::string error;
  if (!camera->IsValid(&error))
    return Status::Error("the solver returned an invalid camera: " + error);
  poses->clear();
  for (size_t i = 0; i < rvecs.size(); ++i) poses->push_back(RigidFromRvecTvec(rvecs[i], tvecs[i]));
  return Status::Ok();
}

std::string Fixed(double v, int digits) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", digits, v);
  return buffer;
}

}  // namespace

std::vector<cv::Point3f> BoardSpec::AllCorners() const {
  std::vector<cv::Point3f> corners;
  if (type == Type::kCharuco) return MakeCharucoBoard(*this)->chessboardCorners;
  for (int j = 0; j < rows; ++j) {
    for (int i = 0; i < cols; ++i) {
      corners.emplace_back(static_cast<float>(i * square), static_cast<float>(j * square), 0.f);
    }
  }
  return corners;
}

std::string BoardSpec::ToString() const {
  std::ostringstream s;
  if (type == Type::kChessboard) {
    s << "chessboard:" << cols << "x" << rows << ":" << square;
  } else {
    s << "charuco:" << cols << "x" << rows << ":" << square << ":" << marker << ":" << dictionary;
  }
  return s.str();
}

Status ParseBoardSpec(const std::string& text, BoardSpec* board) {
  const std::vector<std::string> parts = Split(text, ':');
  auto fail = [&](const std::string& what) {
    return Status::Error("board '" + text + "': " + what +
                         " (expected chessboard:COLSxROWS:SQUARE or "
                         "charuco:COLSxROWS:SQUARE:MARKER:DICT)");
  };
  if (parts.empty()) return fail("empty");
  BoardSpec b;
  if (parts[0] == "chessboard") {
    b.type = BoardSpec::Type::kChessboard;
    if (parts.size() != 3) return fail("a chessboard takes 3 fields");
  } else if (parts[0] == "charuco") {
    b.type = BoardSpec::Type::kCharuco;
    if (parts.size() != 5) return fail("a ChArUco board takes 5 fields");
  } else {
    return fail("unknown board type '" + parts[0] + "'");
  }
  if (!ParseSize(parts[1], &b.cols, &b.rows))
    return fail("size '" + parts[1] + "' is not COLSxROWS");
  const int min_size = b.type == BoardSpec::Type::kChessboard ? 2 : 3;
  if (b.cols < min_size || b.rows < min_size || b.cols > 200 || b.rows > 200) {
    return fail("size must be at least " + std::to_string(min_size) + "x" +
                std::to_string(min_size));
  }
  if (b.type == BoardSpec::Type::kChessboard && b.cols == b.rows) {
    // A square inner-corner grid has a 90° ambiguity: OpenCV may number it
    // from any side, so poses would jump between views.
    return fail("a chessboard needs different corner counts per row and column");
  }
  if (!ParseDouble(parts[2], &b.square) || !(b.square > 0.0)) {
    return fail("square size '" + parts[2] + "' must be a positive number of metres");
  }
  if (b.type == BoardSpec::Type::kCharuco) {
    if (!ParseDouble(parts[3], &b.marker) || !(b.marker > 0.0) || !(b.marker < b.square)) {
      return fail("marker size '" + parts[3] + "' must be positive and below the square size");
    }
    int id;
    if (!DictionaryId(parts[4], &id)) return fail("unknown dictionary '" + parts[4] + "'");
    b.dictionary = parts[4];
    const int markers = (b.cols * b.rows) / 2;
    const int capacity = static_cast<int>(cv::aruco::getPredefinedDictionary(id)->bytesList.rows);
    if (markers > capacity) {
      return fail("the board needs " + std::to_string(markers) + " markers but " + parts[4] +
                  " has " + std::to_string(capacity));
    }
  }
  *board = b;
  return Status::Ok();
}

Status DetectBoard(const BoardSpec& board, const cv::Mat& image, BoardDetection* detection,
                   bool* found) {
  *found = false;
  *detection = BoardDetection();
  if (image.empty()) return Status::Error("empty image");
  cv::Mat grey;
  if (image.channels() == 3) {
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  } else if (image.channels() == 1) {
    grey = image;
  } else {
    return Status::Error("image must have 1 or 3 channels");
  }
  if (grey.depth() != CV_8U) return Status::Error("image must be 8-bit");
  try {
    if (board.type == BoardSpec::Type::kChessboard) {
      const cv::Size pattern(board.cols, board.rows);
      std::vector<cv::Point2f> corners;
      bool ok = cv::findChessboardCorners(
          grey, pattern, corners, cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE);
      if (ok) {
        // The window scales with the corner spacing so it never reaches the
        // next corner on small boards.
        double spacing = 1e9;
        for (int j = 0; j < board.rows; ++j) {
          for (int i = 0; i + 1 < board.cols; ++i) {
            spacing = std::min<double>(
                spacing, cv::norm(corners[j * board.cols + i + 1] - corners[j * board.cols + i]));
          }
        }
        const int half = std::clamp(static_cast<int>(spacing * 0.4), 2, 11);
        cv::cornerSubPix(
            grey, corners, cv::Size(half, half), cv::Size(-1, -1),
            cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-4));
      } else {
        // The sector-based detector copes better with strong distortion and
        // blur (not exhaustive: that takes seconds on an image without a board).
        ok = cv::findChessboardCornersSB(grey, pattern, corners, cv::CALIB_CB_ACCURACY);
      }
      if (!ok) return Status::Ok();
      const std::vector<cv::Point3f> all = board.AllCorners();
      for (size_t k = 0; k < corners.size(); ++k) {
        detection->image_points.push_back(corners[k]);
        detection->object_points.push_back(all[k]);
        detection->ids.push_back(static_cast<int>(k));
      }
      *found = true;
      return Status::Ok();
    }
    const cv::Ptr<cv::aruco::CharucoBoard> charuco = MakeCharucoBoard(board);
    std::vector<std::vector<cv::Point2f>> marker_corners;
    std::vector<int> marker_ids;
    cv::Ptr<cv::aruco::DetectorParameters> params = cv::aruco::DetectorParameters::create();
    cv::aruco::detectMarkers(grey, charuco->dictionary, marker_corners, marker_ids, params);
    if (marker_ids.empty()) return Status::Ok();
    std::vector<cv::Point2f> corners;
    std::vector<int> ids;
    cv::aruco::interpolateCornersCharuco(marker_corners, marker_ids, grey, charuco, corners, ids);
    if (ids.size() < 6) return Status::Ok();
    // Re-refine with a window that stays inside the white gap between a
    // corner and the neighbouring markers (OpenCV's own refinement reaches
    // the marker edges, which biases corners on tilted views).
    double marker_px = 0.0;
    for (const auto& quad : marker_corners) {
      for (int k = 0; k < 4; ++k) marker_px += cv::norm(quad[k] - quad[(k + 1) % 4]);
    }
    marker_px /= 4.0 * marker_corners.size();
    const double gap_px = marker_px * (board.square - board.marker) / (2.0 * board.marker);
    const int half = std::clamp(static_cast<int>(gap_px * 0.8), 2, 11);
    cv::cornerSubPix(grey, corners, cv::Size(half, half), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-4));
    for (size_t k = 0; k < ids.size(); ++k) {
      detection->image_points.push_back(corners[k]);
      detection->object_points.push_back(charuco->chessboardCorners[ids[k]]);
      detection->ids.push_back(ids[k]);
    }
    *found = true;
  } catch (const cv::Exception& e) {
    return Status::Error(std::string("board detection failed: ") + e.err);
  }
  return Status::Ok();
}

Status CalibrationOptions::Check() const {
  if (model == CameraModelType::kPinholeRadTan && num_distortion != 4 && num_distortion != 5 &&
      num_distortion != 8) {
    return Status::Error("num_distortion must be 4, 5 or 8 for pinhole, got " +
                         std::to_string(num_distortion));
  }
  if (!(outlier_factor > 1.0)) return Status::Error("outlier_factor must be > 1");
  if (!(outlier_min_rms >= 0.0)) return Status::Error("outlier_min_rms must be >= 0");
  if (max_rejection_rounds < 0) return Status::Error("max_rejection_rounds must be >= 0");
  if (min_views < 3) return Status::Error("min_views must be >= 3");
  if (min_points_per_view < 6) return Status::Error("min_points_per_view must be >= 6");
  return Status::Ok();
}

Status CalibrateFromDetections(const CalibrationOptions& options,
                               const std::vector<BoardDetection>& detections,
                               const cv::Size& image_size, const std::vector<std::string>& names,
                               CalibrationSummary* summary) {
  KERF_RETURN_IF_ERROR(options.Check().WithContext("calibration options"));
  if (image_size.width <= 0 || image_size.height <= 0) {
    return Status::Error("calibration: image size must be positive");
  }
  CalibrationSummary result;
  result.views.resize(detections.size());
  std::vector<int> used;
  for (size_t v = 0; v < detections.size(); ++v) {
    CalibrationView& view = result.views[v];
    view.name = v < names.size() && !names[v].empty() ? names[v] : "view " + std::to_string(v);
    const BoardDetection& d = detections[v];
    if (d.image_points.size() != d.object_points.size()) {
      return Status::Error("calibration: " + view.name + " has mismatched point lists");
    }
    view.num_points = static_cast<int>(d.image_points.size());
    view.detected = view.num_points > 0;
    if (!view.detected) {
      view.note = "no board";
    } else if (view.num_points < options.min_points_per_view) {
      view.note = "too few points";
    } else {
      used.push_back(static_cast<int>(v));
    }
  }
  if (static_cast<int>(used.size()) < options.min_views) {
    return Status::Error("calibration: only " + std::to_string(used.size()) +
                         " views with the board (need " + std::to_string(options.min_views) + ")");
  }

  std::vector<Rigid3d> poses;
  Camera camera;
  for (int round = 0;; ++round) {
    KERF_RETURN_IF_ERROR(
        Solve(options, detections, used, image_size, &camera, &poses).WithContext("calibration"));
    std::vector<double> rms(used.size());
    for (size_t k = 0; k < used.size(); ++k) {
      rms[k] = std::sqrt(SquaredError(camera, poses[k], detections[used[k]]) /
                         detections[used[k]].image_points.size());
    }
    if (round >= options.max_rejection_rounds) break;
    const double threshold =
        std::max(options.outlier_min_rms, options.outlier_factor * Median(rms));
    std::vector<int> keep;
    for (size_t k = 0; k < used.size(); ++k) {
      if (rms[k] <= threshold) {
        keep.push_back(used[k]);
      } else {
        result.views[used[k]].note =
            "rejected: " + Fixed(rms[k], 2) + " px > " + Fixed(threshold, 2) + " px";
      }
    }
    if (keep.size() == used.size()) break;
    if (static_cast<int>(keep.size()) < options.min_views) {
      // Not enough left to reject them all: keep the set as it is.
      for (int v : used) result.views[v].note.clear();
      break;
    }
    used = keep;
  }

  // Final per-view figures under the final camera.
  double sum = 0.0;
  size_t points = 0;
  for (size_t k = 0; k < used.size(); ++k) {
    CalibrationView& view = result.views[used[k]];
    view.used = true;
    view.note.clear();
    view.T_camera_board = poses[k];
    const double sq = SquaredError(camera, poses[k], detections[used[k]]);
    view.rms = std::sqrt(sq / view.num_points);
    sum += sq;
    points += static_cast<size_t>(view.num_points);
  }
  for (size_t v = 0; v < detections.size(); ++v) {
    CalibrationView& view = result.views[v];
    if (view.used || !view.detected) continue;
    if (EstimatePose(camera, detections[v], &view.T_camera_board)) {
      view.rms = std::sqrt(SquaredError(camera, view.T_camera_board, detections[v]) /
                           std::max(1, view.num_points));
    }
  }
  result.camera = camera;
  result.num_used = static_cast<int>(used.size());
  result.rms = std::sqrt(sum / std::max<size_t>(points, 1));
  *summary = std::move(result);
  return Status::Ok();
}

std::string CalibrationSummary::BriefReport() const {
  std::ostringstream s;
  s << "model " << ToString(camera.model) << " (" << camera.num_distortion
    << " distortion coefficients), " << camera.width << "x" << camera.height << "\n";
  s << "fx " << Fixed(camera.fx(), 3) << "  fy " << Fixed(camera.fy(), 3) << "  cx "
    << Fixed(camera.cx(), 3) << "  cy " << Fixed(camera.cy(), 3) << "\n";
  s << "distortion";
  for (int i = 0; i < camera.num_distortion; ++i) s << " " << camera.params[4 + i];
  s << "\n";
  s << "RMS reprojection error " << Fixed(rms, 4) << " px over " << num_used << " of "
    << views.size() << " views\n";
  for (const CalibrationView& v : views) {
    s << "  " << v.name << ": ";
    if (!v.detected) {
      s << "no board\n";
      continue;
    }
    s << v.num_points << " points, RMS " << Fixed(v.rms, 4) << " px, " << (v.used ? "used" : v.note)
      << "\n";
  }
  for (const std::string& why : skipped_images) s << "  skipped: " << why << "\n";
  return s.str();
}

Status CalibrateFromImages(const CalibrationOptions& options, const BoardSpec& board,
                           const std::string& images, CalibrationSummary* summary,
                           const CalibrationProgress& progress) {
  KERF_RETURN_IF_ERROR(options.Check().WithContext("calibration options"));
  ImageSourceOptions source_options;
  source_options.grayscale = true;
  std::unique_ptr<ImageSource> source;
  KERF_RETURN_IF_ERROR(OpenImageSource(images, source_options, &source));
  const int count = static_cast<int>(source->FrameCount());
  std::vector<BoardDetection> detections;
  std::vector<std::string> names;
  cv::Size size;
  std::vector<std::string> bad_frames;  // skipped, and listed in the summary
  while (true) {
    Frame frame;
    bool end = false;
    KERF_RETURN_IF_ERROR(NextGoodFrame(source.get(), &frame, &end, [&](const Status& why) {
      bad_frames.push_back(why.message());
    }));
    if (end) break;
    const std::string name =
        frame.name.empty() ? "frame " + std::to_string(frame.index) : frame.name;
    if (size.area() == 0) {
      size = frame.image.size();
    } else if (frame.image.size() != size) {
      return Status::Error(name + " is " + std::to_string(frame.image.cols) + "x" +
                           std::to_string(frame.image.rows) + " but the first image is " +
                           std::to_string(size.width) + "x" + std::to_string(size.height));
    }
    BoardDetection detection;
    bool found = false;
    KERF_RETURN_IF_ERROR(DetectBoard(board, frame.image, &detection, &found).WithContext(name));
    detections.push_back(std::move(detection));
    names.push_back(name);
    if (progress) progress(static_cast<int>(frame.index), count, name, found);
  }
  const Status calibrated =
      CalibrateFromDetections(options, detections, size, names, summary).WithContext(images);
  if (!calibrated.ok() && !bad_frames.empty()) {
    return Status::Error(calibrated.message() + " (" + std::to_string(bad_frames.size()) +
                         " images skipped, the first: " + bad_frames[0] + ")");
  }
  KERF_RETURN_IF_ERROR(calibrated);
  summary->skipped_images = std::move(bad_frames);
  return Status::Ok();
}

}  // namespace kerf
