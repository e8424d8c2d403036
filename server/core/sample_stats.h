// Percentiles and summaries of measured samples (latencies, errors), the one
// definition used by benchmarks, `kerf bench`, `kerf track --stats` and the
// evaluations, so every table in docs/ means the same thing by "p99".
#pragma once

#include <cstddef>
#include <vector>

namespace kerf {

// The q-quantile (q in [0, 1]) with linear interpolation between the two
// nearest ranks (numpy's default); 0 for no samples. Sorts a copy.
double Percentile(std::vector<double> values, double q);
// The same for values already sorted ascending (no copy); 0 for none.
double SortedPercentile(const std::vector<double>& sorted, double q);

struct SampleSummary {
  size_t count = 0;
  double mean = 0.0;
  double median = 0.0;
  double p90 = 0.0;
  double p95 = 0.0;
  double p99 = 0.0;
  double max = 0.0;
};
SampleSummary Summarize(const std::vector<double>& values);

}  // namespace kerf
