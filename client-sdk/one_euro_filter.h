// The one-euro filter (Casiez et al., CHI 2012) on a tool's poses, for clients
// that prefer less jitter to zero lag: a low-pass whose cut-off rises with
// speed, so slow motion is smoothed and fast motion follows with little lag.
// Position is filtered per axis; orientation by slerp toward the new sample.
// kerfd publishes each frame's own estimate unsmoothed; this runs in the
// client, beside PredictConstantVelocity (predict.h).
//
//   kerf::client::OneEuroPoseFilter filter;
//   client->OnPose("drill", [&](const kerf::client::ToolPose& p) { show(filter.Filter(p)); });
#pragma once

#include <array>
#include <string>

#include "client-sdk/client.h"

namespace kerf::client {

struct OneEuroOptions {
  double min_cutoff_hz = 1.0;      // cut-off at rest: lower = smoother, more lag
  double beta_translation = 20.0;  // cut-off rise per m/s of speed (Hz·s/m)
  double beta_rotation = 2.0;      // cut-off rise per rad/s of turn rate (Hz·s/rad)
  double derivative_cutoff_hz = 1.0;
};

// One filter per tool; not thread-safe (callbacks of one tool arrive on one
// DDS thread at a time).
class OneEuroPoseFilter {
 public:
  explicit OneEuroPoseFilter(OneEuroOptions options = {}) : options_(options) {}

  // Filters `pose` at its exposure_time (seconds, increasing): the result is
  // `pose` with a smoothed position and orientation. The first sample, a
  // sample back in time and the first of another beam pass through unchanged
  // and restart the filter; samples without a pose (state other than kOk)
  // pass through and leave the filter as it was.
  ToolPose Filter(const ToolPose& pose);
  void Reset() { initialized_ = false; }

 private:
  OneEuroOptions options_;
  bool initialized_ = false;
  double last_time_ = 0.0;
  std::string beam_id_;
  std::array<double, 3> position_{};
  std::array<double, 4> orientation_{0, 0, 0, 1};  // x, y, z, w
  double speed_t_ = 0.0;                           // filtered translational speed (m/s)
  double speed_r_ = 0.0;                           // filtered angular speed (rad/s)
};

}  // namespace kerf::client
