// `kerf watch [--tool T]`: the client SDK example. Prints every pose a
// running kerfd publishes, with its latency (exposure -> this client), and
// the server's status once a second (camera state and faults, tracking,
// rates, per-frame costs, whether the machine keeps up). A server that goes
// away is waited for: the SDK resumes when it returns (a restart, however
// long), and watch says so on stderr.
#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <mutex>
#include <string>
#include <thread>

#include "client-sdk/client.h"
#include "tools/kerf/commands.h"

namespace kerf::cli {
namespace {

using namespace kerf::client;  // ToolPose, ToolStatus, ToString

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

// One line per tool: the camera's state first (a faulted camera is never
// shown as fine), then tracking, rates, costs and drops.
void PrintToolStatus(const ToolStatus& t) {
  std::string camera = CameraStateName(t.camera_state);
  if (!t.camera_message.empty()) camera += " (" + t.camera_message + ")";
  char rate[32] = "";
  if (t.fps_target > 0) std::snprintf(rate, sizeof(rate), " of %.1f", t.fps_target);
  std::fprintf(stderr,
               "status %s: camera %s: %s; state %s beam %s v%u fps %.1f%s latency p50 %.2f ms "
               "p99 %.2f ms process p50 %.2f ms p99 %.2f ms cpu %.2f ms/frame dropped %llu "
               "reopens %u%s%s\n",
               t.tool_id.c_str(), t.camera.c_str(), camera.c_str(), ToString(t.state),
               t.beam_id.empty() ? "-" : t.beam_id.c_str(), t.map_version, t.fps, rate,
               t.latency_p50_ms, t.latency_p99_ms, t.process_ms_p50, t.process_ms_p99,
               t.cpu_ms_per_frame, static_cast<unsigned long long>(t.frames_dropped),
               t.camera_reopens, t.overloaded ? "; OVERLOADED: " : "", t.load_message.c_str());
}

}  // namespace

int RunWatch(int argc, char** argv) {
  CLI::App app{"Print the poses a running kerfd publishes, with their latency"};
  std::string tool;
  int domain = -1;
  double duration_s = 0.0;
  int64_t max_poses = 0;
  bool status = false;
  double wait_s = 10.0;
  double give_up_s = 0.0;
  app.add_option("--tool", tool, "only this tool (default: every tool)");
  app.add_option("--domain", domain, "DDS domain id (default: CYCLONEDDS_URI's)");
  app.add_option("--duration", duration_s, "stop after this many seconds (0 = until Ctrl-C)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--count", max_poses, "stop after this many poses (0 = no limit)")
      ->check(CLI::NonNegativeNumber);
  app.add_flag("--status", status, "also print the server status once a second");
  app.add_option("--wait", wait_s, "seconds to wait for a server before failing")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--give-up", give_up_s,
                 "exit 1 when the server has been gone this many seconds (0 = wait for it to "
                 "return, however long)")
      ->check(CLI::NonNegativeNumber);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }

  ClientOptions options;
  options.domain_id = domain;
  std::string error;
  auto client = Client::Create(options, &error);
  if (!client) {
    std::fprintf(stderr, "kerf watch: cannot join the DDS domain: %s\n", error.c_str());
    return 1;
  }
  std::fprintf(stderr, "kerf watch: waiting for a kerfd server (up to %.0f s)...\n", wait_s);
  if (!client->WaitForServer(wait_s)) {
    std::fprintf(stderr,
                 "kerf watch: no kerfd server on DDS domain %d within %.0f s (is kerfd running, "
                 "with the same domain and CYCLONEDDS_URI?)\n",
                 domain, wait_s);
    return 1;
  }
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);

  std::mutex print_mutex;
  std::atomic<int64_t> printed{0};
  std::printf("# tool beam version seq state exposure_unix x y z qx qy qz qw markers latency_ms\n");
  client->OnPose(tool, [&](const ToolPose& p) {
    if (max_poses > 0 && printed >= max_poses) return;
    std::lock_guard<std::mutex> lock(print_mutex);
    std::printf("%s %s %u %llu %s %.6f %.6f %.6f %.6f %.6f %.6f %.6f %.6f %u %.3f\n",
                p.tool_id.c_str(), p.beam_id.empty() ? "-" : p.beam_id.c_str(), p.map_version,
                static_cast<unsigned long long>(p.frame_seq), ToString(p.state), p.exposure_time,
                p.position[0], p.position[1], p.position[2], p.orientation[0], p.orientation[1],
                p.orientation[2], p.orientation[3], p.markers_used,
                (p.receive_time - p.exposure_time) * 1e3);
    std::fflush(stdout);
    ++printed;
  });

  const auto start = std::chrono::steady_clock::now();
  auto last_status = start;
  bool lost = false;  // (not an optional: GCC 12 warns maybe-uninitialized on it)
  auto lost_since = start;
  while (!g_stop) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    const auto now = std::chrono::steady_clock::now();
    if (duration_s > 0 && now - start >= std::chrono::duration<double>(duration_s)) break;
    if (max_poses > 0 && printed >= max_poses) break;
    const bool alive = client->ServerAlive();
    if (!alive && !lost) {
      lost = true;
      lost_since = now;
      std::fprintf(stderr,
                   "kerf watch: the server's liveliness was lost; waiting for it to "
                   "return\n");
    } else if (alive && lost) {
      std::fprintf(stderr, "kerf watch: the server is back after %.1f s\n",
                   std::chrono::duration<double>(now - lost_since).count());
      lost = false;
    }
    if (lost && give_up_s > 0 && now - lost_since >= std::chrono::duration<double>(give_up_s)) {
      std::fprintf(stderr, "kerf watch: no server for %.0f s: giving up\n", give_up_s);
      return 1;
    }
    if (status && alive && now - last_status >= std::chrono::seconds(1)) {
      last_status = now;
      if (auto st = client->Status()) {
        std::lock_guard<std::mutex> lock(print_mutex);
        for (const ToolStatus& t : st->tools) PrintToolStatus(t);
        if (st->overloaded) {
          std::fprintf(stderr, "status %s: OVERLOADED: %s\n", st->server_id.c_str(),
                       st->load_message.c_str());
        }
      }
    }
  }
  return 0;
}

}  // namespace kerf::cli
