// What the benchmarks report next to their figures: CPU time of the calling
// thread and of the process (robust to a loaded machine, unlike wall time)
// and the load average the figure was taken at.
#pragma once

#include <sys/resource.h>

#include <ctime>
#include <fstream>
#include <string>

namespace kerf::bench {

inline double ThreadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

inline double ProcessCpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

// "/proc/loadavg"'s 1, 5 and 15 minute averages, e.g. "0.72 1.56 2.85".
inline std::string LoadAverage() {
  std::ifstream in("/proc/loadavg");
  std::string a, b, c;
  in >> a >> b >> c;
  return a + " " + b + " " + c;
}

}  // namespace kerf::bench
