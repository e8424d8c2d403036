// Starting and stopping helper processes (kerfd, ddsperf, kerf synth, probes)
// from tests and benchmarks, always bounded: a child that does not exit in
// time is killed, and every child is reaped (no zombies). The one process
// spawner of the test suite and the benches (target kerf_child_process).
//
// Header-only on purpose: the test suites include it through
// tests/service/process_util.h and need no extra link dependency.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdint>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

extern char** environ;

namespace kerf::testing {

class ChildProcess {
 public:
  // How stdout/stderr go to the log file: several children may share one
  // log (kAppend), or each start begins a fresh one (kTruncate).
  enum class LogMode { kTruncate, kAppend };

  ChildProcess() = default;
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;
  ChildProcess(ChildProcess&& other) noexcept
      : pid_(std::exchange(other.pid_, -1)), exit_(std::exchange(other.exit_, std::nullopt)) {}
  ChildProcess& operator=(ChildProcess&& other) noexcept {
    if (this != &other) {
      Stop();
      pid_ = std::exchange(other.pid_, -1);
      exit_ = std::exchange(other.exit_, std::nullopt);
    }
    return *this;
  }
  ~ChildProcess() { Stop(); }

  // Starts argv[0] (a path, not searched in PATH). `env` entries
  // ("NAME=value") are added to (and override) this process's environment.
  // stdout and stderr go to `log_path` when given, else they are inherited.
  // False if a child is already running here or the spawn failed.
  bool Start(const std::vector<std::string>& argv, const std::vector<std::string>& env = {},
             const std::string& log_path = "", LogMode log_mode = LogMode::kTruncate) {
    if (pid_ > 0 || argv.empty()) return false;
    exit_.reset();
    std::vector<std::string> env_all = env;
    for (char** e = environ; *e; ++e) {
      const std::string kv(*e);
      const std::string name = kv.substr(0, kv.find('='));
      bool overridden = false;
      for (const std::string& o : env) overridden |= o.rfind(name + "=", 0) == 0;
      if (!overridden) env_all.push_back(kv);
    }
    std::vector<char*> cargv, cenv;
    for (const auto& a : argv) cargv.push_back(const_cast<char*>(a.c_str()));
    cargv.push_back(nullptr);
    for (const auto& e : env_all) cenv.push_back(const_cast<char*>(e.c_str()));
    cenv.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    if (!log_path.empty()) {
      const int flags = O_WRONLY | O_CREAT | (log_mode == LogMode::kAppend ? O_APPEND : O_TRUNC);
      posix_spawn_file_actions_addopen(&actions, 1, log_path.c_str(), flags, 0644);
      posix_spawn_file_actions_adddup2(&actions, 1, 2);
    }
    pid_t pid = -1;
    const int rc = posix_spawn(&pid, cargv[0], &actions, nullptr, cargv.data(), cenv.data());
    posix_spawn_file_actions_destroy(&actions);
    pid_ = rc == 0 ? pid : -1;
    return rc == 0;
  }

  // The exit status (WEXITSTATUS, or 128 + signal) once it exits within
  // `timeout_s`; nullopt if it is still running (or was never started).
  std::optional<int> Wait(double timeout_s) {
    if (pid_ <= 0) return exit_;
    const auto deadline = std::chrono::steady_clock::now() +
                          std::chrono::milliseconds(static_cast<int64_t>(timeout_s * 1000));
    while (true) {
      int status = 0;
      const pid_t r = waitpid(pid_, &status, WNOHANG);
      if (r == pid_) {
        pid_ = -1;
        exit_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
        return exit_;
      }
      if (r < 0 && errno != EINTR) {  // not our child any more: nothing to wait for
        pid_ = -1;
        return exit_;
      }
      if (std::chrono::steady_clock::now() >= deadline) return std::nullopt;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }

  // SIGTERM, then SIGKILL if it has not exited after `grace_s`; always reaps.
  // The exit status, or nullopt if nothing was running.
  std::optional<int> Stop(double grace_s = 5.0) {
    if (pid_ <= 0) return exit_;
    kill(pid_, SIGTERM);
    if (auto status = Wait(grace_s)) return status;
    if (pid_ <= 0) return exit_;  // never kill(-1, ...): that would signal every process
    kill(pid_, SIGKILL);
    return Wait(5.0);
  }

  void Signal(int sig) {
    if (pid_ > 0) kill(pid_, sig);
  }
  bool running() const { return pid_ > 0; }
  pid_t pid() const { return pid_; }

 private:
  pid_t pid_ = -1;
  std::optional<int> exit_;
};

}  // namespace kerf::testing
