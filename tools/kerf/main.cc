// `kerf`: one binary, git-style subcommands. A dispatch table over testable
// functions; no argument parsing reaches into the algorithms.
#include <cstdio>
#include <cstring>
#include <string>

#include "tools/kerf/commands.h"
#include "tools/synth/synthetic_image_source.h"

namespace {

struct Command {
  const char* name;
  int (*run)(int, char**);
  const char* summary;
};

int RunEval(int argc, char** argv);

constexpr Command kCommands[] = {
    {"synth", kerf::cli::RunSynth, "render a synthetic workshop scene with exact ground truth"},
    {"calibrate", kerf::cli::RunCalibrate, "calibrate a camera from board images"},
    {"detect", kerf::cli::RunDetect, "detect markers in images, one JSON line per image"},
    {"stripes", kerf::cli::RunStripes, "print-ready marker stripes (PDF/SVG)"},
    {"map", kerf::cli::RunMap, "map a beam; info, export, import, merge maps"},
    {"track", kerf::cli::RunTrack, "track a camera against a stored beam map"},
    {"reconstruct", kerf::cli::RunReconstruct, "beam mesh from a map's tags"},
    {"eval", RunEval, "evaluate poses or meshes against ground truth"},
    {"maps", kerf::cli::RunMaps, "the per-beam map store"},
    {"watch", kerf::cli::RunWatch, "print poses a running kerfd publishes"},
    {"request", kerf::cli::RunRequest,
     "send one request to a running kerfd (map, relocalize, ...)"},
    {"bench", kerf::cli::RunBench, "run Kerf's benchmarks"},
    {"record", kerf::cli::RunRecord, "record what kerfd publishes into a ROS 2 bag"},
    {"replay", kerf::cli::RunReplay, "republish a recording on DDS with its timing"},
    {"bag", kerf::cli::RunBag, "inspect a recording (kerf bag info)"},
};

void PrintUsage(FILE* out) {
  std::fprintf(out, "usage: kerf <command> [options]   (kerf <command> --help for details)\n\n");
  for (const Command& c : kCommands) std::fprintf(out, "  %-12s %s\n", c.name, c.summary);
}

int RunEval(int argc, char** argv) {
  if (argc >= 2 && std::strcmp(argv[1], "mesh") == 0)
    return kerf::cli::RunEvalMesh(argc - 1, argv + 1);
  if (argc >= 2 && std::strcmp(argv[1], "poses") == 0)
    return kerf::cli::RunEvalPoses(argc - 1, argv + 1);
  std::fprintf(argc >= 2 && std::strcmp(argv[1], "--help") == 0 ? stdout : stderr,
               "usage: kerf eval mesh|poses [options]\n"
               "  mesh   reconstruction error E_r of a mesh against a ground-truth mesh\n"
               "  poses  trajectory error and coverage against ground-truth poses\n");
  return argc >= 2 && std::strcmp(argv[1], "--help") == 0 ? 0 : 2;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0) {
    PrintUsage(argc < 2 ? stderr : stdout);
    return argc < 2 ? 2 : 0;
  }
  if (std::strcmp(argv[1], "--version") == 0) {
    std::printf("kerf %s\n", KERF_VERSION);
    return 0;
  }
  // `--input synthetic:SCENE.json` works wherever an image source is taken.
  const kerf::Status registered = kerf::synth::RegisterSyntheticImageSource();
  if (!registered.ok()) std::fprintf(stderr, "kerf: %s\n", registered.message().c_str());
  for (const Command& c : kCommands) {
    if (argv[1] == std::string(c.name)) return c.run(argc - 1, argv + 1);
  }
  std::fprintf(stderr, "kerf: unknown command '%s'\n\n", argv[1]);
  PrintUsage(stderr);
  return 2;
}
