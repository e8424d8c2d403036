#include "server/service/load_report.h"

#include <sched.h>

#include <cstdio>
#include <cstdlib>
#include <map>

namespace kerf::service {
namespace {

std::string Fixed(double value, int decimals) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", decimals, value);
  return buffer;
}

}  // namespace

int AvailableCpuCores() {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof(set), &set) != 0) return 1;
  const int n = CPU_COUNT(&set);
  return n > 0 ? n : 1;
}

LoadReport AssessLoad(const LoadReportOptions& options, const std::vector<ToolSnapshot>& tools,
                      const std::vector<ToolSnapshot>& previous) {
  LoadReport report;
  report.cpu_cores = AvailableCpuCores();
  double averages[1] = {0.0};
  if (getloadavg(averages, 1) == 1) report.load_average = averages[0];
  std::map<std::string, uint64_t> dropped_before;
  for (const ToolSnapshot& t : previous) dropped_before[t.tool_id] = t.frames_dropped;

  std::string behind;
  bool contended = false;
  for (const ToolSnapshot& t : tools) {
    ToolLoad load;
    load.tool_id = t.tool_id;
    // Means, not medians: what the frames cost together (a tool's window
    // mixes cheap frames - idle, relocalizing - with tracked ones).
    const double cpu_s = t.process_cpu.mean_s;
    const double wall_s = t.process_wall.mean_s;
    // A tool that only queues frames for a mapping session, or whose camera
    // is not delivering, is not judged.
    if (t.fps_target > 0 && !t.mapping) report.cpu_cores_needed += cpu_s * t.fps_target;
    const bool judged = t.fps_target > 0 && !t.mapping && t.camera_state == kCameraOk &&
                        t.process_wall.count >= options.min_samples;
    if (judged) {
      const double budget_s = 1.0 / t.fps_target;
      const auto it = dropped_before.find(t.tool_id);
      const uint64_t new_drops = it != dropped_before.end() && t.frames_dropped > it->second
                                     ? t.frames_dropped - it->second
                                     : 0;
      std::vector<std::string> reasons;
      if (t.latency.fps < options.min_fps_fraction * t.fps_target) {
        reasons.push_back(Fixed(t.latency.fps, 1) + " of " + Fixed(t.fps_target, 1) + " fps");
      }
      if (new_drops > 0) reasons.push_back(std::to_string(new_drops) + " frames dropped");
      if (wall_s > budget_s) {
        reasons.push_back("processing " + Fixed(1e3 * wall_s, 1) + " ms > " +
                          Fixed(1e3 * budget_s, 1) + " ms a frame");
      }
      if (!reasons.empty()) {
        load.overloaded = true;
        std::string joined;
        for (const std::string& r : reasons) joined += (joined.empty() ? "" : ", ") + r;
        const double share = wall_s > 0 ? cpu_s / wall_s : 1.0;
        load.why = joined + " (CPU " + Fixed(1e3 * cpu_s, 2) + " ms of " + Fixed(1e3 * wall_s, 2) +
                   " ms wall a frame on average)";
        if (share < options.contended_cpu_share) contended = true;
        behind += (behind.empty() ? "" : "; ") + t.tool_id + ": " + load.why;
      }
    }
    report.tools.push_back(load);
  }
  const bool too_much = report.cpu_cores_needed > report.cpu_cores;
  report.overloaded = !behind.empty() || too_much;
  if (!report.overloaded) return report;
  std::string message = "the configured tools exceed this machine: ";
  if (!behind.empty()) message += behind + ". ";
  message += "The tools need " + Fixed(report.cpu_cores_needed, 2) + " of " +
             std::to_string(report.cpu_cores) + " CPU cores at their configured rates";
  message += ", load average " + Fixed(report.load_average, 1);
  if (too_much) {
    message += ": too much work is configured (lower fps, fewer tools or a faster machine)";
  } else if (contended) {
    message +=
        ": other work on this machine takes the CPU (give kerfd a higher priority: "
        "LimitNICE=-10 under systemd, or move the other work)";
  }
  report.message = message;
  return report;
}

}  // namespace kerf::service
