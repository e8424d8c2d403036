#include "server/service/thread_priority.h"

#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ctime>

namespace kerf::service {

Status ThreadPriority::Check() const {
  if (nice < -20 || nice > 19) return Status::Error("nice must be in -20..19");
  if (realtime < 0 || realtime > 99) return Status::Error("realtime must be in 0..99");
  if (realtime > 0 && batch) return Status::Error("realtime and batch exclude each other");
  return Status::Ok();
}

Status SetCurrentThreadPriority(const ThreadPriority& priority) {
  KERF_RETURN_IF_ERROR(priority.Check());
  if (priority.realtime > 0) {
    sched_param param{};
    param.sched_priority = priority.realtime;
    const int error = pthread_setschedparam(pthread_self(), SCHED_RR, &param);
    if (error == 0) return Status::Ok();
    // Fall through to the nice value, and say why.
    const Status nice = SetCurrentThreadPriority(ThreadPriority{priority.nice, false, 0});
    return Status::Error(
        "SCHED_RR " + std::to_string(priority.realtime) + " refused: " + std::strerror(error) +
        " (needs CAP_SYS_NICE or RLIMIT_RTPRIO; under systemd: LimitRTPRIO=" +
        std::to_string(priority.realtime) + "); " +
        (nice.ok() ? "running at nice " + std::to_string(priority.nice) : nice.message()));
  }
  if (priority.batch) {
    sched_param param{};
    param.sched_priority = 0;
    if (pthread_setschedparam(pthread_self(), SCHED_BATCH, &param) != 0) {
      return Status::Error("SCHED_BATCH refused");
    }
  }
  const auto tid = static_cast<id_t>(syscall(SYS_gettid));
  if (setpriority(PRIO_PROCESS, tid, priority.nice) != 0) {
    const int error = errno;
    std::string message =
        "cannot set nice " + std::to_string(priority.nice) + ": " + std::strerror(error);
    if (error == EPERM || error == EACCES) {
      message +=
          " (a negative nice needs CAP_SYS_NICE or RLIMIT_NICE; under systemd: "
          "LimitNICE=" +
          std::to_string(priority.nice) + ")";
    }
    return Status::Error(message);
  }
  return Status::Ok();
}

double CurrentThreadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

}  // namespace kerf::service
