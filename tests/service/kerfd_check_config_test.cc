// `kerfd --check-config` as a process (issue #13): it runs the checks of a
// start and then opens every source once. Before, it answered OK for
// `synthetic:builtin:NAME` (rewritten into a path that never opened, even
// for a scene that does not exist), for `rtsp://` (made a path), for
// `fps: .inf` and for a missing `dds.config`.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "mapstore/store/map_store.h"
#include "server/core/calibration_io.h"
#include "tests/service/process_util.h"
#include "tests/support/test_env.h"
#include "tools/synth/scene.h"

namespace kerf {
namespace {

namespace fs = std::filesystem;

struct CheckResult {
  std::optional<int> exit;
  std::string output;
};

CheckResult CheckConfig(const fs::path& dir, const std::string& name, const std::string& tools,
                        const std::string& extra = "") {
  const std::string config = (dir / (name + ".yaml")).string();
  std::ofstream(config) << "store: store\n" << extra << "tools:\n" << tools;
  const std::string log = (dir / (name + ".log")).string();
  testing::ChildProcess check;
  EXPECT_TRUE(check.Start({(testing::BinaryDir() / "server/service/kerfd/kerfd").string(),
                           "--config", config, "--check-config"},
                          {}, log));
  CheckResult r;
  r.exit = check.Wait(60.0);
  std::ifstream in(log);
  r.output.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  return r;
}

class KerfdCheckConfigTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::TempDir();
    synth::Scene scene;
    ASSERT_TRUE(synth::BuiltinScene("drill", &scene).ok());
    ASSERT_TRUE(WriteCalibration((dir_ / "calib.yml").string(), scene.camera).ok());
    std::unique_ptr<MapStore> store;
    ASSERT_TRUE(MapStore::Open((dir_ / "store").string(), StoreOptions{}, &store).ok());
  }
  fs::path dir_;
};

TEST_F(KerfdCheckConfigTest, BuiltinSceneIsOpenedNotMadeAPath) {
  CheckResult r = CheckConfig(
      dir_, "builtin",
      "  - {tool_id: drill, source: 'synthetic:builtin:drill', calibration: calib.yml}\n");
  EXPECT_EQ(r.exit, std::optional<int>(0)) << r.output;
  EXPECT_NE(r.output.find("every source opened"), std::string::npos) << r.output;

  r = CheckConfig(dir_, "unknown",
                  "  - {tool_id: drill, source: 'synthetic:builtin:no-such-scene', calibration: "
                  "calib.yml}\n");
  EXPECT_EQ(r.exit, std::optional<int>(2)) << r.output;
  EXPECT_NE(r.output.find("unknown built-in scene 'no-such-scene'"), std::string::npos) << r.output;
}

TEST_F(KerfdCheckConfigTest, StreamUrlIsOpenedAsAStream) {
  // Nothing listens on port 9 of the loopback: refused at once.
  const CheckResult r = CheckConfig(
      dir_, "rtsp",
      "  - {tool_id: saw, source: 'rtsp://127.0.0.1:9/stream', calibration: calib.yml}\n");
  EXPECT_EQ(r.exit, std::optional<int>(2)) << r.output;
  EXPECT_NE(r.output.find("rtsp://127.0.0.1:9/stream: cannot open the stream"), std::string::npos)
      << r.output;
  EXPECT_EQ(r.output.find(dir_.string() + "/rtsp:"), std::string::npos) << r.output;
}

TEST_F(KerfdCheckConfigTest, TheStartsChecksRunToo) {
  CheckResult r = CheckConfig(dir_, "inf", "  - {tool_id: a, source: orbit, fps: .inf}\n");
  EXPECT_EQ(r.exit, std::optional<int>(2)) << r.output;
  EXPECT_NE(r.output.find("tools[0].fps"), std::string::npos) << r.output;
  r = CheckConfig(dir_, "dds", "  - {tool_id: a, source: orbit}\n", "dds: {config: nope.xml}\n");
  EXPECT_EQ(r.exit, std::optional<int>(2)) << r.output;
  EXPECT_NE(r.output.find("dds.config"), std::string::npos) << r.output;
  r = CheckConfig(dir_, "tum", "  - {tool_id: a, source: 'tum:none.tum'}\n");
  EXPECT_EQ(r.exit, std::optional<int>(2)) << r.output;
  EXPECT_NE(r.output.find("none.tum does not exist"), std::string::npos) << r.output;
  // kerfd itself refuses the same file at start (exit 2, before DDS).
  testing::ChildProcess kerfd;
  ASSERT_TRUE(kerfd.Start({(testing::BinaryDir() / "server/service/kerfd/kerfd").string(),
                           "--config", (dir_ / "tum.yaml").string()},
                          {}, (dir_ / "start.log").string()));
  EXPECT_EQ(kerfd.Wait(30.0), std::optional<int>(2));

  // A folder whose first frame is the crafted PNG: OK, with a warning.
  fs::create_directories(dir_ / "frames");
  fs::copy_file(testing::SourceDir() / "tests/fuzz/corpus/image/regression-png-60000x60000.png",
                dir_ / "frames/000.png");
  r = CheckConfig(dir_, "png", "  - {tool_id: a, source: frames, calibration: calib.yml}\n");
  EXPECT_EQ(r.exit, std::optional<int>(0)) << r.output;
  EXPECT_NE(r.output.find("warning: its first frame does not decode"), std::string::npos)
      << r.output;
}

}  // namespace
}  // namespace kerf
