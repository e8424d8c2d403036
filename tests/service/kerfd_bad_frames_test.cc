// Containment in a real kerfd (issue #13): the 68-byte PNG whose header
// claims 60000x60000 pixels, and a zero-byte frame, copied into the folder of
// one running image tool. Before the fix the PNG aborted kerfd and every
// tool (uncaught cv::Exception), and a zero-byte frame restarted its tool
// from frame 0 (the frames after it were never played). Now kerfd keeps
// serving, the other tool is untouched, and the tool with the bad files
// counts them (in its camera_message and log; ToolStatus on the wire is
// protocol 2's, unchanged), names them, and plays every good frame
// of each pass.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "client-sdk/client.h"
#include "mapstore/store/map_store.h"
#include "server/core/calibration_io.h"
#include "tests/service/process_util.h"
#include "tests/service/service_test_util.h"
#include "tests/support/test_env.h"

namespace kerf {
namespace {

using namespace kerf::client;
namespace fs = std::filesystem;

constexpr int kDomain = 147;
constexpr int kGoodFrames = 10;

void WriteFrames(const fs::path& dir) {
  fs::create_directories(dir);
  for (int i = 0; i < kGoodFrames; ++i) {
    char name[32];
    std::snprintf(name, sizeof(name), "frame%02d.png", i);
    ASSERT_TRUE(cv::imwrite((dir / name).string(), cv::Mat(48, 64, CV_8UC1, cv::Scalar(20 * i))));
  }
}

// Bad frames kerfd skipped for `tool`, from its log (one line each).
uint64_t BadFramesLogged(const std::string& log, const std::string& tool) {
  std::ifstream in(log);
  const std::string mark = "tool " + tool + ": skipped a bad frame: ";
  uint64_t n = 0;
  for (std::string line; std::getline(in, line);) n += line.find(mark) != std::string::npos;
  return n;
}

std::optional<ToolStatus> Tool(Client& client, const std::string& id) {
  auto st = client.Status();
  if (!st) return std::nullopt;
  for (const ToolStatus& t : st->tools) {
    if (t.tool_id == id) return t;
  }
  return std::nullopt;
}

TEST(KerfdBadFramesTest, CraftedPngAndEmptyFrameInOneToolsFolder) {
  const fs::path dir = testing::TempDir();
  WriteFrames(dir / "saw");
  WriteFrames(dir / "drill");
  ASSERT_TRUE(
      WriteCalibration((dir / "calib.yml").string(), Camera::Pinhole(64, 48, 60, 60, 31.5, 23.5))
          .ok());
  {
    std::unique_ptr<MapStore> store;  // an empty store: the tools stay idle
    ASSERT_TRUE(MapStore::Open((dir / "store").string(), StoreOptions{}, &store).ok());
  }
  const std::string config = (dir / "kerfd.yaml").string();
  std::ofstream(config) << "server_id: kerfd-bad-frames\nstatus_period_s: 0.1\nstore: store\n"
                        << "dds: {domain: " << kDomain << ", config: '"
                        << (testing::SourceDir() / "deploy/cyclonedds-loopback.xml").string()
                        << "'}\ntools:\n"
                        << "  - {tool_id: saw, source: saw, fps: 40, calibration: calib.yml}\n"
                        << "  - {tool_id: drill, source: drill, fps: 40, calibration: calib.yml}\n";
  testing::ChildProcess kerfd;
  const std::string log = (dir / "kerfd.log").string();
  ASSERT_TRUE(kerfd.Start(
      {(testing::BinaryDir() / "server/service/kerfd/kerfd").string(), "--config", config}, {},
      log));
  ClientOptions co;
  co.domain_id = kDomain;
  std::string error;
  auto client = Client::Create(co, &error);
  ASSERT_TRUE(client) << error;
  ASSERT_TRUE(client->WaitForServer(20.0));
  ASSERT_TRUE(testing::WaitUntil(
      [&] {
        auto d = Tool(*client, "drill");
        return d && d->frames_captured > 0;
      },
      20.0));

  // Sorted into the middle of the folder: frame04 < frame04b < frame04c < frame05.
  fs::copy_file(testing::SourceDir() / "tests/fuzz/corpus/image/regression-png-60000x60000.png",
                dir / "drill" / "frame04b.png");
  std::ofstream(dir / "drill" / "frame04c.png").close();

  // The folder is listed again at its next pass; from then on every pass has
  // two bad frames, each counted.
  ASSERT_TRUE(testing::WaitUntil([&] { return BadFramesLogged(log, "drill") >= 6; }, 30.0))
      << "drill: " << (Tool(*client, "drill") ? Tool(*client, "drill")->camera_message : "?");
  const ToolStatus before = *Tool(*client, "drill");
  const uint64_t bad_before = BadFramesLogged(log, "drill");
  const ToolStatus saw_before = *Tool(*client, "saw");
  ASSERT_TRUE(testing::WaitUntil(
      [&] {
        auto d = Tool(*client, "drill");
        return d && d->camera_reopens >= before.camera_reopens + 6;
      },
      30.0));
  const ToolStatus after = *Tool(*client, "drill");
  // Every pass plays all 10 good frames (a restart at the bad frame would
  // play 5): captured frames per reopen over 6+ passes (the two samples fall
  // anywhere in a pass: +-10 frames over the span).
  const double passes = after.camera_reopens - before.camera_reopens;
  const double per_pass = (after.frames_captured - before.frames_captured) / passes;
  EXPECT_GE(per_pass, kGoodFrames - 2.0) << after.frames_captured << " " << before.frames_captured;
  EXPECT_LE(per_pass, kGoodFrames + 2.0);
  EXPECT_GE(BadFramesLogged(log, "drill"), bad_before + 2 * static_cast<uint64_t>(passes) - 2);

  // kerfd is alive, the other tool untouched (no bad frames, still serving).
  EXPECT_TRUE(kerfd.running());
  EXPECT_FALSE(kerfd.Wait(0.0).has_value());
  const ToolStatus saw = *Tool(*client, "saw");
  EXPECT_EQ(BadFramesLogged(log, "saw"), 0u);
  EXPECT_GT(saw.frames_captured, saw_before.frames_captured);
  EXPECT_EQ(saw.camera_message.find("bad frame"), std::string::npos);

  kerfd.Signal(SIGTERM);
  EXPECT_EQ(kerfd.Wait(10.0), std::optional<int>(0));
  // The log names the file and the claimed size.
  std::ifstream in(log);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("frame04b.png"), std::string::npos) << text;
  EXPECT_NE(text.find("60000x60000"), std::string::npos);
  EXPECT_NE(text.find("frame04c.png: empty file"), std::string::npos);
}

}  // namespace
}  // namespace kerf
