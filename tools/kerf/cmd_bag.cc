// `kerf bag info SESSION [--json]`: a recording's topics, types, message
// counts, rates, time span and drops (read from the .db3 files, so a
// recording that was killed shows everything committed).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <nlohmann/json.hpp>

#include "server/record/bag_reader.h"
#include "tools/kerf/commands.h"

namespace kerf::cli {
namespace {

std::string FormatTime(int64_t ns) {
  const time_t s = static_cast<time_t>(ns / 1000000000);
  std::tm tm{};
  gmtime_r(&s, &tm);
  char buf[64];
  std::strftime(buf, sizeof(buf), "%Y-%m-%d %H:%M:%S", &tm);
  char out[96];
  std::snprintf(out, sizeof(out), "%s.%03d UTC (%.3f)", buf,
                static_cast<int>((ns / 1000000) % 1000), ns * 1e-9);
  return out;
}

int RunBagInfo(int argc, char** argv) {
  CLI::App app{"List a recording's topics, counts, rates, time span and drops"};
  std::string path;
  bool json = false;
  app.add_option("session", path, "the bag folder (or its metadata.yaml / a .db3)")->required();
  app.add_flag("--json", json, "print JSON instead of a table");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  std::unique_ptr<record::BagReader> reader;
  const Status s = record::BagReader::Open(path, &reader);
  if (!s.ok()) {
    std::fprintf(stderr, "kerf bag info: %s\n", s.message().c_str());
    return 1;
  }
  const double span_s = (reader->end_ns() - reader->start_ns()) * 1e-9;
  const record::RecordingCounters& c = reader->metadata().counters;
  if (json) {
    nlohmann::json j;
    j["path"] = reader->folder();
    j["storage"] = "sqlite3";
    j["files"] = reader->files();
    j["message_count"] = reader->message_count();
    j["start_ns"] = reader->start_ns();
    j["end_ns"] = reader->end_ns();
    j["duration_s"] = span_s;
    j["dropped"] = c.dropped;
    j["write_failures"] = c.write_failures;
    j["last_error"] = c.last_error;
    j["topics"] = nlohmann::json::array();
    for (const record::BagTopicSummary& t : reader->topics()) {
      const double topic_span = (t.last_ns - t.first_ns) * 1e-9;
      j["topics"].push_back({{"name", t.info.name},
                             {"type", t.info.type},
                             {"serialization_format", t.info.serialization_format},
                             {"count", t.message_count},
                             {"rate_hz", topic_span > 0 ? (t.message_count - 1) / topic_span : 0.0},
                             {"first_ns", t.first_ns},
                             {"last_ns", t.last_ns},
                             {"dropped", t.dropped}});
    }
    std::printf("%s\n", j.dump(2).c_str());
    return 0;
  }
  std::printf("Bag:          %s\n", reader->folder().c_str());
  std::printf("Storage:      sqlite3 (%zu file%s)\n", reader->files().size(),
              reader->files().size() == 1 ? "" : "s");
  std::printf("Duration:     %.3f s\n", span_s);
  if (reader->message_count() > 0) {
    std::printf("Start:        %s\n", FormatTime(reader->start_ns()).c_str());
    std::printf("End:          %s\n", FormatTime(reader->end_ns()).c_str());
  }
  std::printf("Messages:     %llu\n", static_cast<unsigned long long>(reader->message_count()));
  std::printf("Dropped:      %llu (queue full), %llu lost to write errors%s%s\n",
              static_cast<unsigned long long>(c.dropped),
              static_cast<unsigned long long>(c.write_failures),
              c.last_error.empty() ? "" : "; last error: ", c.last_error.c_str());
  std::printf("Topics:\n");
  for (const record::BagTopicSummary& t : reader->topics()) {
    const double topic_span = (t.last_ns - t.first_ns) * 1e-9;
    std::printf("  %-34s %-32s %8llu msgs %8.2f Hz  dropped %llu\n", t.info.name.c_str(),
                t.info.type.c_str(), static_cast<unsigned long long>(t.message_count),
                topic_span > 0 ? (t.message_count - 1) / topic_span : 0.0,
                static_cast<unsigned long long>(t.dropped));
  }
  return 0;
}

}  // namespace

int RunBag(int argc, char** argv) {
  if (argc >= 2 && std::strcmp(argv[1], "info") == 0) return RunBagInfo(argc - 1, argv + 1);
  const bool help =
      argc >= 2 && (std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0);
  std::fprintf(help ? stdout : stderr,
               "usage: kerf bag info SESSION [--json]\n"
               "  info   topics, types, counts, rates, time span and drops of a recording\n");
  return help ? 0 : 2;
}

}  // namespace kerf::cli
