// `kerf replay SESSION [--rate R] [--loop]`: republishes a recording on DDS
// with its timing, so clients and the web view can be developed and tested
// against a real session.
#include <CLI/CLI.hpp>
#include <atomic>
#include <csignal>
#include <cstdio>

#include "server/record/bag_player.h"
#include "tools/kerf/commands.h"

namespace kerf::cli {
namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

}  // namespace

int RunReplay(int argc, char** argv) {
  CLI::App app{"Republish a recording (ROS 2 bag) on DDS with its timing"};
  std::string path;
  record::BagPlayerOptions options;
  app.add_option("session", path, "the bag folder")->required();
  app.add_option("--rate", options.rate, "playback speed (2 = twice as fast)")
      ->check(CLI::PositiveNumber);
  app.add_flag("--loop", options.loop, "start again at the end, until Ctrl-C");
  app.add_option("--topics", options.topics, "only these bag topics (default: all)");
  app.add_option("--domain", options.domain_id, "DDS domain id (default: CYCLONEDDS_URI's)");
  app.add_option("--wait", options.wait_for_subscriber_s,
                 "seconds to wait for a first subscriber before playing")
      ->check(CLI::NonNegativeNumber);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  record::BagPlayStats stats;
  const Status s = record::PlayBag(path, options, &g_stop, &stats, [](const std::string& m) {
    std::fprintf(stderr, "kerf replay: %s\n", m.c_str());
  });
  if (!s.ok()) {
    std::fprintf(stderr, "kerf replay: %s\n", s.message().c_str());
    return 1;
  }
  std::printf("%s: %llu messages published, %llu skipped, %llu loops\n", path.c_str(),
              static_cast<unsigned long long>(stats.published),
              static_cast<unsigned long long>(stats.skipped),
              static_cast<unsigned long long>(stats.loops));
  return stats.skipped > 0 ? 1 : 0;
}

}  // namespace kerf::cli
