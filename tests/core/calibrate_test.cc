// Calibration against ground truth: boards rendered under known cameras
// (pinhole with strong barrel distortion, a ~140° fisheye), calibrated from
// the rendered images, intrinsics compared with the truth and a held-out
// view reprojected.
//
// The renderer (tests/core/board_render.h) is the test's own (inverse mapping
// through Camera::Unproject, ray-plane intersection, 3x3 supersampling) so
// the test depends on nothing but kerf_core.
#include "server/core/calibrate.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <numbers>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "tests/core/board_render.h"
#include "tests/core/view_pose.h"
#include "tests/support/test_env.h"

namespace kerf {
namespace {

using namespace test_boards;  // NOLINT: the test's renderer

struct Scenario {
  std::string name;
  Camera truth;
  double depth_min, depth_max;
};

void PrintTo(const Scenario& s, std::ostream* os) { *os << s.name; }

class ChessboardCalibrationTest : public ::testing::TestWithParam<Scenario> {};

TEST_P(ChessboardCalibrationTest, RecoversTheCameraFromRenderedViews) {
  const Scenario& scenario = GetParam();
  const Camera& truth = scenario.truth;
  BoardSpec board;
  ASSERT_TRUE(ParseBoardSpec("chessboard:9x6:0.025", &board).ok());
  const ChessboardAlbedo albedo{board.cols, board.rows, board.square};
  const double sq = board.square;
  // The outer corners of the white margin must stay in view.
  const std::vector<Eigen::Vector3d> extent = {{-2 * sq, -2 * sq, 0},
                                               {(board.cols + 1) * sq, -2 * sq, 0},
                                               {-2 * sq, (board.rows + 1) * sq, 0},
                                               {(board.cols + 1) * sq, (board.rows + 1) * sq, 0}};
  const Eigen::Vector3d centre((board.cols - 1) * sq / 2, (board.rows - 1) * sq / 2, 0);
  std::mt19937 rng(20261212);
  const int kViews = 16;  // the last is held out
  const std::vector<Rigid3d> poses =
      BoardPoses(truth, extent, centre, scenario.depth_min, scenario.depth_max, kViews,
                 Eigen::Matrix3d::Identity(), &rng);
  ASSERT_EQ(static_cast<int>(poses.size()), kViews);
  const RayGrid rays = MakeRays(truth, 3);

  // Calibration views go through files and the full image-source path.
  const std::filesystem::path dir = testing::TempDir();
  cv::Mat held_out;
  for (int v = 0; v < kViews; ++v) {
    const cv::Mat image = Render(rays, poses[v], albedo, &rng);
    if (v + 1 == kViews) {
      held_out = image;
    } else {
      char name[32];
      std::snprintf(name, sizeof(name), "view%02d.png", v);
      ASSERT_TRUE(cv::imwrite((dir / name).string(), image));
    }
  }
  CalibrationOptions options;
  options.model = truth.model;
  options.num_distortion = truth.num_distortion;
  CalibrationSummary summary;
  int progress_calls = 0;
  const Status status =
      CalibrateFromImages(options, board, (dir / "*.png").string(), &summary,
                          [&](int, int, const std::string&, bool) { ++progress_calls; });
  ASSERT_TRUE(status.ok()) << status.message();
  std::printf("%s\n%s", scenario.name.c_str(), summary.BriefReport().c_str());
  EXPECT_EQ(progress_calls, kViews - 1);
  EXPECT_GE(summary.num_used, kViews - 6);
  EXPECT_LT(summary.rms, 0.2);

  const Camera& est = summary.camera;
  EXPECT_EQ(est.model, truth.model);
  EXPECT_NEAR(est.fx(), truth.fx(), 0.005 * truth.fx());
  EXPECT_NEAR(est.fy(), truth.fy(), 0.005 * truth.fy());
  EXPECT_NEAR(est.cx(), truth.cx(), 0.005 * truth.cx());
  EXPECT_NEAR(est.cy(), truth.cy(), 0.005 * truth.cy());

  // Used views' poses agree with the truth (views are named in file order).
  for (size_t v = 0; v < summary.views.size(); ++v) {
    if (!summary.views[v].used) continue;
    const Rigid3d& T = summary.views[v].T_camera_board;
    // OpenCV may number a chessboard from the opposite corner: compare the
    // board centre's position, which is the same either way.
    EXPECT_LT((T * centre - poses[v] * centre).norm(), 0.005) << summary.views[v].name;
  }

  // Held-out view: detect, pose from the calibrated camera, reproject.
  BoardDetection detection;
  bool found = false;
  ASSERT_TRUE(DetectBoard(board, held_out, &detection, &found).ok());
  ASSERT_TRUE(found);
  // The held-out view's pose under the estimate, then its reprojection.
  Rigid3d T;
  ASSERT_TRUE(test_boards::ViewPose(est, detection, &T));
  const auto& object = detection.object_points;
  double sum = 0.0, detect_sum = 0.0;
  for (size_t i = 0; i < object.size(); ++i) {
    const Eigen::Vector3d p(object[i].x, object[i].y, object[i].z);
    Eigen::Vector2d px, px_true;
    ASSERT_TRUE(est.Project(T * p, &px));
    const Eigen::Vector2d observed(detection.image_points[i].x, detection.image_points[i].y);
    sum += (px - observed).squaredNorm();
    // Detection accuracy against the exact projection (the renderer's check).
    ASSERT_TRUE(truth.Project(poses.back() * p, &px_true));
    const double d1 = (px_true - observed).norm();
    // The chessboard may be numbered from the opposite corner.
    const Eigen::Vector3d p_flip((board.cols - 1) * sq - p.x(), (board.rows - 1) * sq - p.y(), 0);
    ASSERT_TRUE(truth.Project(poses.back() * p_flip, &px_true));
    detect_sum += std::min(d1, (px_true - observed).norm());
  }
  const double held_out_rms = std::sqrt(sum / object.size());
  const double detect_mean = detect_sum / object.size();
  std::printf("%s: held-out RMS %.4f px, corner detection mean error %.4f px\n",
              scenario.name.c_str(), held_out_rms, detect_mean);
  EXPECT_LT(held_out_rms, 0.3);
  EXPECT_LT(detect_mean, 0.15);
}

INSTANTIATE_TEST_SUITE_P(Models, ChessboardCalibrationTest,
                         ::testing::Values(
                             // Strong barrel distortion, like TSLAM's RunCam file (k1 = -0.25).
                             Scenario{"pinhole5",
                                      Camera::Pinhole(640, 480, 420.0, 418.0, 322.3, 241.7,
                                                      {-0.25, 0.075, 8e-4, -5e-4, -0.01}),
                                      0.28, 0.45},
                             // theta_d at the left/right edge 320 / 230 = 1.39 rad: ~150° across.
                             Scenario{"fisheye",
                                      Camera::Fisheye(640, 480, 230.0, 230.0, 318.5, 242.2,
                                                      {0.03, -0.01, 0.002, -3e-4}),
                                      0.17, 0.30}),
                         [](const auto& info) { return info.param.name; });

TEST(CharucoCalibration, RecoversPinholeIntrinsics) {
  BoardSpec board;
  ASSERT_TRUE(ParseBoardSpec("charuco:9x7:0.025:0.018:DICT_4X4_50", &board).ok());
  const auto charuco = cv::aruco::CharucoBoard::create(
      board.cols, board.rows, static_cast<float>(board.square), static_cast<float>(board.marker),
      cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50));
  const int ppsq = 60;  // texture pixels per square
  cv::Mat texture;
  charuco->draw(cv::Size(board.cols * ppsq, board.rows * ppsq), texture, 0, 1);
  // Where OpenCV puts its corner ids in the drawn texture: detect them there
  // and fit texel = A * board + b (which also reveals a flipped y axis).
  BoardDetection flat;
  bool found = false;
  cv::Mat padded;
  cv::copyMakeBorder(texture, padded, ppsq, ppsq, ppsq, ppsq, cv::BORDER_CONSTANT, 255);
  ASSERT_TRUE(DetectBoard(board, padded, &flat, &found).ok());
  ASSERT_TRUE(found);
  std::vector<cv::Point2f> src, dst;
  for (size_t i = 0; i < flat.ids.size(); ++i) {
    src.emplace_back(flat.object_points[i].x, flat.object_points[i].y);
    dst.emplace_back(flat.image_points[i].x - ppsq, flat.image_points[i].y - ppsq);
  }
  const cv::Mat A = cv::estimateAffine2D(src, dst);
  ASSERT_FALSE(A.empty());
  const double a00 = A.at<double>(0, 0), a01 = A.at<double>(0, 1), a10 = A.at<double>(1, 0),
               a11 = A.at<double>(1, 1), b0 = A.at<double>(0, 2), b1 = A.at<double>(1, 2);
  const bool flipped = a00 * a11 - a01 * a10 < 0;
  // Texel lookup (nearest is enough at 60 texels per square) with a white margin.
  auto albedo = [&](double x, double y) {
    const double u = a00 * x + a01 * y + b0, v = a10 * x + a11 * y + b1;
    const int iu = static_cast<int>(std::floor(u)), iv = static_cast<int>(std::floor(v));
    if (iu < -ppsq || iv < -ppsq || iu >= texture.cols + ppsq || iv >= texture.rows + ppsq) {
      return -1.0;
    }
    if (iu < 0 || iv < 0 || iu >= texture.cols || iv >= texture.rows) return 1.0;
    return texture.at<uint8_t>(iv, iu) / 255.0;
  };

  const Camera truth =
      Camera::Pinhole(640, 480, 500.0, 502.0, 318.0, 243.0, {-0.15, 0.04, 0.0, 0.0, 0.0});
  // Board-frame extent of the texture plus margin, via the inverse affine.
  const cv::Mat Ainv = [&] {
    cv::Mat inv;
    cv::invertAffineTransform(A, inv);
    return inv;
  }();
  std::vector<Eigen::Vector3d> extent;
  for (const cv::Point2d t : {cv::Point2d(-ppsq, -ppsq), cv::Point2d(texture.cols + ppsq, -ppsq),
                              cv::Point2d(-ppsq, texture.rows + ppsq),
                              cv::Point2d(texture.cols + ppsq, texture.rows + ppsq)}) {
    extent.emplace_back(
        Ainv.at<double>(0, 0) * t.x + Ainv.at<double>(0, 1) * t.y + Ainv.at<double>(0, 2),
        Ainv.at<double>(1, 0) * t.x + Ainv.at<double>(1, 1) * t.y + Ainv.at<double>(1, 2), 0.0);
  }
  const Eigen::Vector3d centre = (extent[0] + extent[3]) / 2;
  // A flipped texture axis means the printed face looks along -z.
  const Eigen::Matrix3d flip =
      flipped ? Eigen::Matrix3d(Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitX()))
              : Eigen::Matrix3d::Identity();
  std::mt19937 rng(7);
  const std::vector<Rigid3d> poses = BoardPoses(truth, extent, centre, 0.42, 0.6, 16, flip, &rng);
  ASSERT_EQ(poses.size(), 16u);
  const RayGrid rays = MakeRays(truth, 3);
  std::vector<BoardDetection> detections;
  for (const Rigid3d& T : poses) {
    BoardDetection d;
    bool ok = false;
    ASSERT_TRUE(DetectBoard(board, Render(rays, T, albedo, &rng), &d, &ok).ok());
    detections.push_back(ok ? d : BoardDetection());
  }
  CalibrationOptions options;
  CalibrationSummary summary;
  const Status status =
      CalibrateFromDetections(options, detections, cv::Size(640, 480), {}, &summary);
  ASSERT_TRUE(status.ok()) << status.message();
  std::printf("charuco\n%s", summary.BriefReport().c_str());
  EXPECT_GE(summary.num_used, 12);
  EXPECT_LT(summary.rms, 0.3);
  EXPECT_NEAR(summary.camera.fx(), truth.fx(), 0.005 * truth.fx());
  EXPECT_NEAR(summary.camera.fy(), truth.fy(), 0.005 * truth.fy());
  EXPECT_NEAR(summary.camera.cx(), truth.cx(), 0.005 * truth.cx());
  EXPECT_NEAR(summary.camera.cy(), truth.cy(), 0.005 * truth.cy());
}

TEST(Calibration, OutlierViewIsRejected) {
  // Exact synthetic detections (no rendering) plus one view whose points are
  // shifted by 3 px: it must be rejected and the rest fit to ~0.
  const Camera truth = Camera::Pinhole(640, 480, 500, 500, 320, 240, {-0.1, 0.01, 0, 0, 0});
  BoardSpec board;
  ASSERT_TRUE(ParseBoardSpec("chessboard:9x6:0.025", &board).ok());
  const double sq = board.square;
  const std::vector<Eigen::Vector3d> extent = {{-sq, -sq, 0},
                                               {board.cols * sq, -sq, 0},
                                               {-sq, board.rows * sq, 0},
                                               {board.cols * sq, board.rows * sq, 0}};
  const Eigen::Vector3d centre((board.cols - 1) * sq / 2, (board.rows - 1) * sq / 2, 0);
  std::mt19937 rng(3);
  const std::vector<Rigid3d> poses =
      BoardPoses(truth, extent, centre, 0.3, 0.5, 10, Eigen::Matrix3d::Identity(), &rng);
  ASSERT_EQ(poses.size(), 10u);
  std::vector<BoardDetection> detections(poses.size());
  std::normal_distribution<double> noise(0.0, 0.05);
  for (size_t v = 0; v < poses.size(); ++v) {
    for (const cv::Point3f& o : board.AllCorners()) {
      Eigen::Vector2d px;
      ASSERT_TRUE(truth.Project(poses[v] * Eigen::Vector3d(o.x, o.y, o.z), &px));
      const double shift = v == 4 ? 3.0 * ((&o - &board.AllCorners()[0]) % 2 ? 1 : -1) : 0.0;
      detections[v].object_points.push_back(o);
      detections[v].image_points.emplace_back(px.x() + noise(rng) + shift, px.y() + noise(rng));
    }
  }
  detections.push_back(BoardDetection());  // an image without the board
  CalibrationOptions options;
  CalibrationSummary summary;
  ASSERT_TRUE(CalibrateFromDetections(options, detections, cv::Size(640, 480), {}, &summary).ok());
  std::printf("%s", summary.BriefReport().c_str());
  EXPECT_FALSE(summary.views[4].used);
  EXPECT_NE(summary.views[4].note.find("rejected"), std::string::npos);
  EXPECT_GT(summary.views[4].rms, 1.0);
  EXPECT_FALSE(summary.views[10].detected);
  EXPECT_EQ(summary.num_used, 9);
  EXPECT_LT(summary.rms, 0.1);
  EXPECT_NEAR(summary.camera.fx(), 500, 0.005 * 500);
}

TEST(Calibration, TooFewViewsIsAnError) {
  CalibrationSummary summary;
  const Status status =
      CalibrateFromDetections({}, std::vector<BoardDetection>(3), cv::Size(640, 480), {}, &summary);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("only 0 views"), std::string::npos) << status.message();
}

TEST(BoardSpec, ParsesAndRejects) {
  BoardSpec b;
  ASSERT_TRUE(ParseBoardSpec("chessboard:9x6:0.025", &b).ok());
  EXPECT_EQ(b.type, BoardSpec::Type::kChessboard);
  EXPECT_EQ(b.cols, 9);
  EXPECT_EQ(b.rows, 6);
  EXPECT_DOUBLE_EQ(b.square, 0.025);
  EXPECT_EQ(b.AllCorners().size(), 54u);
  EXPECT_FLOAT_EQ(b.AllCorners()[10].x, 0.025f);
  EXPECT_FLOAT_EQ(b.AllCorners()[10].y, 0.025f);
  ASSERT_TRUE(ParseBoardSpec("charuco:5x7:0.04:0.03:DICT_5X5_100", &b).ok());
  EXPECT_EQ(b.type, BoardSpec::Type::kCharuco);
  EXPECT_EQ(b.AllCorners().size(), 24u);
  ASSERT_TRUE(ParseBoardSpec("charuco:5x7:0.04:0.03:4x4_50", &b).ok());
  for (const char* bad :
       {"", "chessboard", "chessboard:9x6", "chessboard:9:0.025", "chessboard:9x6:-1",
        "chessboard:6x6:0.02", "chessboard:9x6:abc", "circles:4x11:0.02",
        "charuco:5x7:0.04:0.05:DICT_4X4_50", "charuco:5x7:0.04:0.03:DICT_NOPE",
        "charuco:20x20:0.04:0.03:DICT_4X4_50"}) {
    const Status status = ParseBoardSpec(bad, &b);
    EXPECT_FALSE(status.ok()) << bad;
    EXPECT_NE(status.message().find("board '"), std::string::npos) << status.message();
  }
}

TEST(DetectBoard, NoBoardIsNotAnError) {
  BoardSpec board;
  ASSERT_TRUE(ParseBoardSpec("chessboard:9x6:0.025", &board).ok());
  BoardDetection d;
  bool found = true;
  ASSERT_TRUE(DetectBoard(board, cv::Mat(480, 640, CV_8UC1, cv::Scalar(128)), &d, &found).ok());
  EXPECT_FALSE(found);
  EXPECT_FALSE(DetectBoard(board, cv::Mat(), &d, &found).ok());
}

}  // namespace
}  // namespace kerf
