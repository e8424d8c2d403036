// The `kerf` commands that read images, as processes, on a folder holding
// the 68-byte PNG whose header claims 60000x60000 pixels and a zero-byte
// frame among four rendered frames (issue #13). Before: `kerf detect`,
// `track`, `map` and `calibrate` aborted on the PNG (uncaught cv::Exception,
// exit 134), and `kerf track` stopped at the first unreadable frame writing
// nothing. Now each bad frame is named and skipped, and `kerf track` writes
// every frame it tracked even when the input ends early.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "mapstore/map_file.h"
#include "server/core/atomic_file.h"
#include "server/core/calibration_io.h"
#include "server/core/tum_trajectory.h"
#include "tests/service/process_util.h"
#include "tests/support/test_env.h"
#include "tools/synth/ground_truth_map.h"
#include "tools/synth/scene.h"
#include "tools/synth/scene_renderer.h"

namespace kerf {
namespace {

namespace fs = std::filesystem;

struct CliRun {
  std::optional<int> exit;
  std::string output;  // stdout and stderr
};

CliRun Kerf(const fs::path& dir, const std::string& name, std::vector<std::string> args) {
  args.insert(args.begin(), (testing::BinaryDir() / "tools/kerf/kerf").string());
  const std::string log = (dir / (name + ".log")).string();
  testing::ChildProcess child;
  EXPECT_TRUE(child.Start(args, {}, log));
  CliRun r;
  r.exit = child.Wait(240.0);
  std::ifstream in(log);
  r.output.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  return r;
}

class BadImageCliTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(testing::TempDir());
    synth::Scene scene;
    ASSERT_TRUE(synth::BuiltinScene("drill", &scene).ok());
    scene.effects.supersampling = 1;  // fast; the drill's tags stay readable
    synth::SceneRenderer renderer;
    ASSERT_TRUE(renderer.Init(scene).ok());
    fs::create_directories(*dir_ / "frames");
    for (int i = 100; i < 100 + kFrames; ++i) {
      synth::RenderedFrame frame;
      ASSERT_TRUE(renderer.Render(i, &frame).ok());
      char name[16];  // not "f" + std::to_string(i): GCC 12's -Wrestrict misfires on it
      std::snprintf(name, sizeof(name), "f%d.png", i);
      ASSERT_TRUE(cv::imwrite((*dir_ / "frames" / name).string(), frame.image));
    }
    ASSERT_TRUE(
        WriteMapFile((*dir_ / "gt.kmap").string(), synth::GroundTruthBeamMap(renderer)).ok());
    ASSERT_TRUE(WriteCalibration((*dir_ / "calib.yml").string(), renderer.camera()).ok());
    // Sorted after f102: frame positions 3 and 4 of 6.
    fs::copy_file(Bomb(), *dir_ / "frames" / "f102b.png");
    std::ofstream(*dir_ / "frames" / "f102c.png").close();
  }
  static void TearDownTestSuite() { delete dir_; }
  static fs::path Bomb() {
    return testing::SourceDir() / "tests/fuzz/corpus/image/regression-png-60000x60000.png";
  }
  static std::string Frames() { return (*dir_ / "frames").string(); }
  static std::string Path(const std::string& name) { return (*dir_ / name).string(); }

  static constexpr int kFrames = 4;
  static fs::path* dir_;
};
fs::path* BadImageCliTest::dir_ = nullptr;

TEST_F(BadImageCliTest, DetectReportsTheBadImageAndDetectsTheOthers) {
  const CliRun r = Kerf(*dir_, "detect",
                        {"detect", "--family", "stag-hd11", Path("frames/f100.png"),
                         Bomb().string(), Path("frames/f101.png")});
  EXPECT_EQ(r.exit, std::optional<int>(1)) << r.output;  // 1 of 3 images failed
  EXPECT_NE(r.output.find("regression-png-60000x60000.png"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("60000x60000 pixels"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("f101.png\""), std::string::npos) << r.output;  // its JSON line
}

TEST_F(BadImageCliTest, TrackSkipsBadFramesAndTracksTheRest) {
  const CliRun r =
      Kerf(*dir_, "track",
           {"track", "--map", Path("gt.kmap"), "--input", Frames(), "--calib", Path("calib.yml"),
            "-o", Path("poses.tum"), "--stats", Path("stats.json"), "-q"});
  EXPECT_EQ(r.exit, std::optional<int>(0)) << r.output;
  EXPECT_NE(r.output.find("f102b.png"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("f102c.png: empty file"), std::string::npos) << r.output;
  std::vector<TumPose> poses;
  ASSERT_TRUE(ReadTumTrajectory(Path("poses.tum"), &poses).ok());
  EXPECT_EQ(poses.size(), static_cast<size_t>(kFrames));
  std::string stats;
  ASSERT_TRUE(ReadFileToString(Path("stats.json"), &stats).ok());
  EXPECT_NE(stats.find("\"bad_frames\": 2"), std::string::npos) << stats;
}

TEST_F(BadImageCliTest, TrackWritesWhatItTrackedWhenTheInputEndsEarly) {
  // Timestamps for the first 3 frame positions only: the input "ends" at
  // position 5 (f103, the first good frame after the two bad ones).
  std::ofstream(Path("short.tum")) << "10 0 0 0 0 0 0 1\n10.1 0 0 0 0 0 0 1\n10.2 0 0 0 0 0 0 1\n";
  const CliRun r =
      Kerf(*dir_, "track-short",
           {"track", "--map", Path("gt.kmap"), "--input", Frames(), "--calib", Path("calib.yml"),
            "-o", Path("short-poses.tum"), "--timestamps", Path("short.tum"), "-q"});
  EXPECT_EQ(r.exit, std::optional<int>(1)) << r.output;
  EXPECT_NE(r.output.find("short.tum: has 3 lines"), std::string::npos) << r.output;
  std::vector<TumPose> poses;
  ASSERT_TRUE(ReadTumTrajectory(Path("short-poses.tum"), &poses).ok());
  ASSERT_EQ(poses.size(), 3u);
  EXPECT_DOUBLE_EQ(poses[2].timestamp, 10.2);
}

TEST_F(BadImageCliTest, MapAndCalibrateSkipTheBadFramesInsteadOfAborting) {
  const CliRun map =
      Kerf(*dir_, "map",
           {"map", "--input", Frames(), "--calib", Path("calib.yml"), "-o", Path("m.kmap"), "-q"});
  ASSERT_TRUE(map.exit.has_value());
  EXPECT_LT(*map.exit, 128) << map.output;  // an exit, not a signal
  EXPECT_NE(map.output.find("skipped a bad frame"), std::string::npos) << map.output;
  EXPECT_NE(map.output.find("f102b.png"), std::string::npos) << map.output;

  const CliRun cal = Kerf(*dir_, "calibrate",
                          {"calibrate", "--images", Frames(), "--board", "chessboard:9x6:0.025",
                           "-o", Path("c.yml"), "-q"});
  EXPECT_EQ(cal.exit, std::optional<int>(1)) << cal.output;  // no board in these frames
  EXPECT_NE(cal.output.find("2 images skipped"), std::string::npos) << cal.output;
}

}  // namespace
}  // namespace kerf
