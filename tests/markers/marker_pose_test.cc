#include "server/markers/marker_pose.h"

#include <gtest/gtest.h>

#include <numbers>

#include "server/markers/marker_detector.h"
#include "tests/markers/marker_render.h"

namespace kerf {
namespace {

TEST(MarkerPose, BothIppeSolutionsAndTheBestMatchesGroundTruth) {
  const Camera camera = testing::RunCamLikeCamera();  // distorted: exercises UndistortCorners
  MarkerDetectorOptions options;
  std::unique_ptr<MarkerDetector> detector;
  ASSERT_TRUE(CreateMarkerDetector(options, &detector).ok());
  int checked = 0;
  for (int k = 0; k < 4; ++k) {
    testing::PlacedMarker m{
        "stag-hd11", 300 + k, 0.02,
        testing::MarkerPoseAt(0.12 + 0.08 * k, 0.2 * k - 0.3, 0.1, 0.7 * k, 0.5, -0.3)};
    const auto dets = detector->Detect(testing::RenderMarkers(camera, {m}, 120, 3));
    ASSERT_EQ(dets.size(), 1u);
    MarkerPoseSolutions poses;
    const Status status = EstimateMarkerPose(camera, dets[0], 0.02, &poses);
    ASSERT_TRUE(status.ok()) << status.message();
    ASSERT_EQ(poses.solutions.size(), 2u);
    EXPECT_LE(poses.solutions[0].reprojection_rms_px, poses.solutions[1].reprojection_rms_px);
    EXPECT_LT(poses.solutions[0].reprojection_rms_px, 0.2);
    const Rigid3d& T = poses.solutions[0].T_camera_marker;
    const double distance = m.T_camera_marker.translation().norm();
    // Corner noise of ~0.05 px on a 20 mm tag: position within 0.5 % of the
    // distance, rotation within 1 degree (tilted 30 degrees: unambiguous).
    EXPECT_LT((T.translation() - m.T_camera_marker.translation()).norm(), 0.005 * distance);
    EXPECT_LT(RotationAngleBetween(T.linear(), m.T_camera_marker.linear()),
              1.0 * std::numbers::pi / 180);
    // The second solution is the mirrored tilt: distinct rotation.
    EXPECT_GT(RotationAngleBetween(poses.solutions[1].T_camera_marker.linear(), T.linear()),
              5.0 * std::numbers::pi / 180);
    ++checked;
  }
  EXPECT_EQ(checked, 4);
}

TEST(MarkerPose, CornerFrameAndErrors) {
  const auto c = MarkerCornersInMarkerFrame(0.02);
  EXPECT_DOUBLE_EQ(c[0].x(), -0.01);
  EXPECT_DOUBLE_EQ(c[0].y(), 0.01);
  EXPECT_DOUBLE_EQ(c[2].x(), 0.01);
  EXPECT_DOUBLE_EQ(c[2].y(), -0.01);
  MarkerDetection d;
  for (auto& p : d.corners) p.setConstant(NAN);
  MarkerPoseSolutions poses;
  EXPECT_FALSE(EstimateMarkerPose(testing::PinholeCamera1280(), d, 0.02, &poses).ok());
  std::array<Eigen::Vector2d, 4> n = {Eigen::Vector2d(-0.1, -0.1), Eigen::Vector2d(0.1, -0.1),
                                      Eigen::Vector2d(0.1, 0.1), Eigen::Vector2d(-0.1, 0.1)};
  EXPECT_FALSE(EstimateMarkerPoseNormalized(n, 0.0, 1.0, &poses).ok());
  ASSERT_TRUE(EstimateMarkerPoseNormalized(n, 0.02, 1.0, &poses).ok());
  // A frontal square at z = 0.1 m: the best solution sits on the axis.
  EXPECT_NEAR(poses.solutions[0].T_camera_marker.translation().z(), 0.1, 1e-9);
}

}  // namespace
}  // namespace kerf
