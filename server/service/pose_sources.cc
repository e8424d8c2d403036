#include "server/service/pose_sources.h"

#include <cmath>
#include <numbers>
#include <thread>

#include "idl/wire.h"

namespace kerf::service {
namespace {

using Clock = std::chrono::steady_clock;

Clock::time_point After(Clock::time_point start, double seconds) {
  return start +
         std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
}

}  // namespace

TumReplaySource::TumReplaySource(std::string path, PoseSourceOptions options)
    : path_(std::move(path)), options_(std::move(options)) {}

Status TumReplaySource::Open() {
  open_ = false;
  poses_.clear();
  KERF_RETURN_IF_ERROR(ReadTumTrajectory(path_, &poses_));
  if (poses_.empty()) return Status::Error(path_ + ": no poses");
  next_ = 0;
  start_ = Clock::now();
  open_ = true;
  return Status::Ok();
}

ReadResult TumReplaySource::Read(Frame* frame, std::string* message) {
  if (!open_) {
    *message = path_ + ": not open";
    return ReadResult::kFault;
  }
  const size_t limit = options_.num_frames > 0
                           ? std::min(poses_.size(), static_cast<size_t>(options_.num_frames))
                           : poses_.size();
  if (next_ >= limit) {
    *message = path_ + ": end of trajectory after " + std::to_string(next_) + " poses";
    open_ = false;
    return ReadResult::kEnd;
  }
  const double t =
      options_.fps > 0 ? next_ / options_.fps : poses_[next_].timestamp - poses_.front().timestamp;
  std::this_thread::sleep_until(After(start_, t));
  frame->seq = seq_++;
  frame->exposure_time = wire::NowUnixSeconds();
  frame->T_beam_camera = poses_[next_].T;
  frame->marker_ids = options_.marker_ids;
  frame->payload.reset();
  ++next_;
  return ReadResult::kFrame;
}

OrbitSource::OrbitSource(double radius_m, PoseSourceOptions options)
    : radius_m_(radius_m), options_(std::move(options)) {}

Status OrbitSource::Open() {
  if (!(radius_m_ > 0.0)) return Status::Error("orbit: radius must be > 0 m");
  if (!(options_.fps > 0.0)) return Status::Error("orbit: fps must be > 0");
  index_ = 0;
  start_ = Clock::now();
  return Status::Ok();
}

std::string OrbitSource::uri() const { return "orbit:" + std::to_string(radius_m_); }

Rigid3d OrbitSource::PoseAt(double radius_m, double t_seconds) {
  const double angle = 2.0 * std::numbers::pi * t_seconds / 10.0;
  const Eigen::Vector3d center(radius_m * std::cos(angle), radius_m * std::sin(angle), 0.2);
  // Camera z looks at the origin, x along the motion, y completes the frame.
  const Eigen::Vector3d z = (-center).normalized();
  Eigen::Vector3d x(-std::sin(angle), std::cos(angle), 0.0);
  x = (x - x.dot(z) * z).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Rigid3d T = Rigid3d::Identity();
  T.linear().col(0) = x;
  T.linear().col(1) = y;
  T.linear().col(2) = z;
  T.translation() = center;
  return T;
}

ReadResult OrbitSource::Read(Frame* frame, std::string* message) {
  if (options_.num_frames > 0 && index_ >= options_.num_frames) {
    *message = "orbit: sequence ended after " + std::to_string(index_) + " frames";
    return ReadResult::kEnd;
  }
  const double t = index_ / options_.fps;
  std::this_thread::sleep_until(After(start_, t));
  frame->seq = seq_++;
  frame->exposure_time = wire::NowUnixSeconds();
  frame->T_beam_camera = PoseAt(radius_m_, t);
  frame->marker_ids = options_.marker_ids;
  frame->payload.reset();
  ++index_;
  return ReadResult::kFrame;
}

Status PassThroughTracker::SetBeam(const std::string& beam_id, uint32_t) {
  beam_id_ = beam_id;
  return Status::Ok();
}

TrackResult PassThroughTracker::Track(const Frame& frame) {
  TrackResult r;
  if (beam_id_.empty()) {
    r.state = kTrackingIdle;
    return r;
  }
  if (!frame.T_beam_camera) {
    r.state = kTrackingLost;
    return r;
  }
  r.state = kTrackingOk;
  r.T_beam_camera = *frame.T_beam_camera;
  // 1 mm and 1 mrad standard deviations: what the tracker achieves on good
  // frames, so clients exercising covariance code see plausible numbers.
  for (int i = 0; i < 6; ++i) r.covariance[i * 6 + i] = 1e-6;
  r.markers_used = static_cast<int>(frame.marker_ids.size());
  return r;
}

}  // namespace kerf::service
