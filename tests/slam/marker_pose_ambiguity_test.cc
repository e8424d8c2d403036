#include "server/slam/marker_pose_ambiguity.h"

#include <gtest/gtest.h>

#include <numbers>

#include "server/slam/synthetic_scene.h"

namespace kerf {
namespace {

Camera TestCamera() {
  return Camera::Pinhole(1280, 720, 900, 900, 639.5, 359.5, {-0.1, 0.02, 0, 0, 0});
}

Rigid3d MarkerInFront(double tilt_deg, double distance) {
  Rigid3d T = Rigid3d::Identity();
  // Face the camera (marker z towards -camera z), tilted about the marker x.
  T.linear() = Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitX()).toRotationMatrix() *
               Eigen::AngleAxisd(tilt_deg * std::numbers::pi / 180, Eigen::Vector3d::UnitX())
                   .toRotationMatrix();
  T.translation() = Eigen::Vector3d(0.02, -0.01, distance);
  return T;
}

TEST(MarkerPoseAmbiguity, RecoversObliquePoseExactly) {
  const Camera camera = TestCamera();
  const double s = 0.020;
  const Rigid3d T_camera_marker = MarkerInFront(45, 0.3);
  std::array<Eigen::Vector2d, 4> px;
  ASSERT_TRUE(
      ProjectMarkerCorners(camera, T_camera_marker, MarkerCorners(Rigid3d::Identity(), s), &px));
  MarkerPoseHypotheses h;
  ASSERT_TRUE(EstimateMarkerPoseHypotheses(camera, s, px, &h).ok());
  EXPECT_EQ(h.num_solutions, 2);
  EXPECT_LT(h.rms_px[0], 1e-3);
  EXPECT_LT((h.T_camera_marker[0].translation() - T_camera_marker.translation()).norm(), 1e-6);
  EXPECT_LT(RotationAngleBetween(h.T_camera_marker[0].linear(), T_camera_marker.linear()), 1e-5);
  // A 45 degree view of a 20 mm tag at 30 cm is clearly unambiguous.
  EXPECT_GT(h.AmbiguityRatio(0.3), 3.0);
}

TEST(MarkerPoseAmbiguity, FrontalSmallMarkerIsAmbiguous) {
  const Camera camera = TestCamera();
  const double s = 0.020;
  const Rigid3d T_camera_marker = MarkerInFront(8, 0.6);
  std::array<Eigen::Vector2d, 4> px;
  ASSERT_TRUE(
      ProjectMarkerCorners(camera, T_camera_marker, MarkerCorners(Rigid3d::Identity(), s), &px));
  MarkerPoseHypotheses h;
  ASSERT_TRUE(EstimateMarkerPoseHypotheses(camera, s, px, &h).ok());
  ASSERT_EQ(h.num_solutions, 2);
  // The mirrored solution explains the corners within noise: ambiguous.
  EXPECT_LT(h.AmbiguityRatio(0.3), 2.0);
  // The two solutions differ by roughly twice the tilt.
  EXPECT_GT(RotationAngleBetween(h.T_camera_marker[0].linear(), h.T_camera_marker[1].linear()),
            8 * std::numbers::pi / 180);
}

TEST(MarkerPoseAmbiguity, RejectsDegenerateCorners) {
  const Camera camera = TestCamera();
  std::array<Eigen::Vector2d, 4> px = {Eigen::Vector2d(100, 100), Eigen::Vector2d(100, 100),
                                       Eigen::Vector2d(100, 100), Eigen::Vector2d(100, 100)};
  MarkerPoseHypotheses h;
  const Status s = EstimateMarkerPoseHypotheses(camera, 0.02, px, &h);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("degenerate"), std::string::npos);
}

}  // namespace
}  // namespace kerf
