// `kerf eval poses` and `kerf track` called in-process (tools/kerf/commands.h).
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "server/core/tum_trajectory.h"
#include "tests/support/test_env.h"
#include "tools/kerf/commands.h"

namespace kerf {
namespace {

int RunCommand(int (*command)(int, char**), std::vector<std::string> args) {
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  return command(static_cast<int>(argv.size()), argv.data());
}

TEST(EvalPosesCli, WritesJsonAndPlots) {
  const auto dir = testing::TempDir();
  std::vector<TumPose> gt, est;
  for (int i = 0; i < 90; ++i) {
    TumPose p;
    p.timestamp = 10.0 + i / 30.0;
    p.T.translation() = Eigen::Vector3d(0.003 * i, 0.01 * std::sin(0.1 * i), 0.2);
    p.T.linear() = Eigen::AngleAxisd(0.01 * i, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    gt.push_back(p);
    if (i >= 40 && i < 50) continue;  // lost
    p.T.translation().x() += 0.0002;  // 0.2 mm
    p.extra = {"6", "0.210", "tracking"};
    est.push_back(p);
  }
  ASSERT_TRUE(WriteTumTrajectory((dir / "gt.tum").string(), gt).ok());
  ASSERT_TRUE(
      WriteTumTrajectory((dir / "est.tum").string(), est, {}, {"markers_used", "rms_px", "state"})
          .ok());
  std::ofstream(dir / "ops.csv") << "name,start,end\nplunge,10.0,12.0\n";
  const std::string json = (dir / "out.json").string();
  ASSERT_EQ(
      RunCommand(cli::RunEvalPoses,
                 {"poses", "--est", (dir / "est.tum").string(), "--gt", (dir / "gt.tum").string(),
                  "--ops", (dir / "ops.csv").string(), "--json", json, "--no-align"}),
      0);
  nlohmann::json j;
  std::ifstream(json) >> j;
  EXPECT_EQ(j["sequence"]["gt_frames"], 90);
  EXPECT_EQ(j["sequence"]["tracked_frames"], 80);
  EXPECT_NEAR(j["sequence"]["position_error_mm"]["mean"].get<double>(), 0.2, 1e-6);
  EXPECT_NEAR(j["sequence"]["tags_per_frame"]["mean"].get<double>(), 6.0, 1e-9);
  ASSERT_EQ(j["operations"].size(), 1u);
  EXPECT_EQ(j["operations"][0]["name"], "plunge");
  EXPECT_EQ(j["plots"].size(), 4u);
  EXPECT_TRUE(std::filesystem::exists(dir / "out_plunge_cfv.png"));
}

// Files written before the sidecar carried `markers_used rms_px state` as
// columns 9-11; kerf eval reads both layouts alike (lost rows skipped).
TEST(EvalPosesCli, ReadsOldElevenColumnFilesAndNewOnesAlike) {
  const auto dir = testing::TempDir();
  std::vector<TumPose> gt, est;
  std::string old_file = "# timestamp tx ty tz qx qy qz qw markers_used rms_px state\n";
  for (int i = 0; i < 30; ++i) {
    TumPose p;
    p.timestamp = 5.0 + i / 30.0;
    p.T.translation() = Eigen::Vector3d(0.002 * i, 0.0, 0.25);
    gt.push_back(p);
    p.T.translation().y() += 0.0005;
    p.extra = {std::to_string(3 + i % 4), "0.150", i == 7 ? "lost" : "tracking"};
    est.push_back(p);
    old_file += FormatTumLine(p) + " " + p.extra[0] + " " + p.extra[1] + " " + p.extra[2] + "\n";
  }
  ASSERT_TRUE(WriteTumTrajectory((dir / "gt.tum").string(), gt).ok());
  ASSERT_TRUE(
      WriteTumTrajectory((dir / "new.tum").string(), est, {}, {"markers_used", "rms_px", "state"})
          .ok());
  std::ofstream(dir / "old.tum") << old_file;
  nlohmann::json results[2];
  const char* names[2] = {"old", "new"};
  for (int k = 0; k < 2; ++k) {
    const std::string json = (dir / (std::string(names[k]) + ".json")).string();
    ASSERT_EQ(
        RunCommand(cli::RunEvalPoses,
                   {"poses", "--est", (dir / (std::string(names[k]) + ".tum")).string(), "--gt",
                    (dir / "gt.tum").string(), "--json", json, "--no-align", "--no-plots"}),
        0);
    std::ifstream(json) >> results[k];
  }
  for (const nlohmann::json& j : results) {
    EXPECT_EQ(j["sequence"]["tracked_frames"], 29);  // the "lost" row is skipped
    EXPECT_NEAR(j["sequence"]["position_error_mm"]["mean"].get<double>(), 0.5, 1e-6);
  }
  EXPECT_EQ(results[0]["sequence"]["tags_per_frame"], results[1]["sequence"]["tags_per_frame"]);
  EXPECT_GT(results[1]["sequence"]["tags_per_frame"]["mean"].get<double>(), 3.0);
}

TEST(EvalPosesCli, BadInputExitsNonZero) {
  const auto dir = testing::TempDir();
  std::ofstream(dir / "bad.tum") << "1.0 0 0 0 0 0 0\n";  // 7 columns
  EXPECT_NE(RunCommand(cli::RunEvalPoses,
                       {"poses", "--est", (dir / "bad.tum").string(), "--gt",
                        (dir / "bad.tum").string(), "--json", (dir / "o.json").string()}),
            0);
  EXPECT_FALSE(std::filesystem::exists(dir / "o.json"));
  EXPECT_NE(RunCommand(cli::RunEvalPoses, {"poses", "--json", "x.json"}), 0);  // missing --est/--gt
}

TEST(TrackCli, MissingFilesExitNonZero) {
  const auto dir = testing::TempDir();
  EXPECT_NE(RunCommand(cli::RunTrack,
                       {"track", "--map", (dir / "none.kmap").string(), "--input", dir.string(),
                        "--calib", (dir / "none.yml").string(), "-o", (dir / "o.tum").string()}),
            0);
  EXPECT_FALSE(std::filesystem::exists(dir / "o.tum"));
  EXPECT_EQ(RunCommand(cli::RunTrack, {"track", "--help"}), 0);
}

}  // namespace
}  // namespace kerf
