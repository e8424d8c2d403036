#include "server/core/sample_stats.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace kerf {
double SortedPercentile(const std::vector<double>& sorted, double q) {
  if (sorted.empty()) return 0.0;
  const double pos = std::clamp(q, 0.0, 1.0) * static_cast<double>(sorted.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos));
  const size_t hi = std::min(lo + 1, sorted.size() - 1);
  return sorted[lo] + (pos - static_cast<double>(lo)) * (sorted[hi] - sorted[lo]);
}

double Percentile(std::vector<double> values, double q) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  return SortedPercentile(values, q);
}

SampleSummary Summarize(const std::vector<double>& values) {
  SampleSummary s;
  if (values.empty()) return s;
  std::vector<double> sorted = values;
  std::sort(sorted.begin(), sorted.end());
  s.count = sorted.size();
  s.mean = std::accumulate(sorted.begin(), sorted.end(), 0.0) / static_cast<double>(s.count);
  s.median = SortedPercentile(sorted, 0.5);
  s.p90 = SortedPercentile(sorted, 0.9);
  s.p95 = SortedPercentile(sorted, 0.95);
  s.p99 = SortedPercentile(sorted, 0.99);
  s.max = sorted.back();
  return s;
}

}  // namespace kerf
