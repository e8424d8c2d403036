// Rolling latency and rate statistics over the last N samples (a fixed ring),
// for the per-tool status: fps, latency p50/p99 (percentiles as everywhere in
// Kerf: server/core/sample_stats.h).
#pragma once

#include <cstddef>
#include <mutex>
#include <vector>

namespace kerf::service {

class LatencyStats {
 public:
  // `window` samples are kept (default: ~10 s at 30 fps).
  explicit LatencyStats(size_t window = 300);

  // Records one event at `time_s` (any monotonic-enough clock, seconds) with a
  // latency in seconds.
  void Add(double time_s, double latency_s);

  struct Summary {
    size_t count = 0;  // samples in the window
    double fps = 0.0;  // (count - 1) / time span of the window
    double p50_s = 0.0;
    double p99_s = 0.0;
    double max_s = 0.0;
    double mean_s = 0.0;
  };
  Summary Summarize() const;

 private:
  const size_t window_;
  mutable std::mutex mutex_;
  std::vector<double> times_;
  std::vector<double> latencies_;
  size_t next_ = 0;
};

}  // namespace kerf::service
