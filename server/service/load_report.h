// Does this machine keep up with the configured tools? From the tools'
// snapshots (their measured per-frame costs against their configured rate),
// kerfd's status says when the tools exceed the machine - too little CPU for
// what is configured, or CPU taken by other work - instead of silently
// running at 26 fps. docs/protocol.md, "Under load".
#pragma once

#include <string>
#include <vector>

#include "server/service/tool_session.h"

namespace kerf::service {

struct LoadReportOptions {
  double min_fps_fraction = 0.95;  // below this share of the configured fps: behind
  size_t min_samples = 10;         // frames in the window before judging a tool
  // CPU time / wall time of the processing below this while behind: the
  // thread waited for a CPU (other work), rather than doing too much.
  double contended_cpu_share = 0.6;
};

struct ToolLoad {
  std::string tool_id;
  bool overloaded = false;
  std::string why;  // "" when fine
};

struct LoadReport {
  int cpu_cores = 0;
  double cpu_cores_needed = 0.0;  // sum over tools of CPU s/frame x configured fps
  double load_average = 0.0;      // 1 minute
  bool overloaded = false;
  std::string message;  // "" when every tool keeps up
  std::vector<ToolLoad> tools;
};

// `previous` (may be empty): the snapshots of the last report, for the drops
// since then.
LoadReport AssessLoad(const LoadReportOptions& options, const std::vector<ToolSnapshot>& tools,
                      const std::vector<ToolSnapshot>& previous);

// CPUs this process may run on (sched_getaffinity), at least 1.
int AvailableCpuCores();

}  // namespace kerf::service
