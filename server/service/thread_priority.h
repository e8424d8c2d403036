// Thread priorities in kerfd: the tools' pipelines first, mapping below them.
// On Linux the nice value is per thread (setpriority on the thread id).
//
// Measured in the demo's live phase beside CPU hogs (docs/benchmarks/
// service.md, "Under load"): mapping at nice 10 below tools at nice 0
// starves behind any nice-0 hog (weight 110 against 1024 per hog: a build
// beside kerfd leaves the mapper ~1 % of a core, so a live sweep lost most
// of its frames), while the tools themselves only share the CPU with the
// hogs equally. So the tools ask for a higher priority (negative nice: needs
// CAP_SYS_NICE or RLIMIT_NICE, e.g. systemd's LimitNICE=-10) and the mapper
// runs as SCHED_BATCH at a small positive nice: below the tools, but not
// starved by the rest of the machine.
#pragma once

#include <string>

#include "server/core/status.h"

namespace kerf::service {

struct ThreadPriority {
  int nice = 0;        // -20 (first) .. 19 (last)
  bool batch = false;  // SCHED_BATCH: CPU-bound, never preempts on wakeup
  // SCHED_RR at this priority (1..99; 0: off): ahead of every normal thread
  // on the machine, whatever its load (the kernel keeps 5 % of each second
  // for normal threads: sched_rt_runtime_us). Needs CAP_SYS_NICE or
  // RLIMIT_RTPRIO (systemd: LimitRTPRIO=N). Refused: the nice value applies.
  int realtime = 0;

  Status Check() const;
};

// Applies `priority` to the calling thread. An error when the system refuses
// (a negative nice without CAP_SYS_NICE / RLIMIT_NICE): the thread keeps its
// priority and the message says how to allow it.
Status SetCurrentThreadPriority(const ThreadPriority& priority);

// The calling thread's CPU time, seconds (CLOCK_THREAD_CPUTIME_ID).
double CurrentThreadCpuSeconds();

}  // namespace kerf::service
