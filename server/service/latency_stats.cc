#include "server/service/latency_stats.h"

#include <algorithm>

#include "server/core/sample_stats.h"

namespace kerf::service {

LatencyStats::LatencyStats(size_t window) : window_(window == 0 ? 1 : window) {}

void LatencyStats::Add(double time_s, double latency_s) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (times_.size() < window_) {
    times_.push_back(time_s);
    latencies_.push_back(latency_s);
    return;
  }
  times_[next_] = time_s;
  latencies_[next_] = latency_s;
  next_ = (next_ + 1) % window_;
}

LatencyStats::Summary LatencyStats::Summarize() const {
  std::lock_guard<std::mutex> lock(mutex_);
  Summary s;
  s.count = times_.size();
  if (s.count == 0) return s;
  const auto [lo, hi] = std::minmax_element(times_.begin(), times_.end());
  if (s.count > 1 && *hi > *lo) s.fps = (s.count - 1) / (*hi - *lo);
  s.p50_s = Percentile(latencies_, 0.50);
  s.p99_s = Percentile(latencies_, 0.99);
  s.max_s = *std::max_element(latencies_.begin(), latencies_.end());
  double sum = 0.0;
  for (const double v : latencies_) sum += v;
  s.mean_s = sum / static_cast<double>(s.count);
  return s;
}

}  // namespace kerf::service
