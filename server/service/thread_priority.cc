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
  return Status::Ok();
}

Status SetCurrentThreadPriority(const ThreadPriority& priority) {
  KERF_RETURN_IF_ERROR(priority.Check());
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
