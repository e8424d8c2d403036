// `kerf record -o SESSION [--topics ...] [--images TOOL...] [--duration S]`:
// records what any kerfd on the DDS domain publishes into a ROS 2 bag
// (rosbag2 sqlite3 storage, docs/formats.md) until Ctrl-C or the duration.
#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <thread>

#include "server/record/dds_recorder.h"
#include "server/record/recorder.h"
#include "tools/kerf/commands.h"

namespace kerf::cli {
namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

}  // namespace

int RunRecord(int argc, char** argv) {
  CLI::App app{"Record what kerfd publishes on DDS into a ROS 2 bag (rosbag2 sqlite3 storage)"};
  std::string output;
  record::DdsRecordOptions dds;
  record::RecorderOptions options;
  double max_file_mb = 0.0;
  double duration_s = 0.0;
  app.add_option("-o,--output", output, "the bag folder to create (must not exist)")->required();
  app.add_option("--topics", dds.topics,
                 "only these bag topics (/kerf/tool_pose /kerf/beam_mesh /kerf/beam_info "
                 "/kerf/status /kerf/reply /tf /kerf/<tool>/pose ...; default: all)");
  app.add_option("--images", dds.image_tools,
                 "also record these tools' camera images and camera_info "
                 "(/kerf/<tool>/image/compressed, as kerf replay publishes them)");
  app.add_option("--duration", duration_s, "stop after this many seconds (0 = until Ctrl-C)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--domain", dds.domain_id, "DDS domain id (default: CYCLONEDDS_URI's)");
  app.add_option("--max-file-mb", max_file_mb, "start a new .db3 file past this size (0 = never)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--max-file-duration", options.writer.max_file_duration_s,
                 "start a new .db3 file after this many seconds (0 = never)")
      ->check(CLI::NonNegativeNumber);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  options.folder = output;
  options.duration_s = duration_s;
  options.writer.max_file_bytes = static_cast<int64_t>(max_file_mb * 1e6);

  std::unique_ptr<record::Recorder> recorder;
  Status s = record::Recorder::Start(options, &recorder);
  if (!s.ok()) {
    std::fprintf(stderr, "kerf record: %s\n", s.message().c_str());
    return 2;
  }
  std::unique_ptr<record::DdsRecorder> subscriber;
  s = record::DdsRecorder::Start(dds, recorder.get(), &subscriber);
  if (!s.ok()) {
    std::fprintf(stderr, "kerf record: %s\n", s.message().c_str());
    (void)recorder->Stop();
    return 2;
  }
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  std::fprintf(stderr, "kerf record: recording to %s (Ctrl-C stops)\n", output.c_str());
  auto last_print = std::chrono::steady_clock::now();
  while (!g_stop && !recorder->DurationOver()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    if (std::chrono::steady_clock::now() - last_print > std::chrono::seconds(5)) {
      last_print = std::chrono::steady_clock::now();
      const record::RecorderStats st = recorder->Stats();
      std::fprintf(stderr, "kerf record: %llu messages, %.1f MB, %llu dropped%s%s\n",
                   static_cast<unsigned long long>(st.written), st.bytes / 1e6,
                   static_cast<unsigned long long>(st.dropped + st.write_failures),
                   st.error.empty() ? "" : ", error: ", st.error.c_str());
    }
  }
  subscriber->Stop();
  s = recorder->Stop();
  const record::RecorderStats st = recorder->Stats();
  std::printf("%s: %llu messages, %.2f MB, %llu dropped, %llu lost to write errors\n",
              output.c_str(), static_cast<unsigned long long>(st.written), st.bytes / 1e6,
              static_cast<unsigned long long>(st.dropped),
              static_cast<unsigned long long>(st.write_failures));
  if (!s.ok() || !st.error.empty()) {
    std::fprintf(stderr, "kerf record: %s\n", (s.ok() ? st.error : s.message()).c_str());
    return 1;
  }
  return 0;
}

}  // namespace kerf::cli
