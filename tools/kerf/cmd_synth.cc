// `kerf synth`: render a synthetic workshop scene with exact ground truth.
// Parsing only; the work is kerf::synth::WriteSequence (tools/synth).
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>

#include "server/core/calibration_io.h"
#include "tools/kerf/commands.h"
#include "tools/synth/scene.h"
#include "tools/synth/sequence.h"

namespace kerf::cli {

int RunSynth(int argc, char** argv) {
  CLI::App app{
      "Render a synthetic workshop scene (beam, tags, camera trajectory, effects) with exact "
      "ground truth: frames/, calib.yml, gt_poses.tum, gt_markers.yml, gt_corners.jsonl, "
      "gt_mesh.ply, scene.json. Scene format: docs/synth.md.",
      "kerf synth"};
  std::string scene_path, builtin, out_dir;
  synth::SequenceOptions options;
  bool list = false, no_images = false;
  int frames_override = 0;
  uint64_t seed = 0;
  app.add_option("scene", scene_path, "scene JSON file")->check(CLI::ExistingFile);
  app.add_option("--builtin", builtin, "a built-in scene instead of a file (see --list)");
  app.add_flag("--list", list, "list the built-in scenes and exit");
  app.add_option("-o,--output", out_dir, "output folder (created)");
  app.add_option("--first", options.first_frame, "first frame to render")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--max-frames", options.max_frames, "render at most this many frames");
  app.add_option("--every", options.every, "render every k-th frame")->check(CLI::PositiveNumber);
  app.add_option("--frames", frames_override, "override the trajectory's frame count")
      ->check(CLI::PositiveNumber);
  app.add_option("--seed", seed, "override the scene's seed");
  app.add_flag("--no-images", no_images, "write the ground truth only");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  if (list) {
    for (const std::string& name : synth::BuiltinSceneNames()) std::printf("%s\n", name.c_str());
    return 0;
  }
  if (scene_path.empty() == builtin.empty()) {
    std::fprintf(stderr, "kerf synth: give exactly one of SCENE.json or --builtin NAME\n");
    return 2;
  }
  if (out_dir.empty()) {
    std::fprintf(stderr, "kerf synth: -o OUTDIR is required\n");
    return 2;
  }
  synth::Scene scene;
  const Status loaded =
      builtin.empty() ? synth::ReadScene(scene_path, &scene) : synth::BuiltinScene(builtin, &scene);
  if (!loaded.ok()) {
    std::fprintf(stderr, "kerf synth: %s\n", loaded.message().c_str());
    return 1;
  }
  std::fprintf(stderr, "camera: %s from scene '%s'\n", DescribeCameraModel(scene.camera).c_str(),
               scene.name.c_str());
  if (frames_override > 0) scene.trajectory.frames = frames_override;
  if (seed != 0) scene.seed = seed;
  options.images = !no_images;
  const auto start = std::chrono::steady_clock::now();
  auto progress = [&](int done, int total) {
    if (done % 10 == 0 || done == total) {
      const double s =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      std::fprintf(stderr, "\rkerf synth: %d/%d frames (%.1f frames/s)", done, total,
                   done / std::max(s, 1e-9));
      if (done == total) std::fprintf(stderr, "\n");
    }
  };
  const Status written = synth::WriteSequence(scene, out_dir, options, progress);
  if (!written.ok()) {
    const std::string source = builtin.empty() ? scene_path : "--builtin " + builtin;
    std::fprintf(stderr, "\nkerf synth: %s\n", written.WithContext(source).message().c_str());
    return 1;
  }
  std::printf(
      "kerf synth: scene '%s' -> %s (frames/, calib.yml, gt_poses.tum, gt_markers.yml, "
      "gt_corners.jsonl, gt_mesh.ply, scene.json)\n",
      scene.name.c_str(), out_dir.c_str());
  return 0;
}

}  // namespace kerf::cli
