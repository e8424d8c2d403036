// `kerf-engine`: the commands that need the engine libraries. `kerf` execs
// it with its own arguments (tools/kerf/main.cc); it is not meant to be run
// by hand, but it behaves like `kerf` for its commands when it is.
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>

#include "server/record/bag_image_source.h"
#include "tools/kerf/commands.h"
#include "tools/synth/synthetic_image_source.h"

namespace {

int RunEval(int argc, char** argv) {
  if (argc >= 2 && std::strcmp(argv[1], "mesh") == 0)
    return kerf::cli::RunEvalMesh(argc - 1, argv + 1);
  if (argc >= 2 && std::strcmp(argv[1], "poses") == 0)
    return kerf::cli::RunEvalPoses(argc - 1, argv + 1);
  const bool help = argc >= 2 && std::strcmp(argv[1], "--help") == 0;
  std::fprintf(help ? stdout : stderr,
               "usage: kerf eval mesh|poses [options]\n"
               "  mesh   reconstruction error E_r of a mesh against a ground-truth mesh\n"
               "  poses  trajectory error and coverage against ground-truth poses\n");
  return help ? 0 : 2;
}

struct Command {
  const char* name;
  int (*run)(int, char**);
};

constexpr Command kCommands[] = {
    {"synth", kerf::cli::RunSynth},
    {"calibrate", kerf::cli::RunCalibrate},
    {"detect", kerf::cli::RunDetect},
    {"stripes", kerf::cli::RunStripes},
    {"map", kerf::cli::RunMap},
    {"track", kerf::cli::RunTrack},
    {"reconstruct", kerf::cli::RunReconstruct},
    {"eval", RunEval},
    {"maps", kerf::cli::RunMaps},
    {"watch", kerf::cli::RunWatch},
    {"request", kerf::cli::RunRequest},
    {"bench", kerf::cli::RunBench},
    {"record", kerf::cli::RunRecord},
    {"replay", kerf::cli::RunReplay},
    {"bag", kerf::cli::RunBag},
};

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 2) {
    for (const Command& c : kCommands) {
      if (argv[1] != std::string(c.name)) continue;
      // `--input synthetic:SCENE.json` works wherever an image source is taken.
      const kerf::Status registered = kerf::synth::RegisterSyntheticImageSource();
      if (!registered.ok()) std::fprintf(stderr, "kerf: %s\n", registered.message().c_str());
      // `--input bag:SESSION:TOOL`: a recording's camera frames.
      const kerf::Status bag = kerf::record::RegisterBagImageSource();
      if (!bag.ok()) std::fprintf(stderr, "kerf: %s\n", bag.message().c_str());
      // The last barrier: an exception is an error message and exit 1, never
      // an abort (commands handle bad input themselves; this catches the rest).
      try {
        return c.run(argc - 1, argv + 1);
      } catch (const std::exception& e) {
        std::fprintf(stderr, "kerf %s: fatal: %s\n", c.name, e.what());
        return 1;
      }
    }
  }
  std::fprintf(stderr, "kerf-engine: run it through `kerf <command>` (see kerf --help)\n");
  return 2;
}
