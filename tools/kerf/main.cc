// `kerf`: one command, git-style subcommands, that starts in milliseconds.
//
// The light commands (help, version, the store) are linked into this binary
// with only the libraries they use (Protobuf, SQLite). Every other command
// needs the engine (OpenCV, Ceres, CGAL,
// the renderer: ~270 shared libraries, ~0.25 s of CPU just to load), so this
// binary hands it to `kerf-engine`, which has them all, by exec'ing it with
// the same arguments: a heavy command pays ~1 ms more, a light one never
// loads the engine. docs/install.md has the measurements.
#include <cstdio>
#include <cstring>
#include <string>

#include "tools/kerf/commands.h"
#include "tools/kerf/engine_exec.h"
#include "tools/kerf/version_text.h"

namespace {

struct Command {
  const char* name;
  int (*run)(int, char**);  // nullptr: an engine command (kerf-engine)
  const char* summary;
};

constexpr Command kCommands[] = {
    {"synth", nullptr, "render a synthetic workshop scene with exact ground truth"},
    {"calibrate", nullptr, "calibrate a camera from board images"},
    {"detect", nullptr, "detect markers in images, one JSON line per image"},
    {"stripes", nullptr, "print-ready marker stripes (PDF/SVG)"},
    {"map", nullptr, "map a beam; info, export, import, merge maps"},
    {"track", nullptr, "track a camera against a stored beam map"},
    {"reconstruct", nullptr, "beam mesh from a map's tags"},
    {"eval", nullptr, "evaluate poses or meshes against ground truth"},
    {"maps", kerf::cli::RunMaps, "the per-beam map store"},
    // The DDS clients: DDS discovery takes longer than loading the engine.
    {"watch", nullptr, "print poses a running kerfd publishes"},
    {"request", nullptr, "send one request to a running kerfd (map, relocalize, ...)"},
    {"bench", nullptr, "run Kerf's benchmarks"},
    {"record", nullptr, "record what kerfd publishes into a ROS 2 bag"},
    {"replay", nullptr, "republish a recording on DDS with its timing"},
    {"bag", nullptr, "inspect a recording (kerf bag info)"},
};

void PrintUsage(FILE* out) {
  std::fprintf(out, "usage: kerf <command> [options]   (kerf <command> --help for details)\n\n");
  for (const Command& c : kCommands) std::fprintf(out, "  %-12s %s\n", c.name, c.summary);
  std::fprintf(out, "\n  --version    print the version, protocol and file format versions\n");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0) {
    PrintUsage(argc < 2 ? stderr : stdout);
    return argc < 2 ? 2 : 0;
  }
  if (std::strcmp(argv[1], "--version") == 0) {
    std::fputs(kerf::cli::VersionText().c_str(), stdout);
    return 0;
  }
  for (const Command& c : kCommands) {
    if (argv[1] != std::string(c.name)) continue;
    if (c.run != nullptr) return c.run(argc - 1, argv + 1);
    return kerf::cli::ExecEngine(argc, argv);  // returns only on failure
  }
  std::fprintf(stderr, "kerf: unknown command '%s'\n\n", argv[1]);
  PrintUsage(stderr);
  return 2;
}
