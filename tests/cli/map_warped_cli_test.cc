// `kerf map` on a folder of rendered frames from a rolling-shutter camera
// (30 us per row, a fast sweep that bends the map as a whole): it must exit
// non-zero and write nothing, and with --allow-warped write the map (and
// warn). The folder is what `kerf synth` writes (frames/*.png, calib.yml).
#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "mapstore/map_file.h"
#include "tests/support/test_env.h"
#include "tools/kerf/commands.h"
#include "tools/synth/scene.h"
#include "tools/synth/sequence.h"

namespace kerf {
namespace {

namespace fs = std::filesystem;

int RunKerfMap(std::vector<std::string> args) {
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  return cli::RunMap(int(argv.size()), argv.data());
}

TEST(MapWarpedCli, RollingShutterFolderIsRefusedUnlessAllowWarped) {
  synth::Scene scene;
  ASSERT_TRUE(synth::BuiltinScene("workshop-mapping", &scene).ok());
  // As tests/slam/warped_map_rolling_shutter_test.cc: 0.6 m, two fast passes.
  scene.beam_size.x() = 0.6;
  scene.trajectory.frames = 60;
  scene.trajectory.passes = 2;
  scene.effects.rolling_shutter_line_s = 30e-6;
  const fs::path dir = testing::TempDir() / "rolling";
  ASSERT_TRUE(synth::WriteSequence(scene, dir.string(), synth::SequenceOptions()).ok());
  const std::string out = (testing::TempDir() / "rolling.kmap").string();
  fs::remove(out);
  const std::vector<std::string> args = {"map",
                                         "--input",
                                         (dir / "frames").string(),
                                         "--calib",
                                         (dir / "calib.yml").string(),
                                         "--family",
                                         "stag-hd11",
                                         "--tag-size",
                                         "0.020",
                                         "-o",
                                         out,
                                         "--quiet"};
  EXPECT_NE(RunKerfMap(args), 0);
  EXPECT_FALSE(fs::exists(out)) << "a warped map was written";

  std::vector<std::string> allow = args;
  allow.push_back("--allow-warped");
  ASSERT_EQ(RunKerfMap(allow), 0);
  ASSERT_TRUE(fs::exists(out));
  BeamMap map;
  ASSERT_TRUE(ReadMapFile(out, &map).ok());
  EXPECT_GT(map.markers.size(), 20u);
}

}  // namespace
}  // namespace kerf
