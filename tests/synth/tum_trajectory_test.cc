#include "server/core/tum_trajectory.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "tests/support/test_env.h"

namespace kerf {
namespace {

std::vector<TumPose> ThreePoses() {
  std::vector<TumPose> poses(3);
  for (int i = 0; i < 3; ++i) {
    poses[i].timestamp = 1765530000.0 + i / 30.0;
    poses[i].T = Rigid3d::Identity();
    poses[i].T.linear() = RotationFromAngleAxis(Eigen::Vector3d(0.1 * i, -0.2, 0.3 + i));
    poses[i].T.translation() = Eigen::Vector3d(0.01 * i, -0.25, 0.4);
    poses[i].extra = {std::to_string(5 + i), "0.123", i == 1 ? "relocalized" : "tracking"};
  }
  return poses;
}

TEST(TumTrajectory, RoundTripKeepsPosesAndTheSidecarKeepsTheExtras) {
  const std::vector<TumPose> poses = ThreePoses();
  const std::string path = (testing::TempDir() / "traj.tum").string();
  ASSERT_TRUE(
      WriteTumTrajectory(path, poses, {"T_beam_camera"}, {"markers_used", "rms_px", "state"}).ok());
  EXPECT_EQ(TumSidecarPath(path), (testing::TempDir() / "traj.frames.csv").string());
  std::vector<TumPose> read;
  ASSERT_TRUE(ReadTumTrajectory(path, &read).ok());
  ASSERT_EQ(read.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(read[i].timestamp, poses[i].timestamp, 1e-6);
    EXPECT_LT((read[i].T.translation() - poses[i].T.translation()).norm(), 1e-8);
    EXPECT_LT(RotationAngleBetween(read[i].T.rotation(), poses[i].T.rotation()), 1e-8);
    EXPECT_TRUE(read[i].extra.empty());  // the TUM file has 8 columns
  }
  std::vector<std::string> columns;
  bool found = false;
  ASSERT_TRUE(ReadTumSidecar(path, &read, &columns, &found).ok());
  EXPECT_TRUE(found);
  EXPECT_EQ(columns, (std::vector<std::string>{"markers_used", "rms_px", "state"}));
  for (int i = 0; i < 3; ++i) EXPECT_EQ(read[i].extra, poses[i].extra);
}

// evo's file_interface.read_tum_trajectory_file: csv rows split at single
// spaces, '#' lines skipped, exactly 8 entries per row ("TUM trajectory files
// must have 8 entries per row and no trailing delimiter"), all floats.
void ExpectEvoReadsIt(const std::string& path, size_t rows) {
  std::ifstream in(path);
  std::string line;
  size_t data_rows = 0;
  while (std::getline(in, line)) {
    if (line.rfind("#", 0) == 0) continue;
    std::vector<std::string> fields;
    size_t start = 0;
    while (true) {
      const size_t space = line.find(' ', start);
      fields.push_back(line.substr(start, space - start));
      if (space == std::string::npos) break;
      start = space + 1;
    }
    ASSERT_EQ(fields.size(), 8u) << path << ": '" << line << "'";
    for (const std::string& f : fields) {
      size_t used = 0;
      EXPECT_NO_THROW(std::stod(f, &used)) << f;
      EXPECT_EQ(used, f.size()) << f;
    }
    ++data_rows;
  }
  EXPECT_EQ(data_rows, rows);
}

TEST(TumTrajectory, WrittenFilesHaveExactlyEightColumnsAsEvoReadsThem) {
  const std::string path = (testing::TempDir() / "evo.tum").string();
  ASSERT_TRUE(WriteTumTrajectory(path, ThreePoses(), {"header"}, {"a", "b", "c"}).ok());
  ExpectEvoReadsIt(path, 3);
  // Without column names the extras are not written at all (still 8).
  const std::string plain = (testing::TempDir() / "plain.tum").string();
  ASSERT_TRUE(WriteTumTrajectory(plain, ThreePoses()).ok());
  ExpectEvoReadsIt(plain, 3);
  EXPECT_FALSE(std::filesystem::exists(TumSidecarPath(plain)));
}

TEST(TumTrajectory, SidecarErrorsNameTheFile) {
  const std::string path = (testing::TempDir() / "side.tum").string();
  std::vector<TumPose> poses = ThreePoses();
  ASSERT_TRUE(WriteTumTrajectory(path, poses, {}, {"a", "b", "c"}).ok());
  poses.pop_back();  // the sidecar has one row more than these poses
  std::vector<std::string> columns;
  bool found = false;
  Status s = ReadTumSidecar(path, &poses, &columns, &found);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("side.frames.csv"), std::string::npos) << s.message();
  poses = ThreePoses();
  poses[2].timestamp += 1.0;
  s = ReadTumSidecar(path, &poses, &columns, &found);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("timestamp"), std::string::npos) << s.message();
  // Mismatched value counts are refused when writing.
  poses = ThreePoses();
  poses[0].extra.pop_back();
  EXPECT_FALSE(WriteTumTrajectory(path, poses, {}, {"a", "b", "c"}).ok());
}

TEST(TumTrajectory, ToleratesCommentsBlankLinesAndExtraColumns) {
  const std::string path = (testing::TempDir() / "traj.tum").string();
  {
    std::ofstream out(path);
    out << "# timestamp tx ty tz qx qy qz qw\n\n"
        << "1.0 0 0 0 0 0 0 1\n"
        << "  # indented comment\n"
        << "2.0 1 2 3 0 0 0.7071067811865476 0.7071067811865476 5 extra\r\n";
  }
  std::vector<TumPose> poses;
  ASSERT_TRUE(ReadTumTrajectory(path, &poses).ok());
  ASSERT_EQ(poses.size(), 2u);
  EXPECT_EQ(poses[1].T.translation(), Eigen::Vector3d(1, 2, 3));
  // 90 degrees about z: x axis goes to y.
  EXPECT_LT((poses[1].T.rotation() * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitY()).norm(),
            1e-12);
  EXPECT_EQ(poses[1].extra, (std::vector<std::string>{"5", "extra"}));
}

TEST(TumTrajectory, ErrorsNameFileLineAndColumn) {
  const std::string path = (testing::TempDir() / "bad.tum").string();
  {
    std::ofstream out(path);
    out << "1.0 0 0 0 0 0 0 1\n2.0 0 0 zz 0 0 0 1\n";
  }
  std::vector<TumPose> poses;
  Status status = ReadTumTrajectory(path, &poses);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("bad.tum:2"), std::string::npos) << status.message();
  EXPECT_NE(status.message().find("tz"), std::string::npos) << status.message();
  {
    std::ofstream out(path);
    out << "1.0 0 0 0 0 0 0\n";
  }
  status = ReadTumTrajectory(path, &poses);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("bad.tum:1"), std::string::npos);
  {
    std::ofstream out(path);
    out << "1.0 0 0 0 0 0 0 0\n";
  }
  EXPECT_FALSE(ReadTumTrajectory(path, &poses).ok());  // zero quaternion
  EXPECT_FALSE(ReadTumTrajectory(path + ".missing", &poses).ok());
}

}  // namespace
}  // namespace kerf
