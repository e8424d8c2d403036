#include "server/tracking/pose_covariance.h"

#include <gtest/gtest.h>

#include "tests/tracking/tool_sequence.h"

namespace kerf {
namespace {

// Points on a 10 cm square 20 cm in front of the camera.
void Scene(const Camera& camera, const Rigid3d& T_beam_camera, std::vector<Eigen::Vector3d>* points,
           std::vector<Eigen::Vector2d>* pixels) {
  for (int i = 0; i < 5; ++i) {
    for (int j = 0; j < 5; ++j) {
      const Eigen::Vector3d p_camera(-0.05 + 0.025 * i, -0.05 + 0.025 * j, 0.2 + 0.01 * i);
      points->push_back(T_beam_camera * p_camera);
      Eigen::Vector2d px;
      ASSERT_TRUE(camera.Project(p_camera, &px));
      pixels->push_back(px);
    }
  }
}

// The covariance is expressed in the beam frame: rotating the whole scene
// (beam frame) rotates the position block by the same rotation.
TEST(PoseCovariance, BeamFrameConvention) {
  const Camera camera = testing::RunCamLikeCamera();
  Rigid3d A = Rigid3d::Identity();
  Rigid3d B = Rigid3d::Identity();
  B.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, -2, 0.5).normalized()).toRotationMatrix();
  B.translation() = Eigen::Vector3d(0.3, -0.1, 0.2);
  Matrix6d cov_a, cov_b;
  for (auto [T, cov] : {std::pair{A, &cov_a}, std::pair{B, &cov_b}}) {
    std::vector<Eigen::Vector3d> points;
    std::vector<Eigen::Vector2d> pixels;
    Scene(camera, T, &points, &pixels);
    ASSERT_TRUE(ComputePoseCovariance({}, camera, T, points, pixels, cov).ok());
  }
  const Eigen::Matrix3d R = B.linear();
  EXPECT_TRUE(
      (R * cov_a.block<3, 3>(0, 0) * R.transpose()).isApprox(cov_b.block<3, 3>(0, 0), 1e-6));
  EXPECT_TRUE(
      (R * cov_a.block<3, 3>(3, 3) * R.transpose()).isApprox(cov_b.block<3, 3>(3, 3), 1e-6));
  // A narrow target: sideways camera motion trades against rotation, so the
  // lateral position is less certain than the depth (x vs z for A).
  EXPECT_GT(cov_a(0, 0), cov_a(2, 2));
  // A perfect fit uses the noise floor: sigma = min_pixel_sigma.
  EXPECT_GT(PositionSigma(cov_a), 0.0);
  EXPECT_GT(RotationSigma(cov_a), 0.0);
}

TEST(PoseCovariance, ErrorsNameTheProblem) {
  const Camera camera = testing::RunCamLikeCamera();
  Matrix6d cov;
  Status s = ComputePoseCovariance({}, camera, Rigid3d::Identity(), {{0, 0, 1}}, {}, &cov);
  EXPECT_NE(s.message().find("1 points but 0 pixels"), std::string::npos) << s.message();
  s = ComputePoseCovariance({}, camera, Rigid3d::Identity(), {{0, 0, 1}, {0, 0, -1}},
                            {{640, 360}, {640, 360}}, &cov);
  EXPECT_NE(s.message().find("project"), std::string::npos) << s.message();
  // Three copies of one point cannot constrain 6 DoF.
  s = ComputePoseCovariance({}, camera, Rigid3d::Identity(), {{0, 0, 1}, {0, 0, 1}, {0, 0, 1}},
                            {{643, 344}, {643, 344}, {643, 344}}, &cov);
  EXPECT_FALSE(s.ok());
}

}  // namespace
}  // namespace kerf
