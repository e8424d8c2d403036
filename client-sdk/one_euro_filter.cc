#include "client-sdk/one_euro_filter.h"

#include <Eigen/Geometry>
#include <numbers>

namespace kerf::client {

ToolPose OneEuroPoseFilter::Filter(const ToolPose& pose) {
  if (pose.state != TrackingState::kOk) return pose;
  const double timestamp = pose.exposure_time;
  if (!initialized_ || !(timestamp > last_time_) || pose.beam_id != beam_id_) {
    // First sample, time went backwards or another beam: restart from it.
    initialized_ = true;
    last_time_ = timestamp;
    beam_id_ = pose.beam_id;
    position_ = pose.position;
    orientation_ = pose.orientation;
    speed_t_ = speed_r_ = 0.0;
    return pose;
  }
  const double dt = timestamp - last_time_;
  last_time_ = timestamp;
  auto alpha = [dt](double cutoff_hz) {
    const double tau = 1.0 / (2.0 * std::numbers::pi * cutoff_hz);
    return 1.0 / (1.0 + tau / dt);
  };
  const Eigen::Vector3d p0(position_[0], position_[1], position_[2]);
  const Eigen::Vector3d p1(pose.position[0], pose.position[1], pose.position[2]);
  const Eigen::Quaterniond q0 =
      Eigen::Quaterniond(orientation_[3], orientation_[0], orientation_[1], orientation_[2])
          .normalized();
  const Eigen::Quaterniond q1 = Eigen::Quaterniond(pose.orientation[3], pose.orientation[0],
                                                   pose.orientation[1], pose.orientation[2])
                                    .normalized();
  const double a_d = alpha(options_.derivative_cutoff_hz);
  const double raw_speed_t = (p1 - p0).norm() / dt;
  const double raw_speed_r = Eigen::AngleAxisd(q0.conjugate() * q1).angle() / dt;
  speed_t_ += a_d * (raw_speed_t - speed_t_);
  speed_r_ += a_d * (raw_speed_r - speed_r_);
  const double a_t = alpha(options_.min_cutoff_hz + options_.beta_translation * speed_t_);
  const double a_r = alpha(options_.min_cutoff_hz + options_.beta_rotation * speed_r_);
  const Eigen::Vector3d p = p0 + a_t * (p1 - p0);
  const Eigen::Quaterniond q = q0.slerp(a_r, q1).normalized();
  position_ = {p.x(), p.y(), p.z()};
  orientation_ = {q.x(), q.y(), q.z(), q.w()};
  ToolPose out = pose;
  out.position = position_;
  out.orientation = orientation_;
  return out;
}

}  // namespace kerf::client
