// Bounded CPU hogs for the load tests: `processes` child processes at nice 0
// that spin on the CPU, as a build or other work beside kerfd would. They
// stop by themselves after `max_seconds` (alarm(2) in each child: even if the
// test dies, they do not outlive the budget) and when the CpuHog is
// destroyed (SIGKILL + wait).
#pragma once

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <vector>

namespace kerf::testing {

class CpuHog {
 public:
  CpuHog(int processes, unsigned max_seconds) {
    for (int i = 0; i < processes; ++i) {
      const pid_t pid = fork();
      if (pid == 0) {
        alarm(max_seconds);  // default action: terminate
        volatile double x = 1.0;
        while (true) x = std::sqrt(x + 1.0);
      }
      if (pid > 0) pids_.push_back(pid);
    }
  }
  ~CpuHog() { Stop(); }
  CpuHog(const CpuHog&) = delete;
  CpuHog& operator=(const CpuHog&) = delete;

  void Stop() {
    for (pid_t pid : pids_) kill(pid, SIGKILL);
    for (pid_t pid : pids_) waitpid(pid, nullptr, 0);
    pids_.clear();
  }
  size_t running() const { return pids_.size(); }

 private:
  std::vector<pid_t> pids_;
};

}  // namespace kerf::testing
