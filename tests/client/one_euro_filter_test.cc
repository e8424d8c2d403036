#include "client-sdk/one_euro_filter.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <numbers>
#include <random>

namespace kerf::client {
namespace {

ToolPose Pose(double t, const Eigen::Vector3d& position, double yaw_rad = 0.0,
              const std::string& beam = "beam-b") {
  ToolPose p;
  p.tool_id = "drill";
  p.beam_id = beam;
  p.state = TrackingState::kOk;
  p.exposure_time = 100.0 + t;
  p.position = {position.x(), position.y(), position.z()};
  const Eigen::Quaterniond q(Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()));
  p.orientation = {q.x(), q.y(), q.z(), q.w()};
  return p;
}

Eigen::Vector3d PositionOf(const ToolPose& p) {
  return Eigen::Vector3d(p.position[0], p.position[1], p.position[2]);
}

double YawOf(const ToolPose& p) {
  const Eigen::Quaterniond q(p.orientation[3], p.orientation[0], p.orientation[1],
                             p.orientation[2]);
  return Eigen::AngleAxisd(q).angle() * (q.z() * q.w() < 0 ? -1.0 : 1.0);
}

TEST(OneEuroPoseFilter, SmoothsJitterAndFollowsSteps) {
  OneEuroPoseFilter filter;
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.0005);
  double raw = 0, filtered = 0;
  for (int i = 0; i < 300; ++i) {
    const ToolPose p = Pose(i / 30.0, Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
    const ToolPose f = filter.Filter(p);
    EXPECT_EQ(f.exposure_time, p.exposure_time);
    if (i > 30) {
      raw += PositionOf(p).norm();
      filtered += PositionOf(f).norm();
    }
  }
  EXPECT_LT(filtered, 0.5 * raw);
  // A step of 5 cm and 10 degrees: within half a second the filter is within
  // 1 mm and 0.1 degree.
  ToolPose f;
  for (int i = 300; i < 315; ++i) f = filter.Filter(Pose(i / 30.0, {0.05, 0, 0}, 0.1745));
  EXPECT_LT((PositionOf(f) - Eigen::Vector3d(0.05, 0, 0)).norm(), 1e-3);
  EXPECT_NEAR(YawOf(f), 0.1745, 0.1 * std::numbers::pi / 180.0);
}

TEST(OneEuroPoseFilter, RestartsOnAnotherBeamOrBackInTimeAndSkipsLostSamples) {
  OneEuroPoseFilter filter;
  filter.Filter(Pose(0.0, {0, 0, 0}));
  // The first sample of another beam passes through unchanged.
  const ToolPose other = filter.Filter(Pose(1 / 30.0, {1, 0, 0}, 0.0, "beam-c"));
  EXPECT_EQ(PositionOf(other), Eigen::Vector3d(1, 0, 0));
  // A lost sample is returned as it came and does not move the filter.
  ToolPose lost = Pose(2 / 30.0, {5, 5, 5}, 0.0, "beam-c");
  lost.state = TrackingState::kLost;
  EXPECT_EQ(PositionOf(filter.Filter(lost)), Eigen::Vector3d(5, 5, 5));
  const ToolPose next = filter.Filter(Pose(3 / 30.0, {1, 0, 0}, 0.0, "beam-c"));
  EXPECT_LT((PositionOf(next) - Eigen::Vector3d(1, 0, 0)).norm(), 1e-12);
  // Back in time: restart from that sample.
  const ToolPose back = filter.Filter(Pose(0.0, {2, 0, 0}, 0.0, "beam-c"));
  EXPECT_EQ(PositionOf(back), Eigen::Vector3d(2, 0, 0));
}

}  // namespace
}  // namespace kerf::client
