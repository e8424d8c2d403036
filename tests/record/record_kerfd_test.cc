// kerfd's own recording (`record:`) on the synthetic workshop: poses,
// camera frames (PNG: lossless), camera_info, meshes, status and the
// recording's own health, then
//   - re-tracking the recorded frames (`kerf track --input bag:...`) gives
//     the poses kerfd published live;
//   - `kerf eval poses --est bag:...` reads the recording's poses directly;
//   - `kerf replay` + `kerf record --images` bring every image back unchanged;
//   - a kerfd tool with `source: bag:...` tracks the recording again;
//   - a full disk (kerfd recording into a 3 MB tmpfs) is reported on
//     kerf/recording while the tool keeps publishing poses.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <thread>

#include "idl/wire.h"
#include "kerf.h"
#include "ros2/sensor_msgs.h"
#include "server/core/tum_trajectory.h"
#include "server/record/bag_poses.h"
#include "server/record/bag_reader.h"
#include "server/record/bag_topics.h"
#include "server/record/cdr.h"
#include "tests/service/process_util.h"
#include "tests/service/service_test_util.h"
#include "tests/support/test_env.h"

namespace kerf::record {
namespace {

namespace fs = std::filesystem;

std::string Bin(const std::string& rel) { return (testing::BinaryDir() / rel).string(); }
std::string LoopbackXml() {
  return (testing::SourceDir() / "deploy/cyclonedds-loopback.xml").string();
}
std::string LoopbackUri() { return "CYCLONEDDS_URI=file://" + LoopbackXml(); }

// The synthetic workshop once per test binary (rendering is the slow part),
// removed when the binary exits.
struct RemovedAtExit {
  fs::path path;
  ~RemovedAtExit() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

const fs::path& Workshop() {
  static const RemovedAtExit out{[] {
    const fs::path dir =
        fs::temp_directory_path() / ("kerf-record-workshop-" + std::to_string(getpid()));
    testing::ChildProcess render;
    EXPECT_TRUE(
        render.Start({Bin("tests/web/kerf-web-fixture"), "render", dir.string(), "--frames", "12"},
                     {}, (fs::temp_directory_path() / "kerf-record-render.log").string()));
    EXPECT_EQ(render.Wait(600.0), std::optional<int>(0));
    return dir;
  }()};
  return out.path;
}

std::string Config(int domain, const std::string& source, const std::string& record_path,
                   const std::string& session, const std::string& name) {
  const fs::path w = Workshop();
  const std::string path = (testing::TempDir() / (name + ".yaml")).string();
  std::ofstream(path) << "server_id: kerfd-rec\nstatus_period_s: 0.25\nstore: "
                      << (w / "store").string() << "\ndds: {domain: " << domain << ", config: '"
                      << LoopbackXml() << "'}\n"
                      << "record: {path: '" << record_path << "', session: " << session
                      << ", image_format: png}\n"
                      << "tools:\n  - {tool_id: drill, source: '" << source
                      << "', fps: 6, calibration: '" << (w / "drill/calib.yml").string()
                      << "', family: stag-hd11, tag_size: 0.020, beam: demo-beam, preload: true}\n";
  return path;
}

// Runs kerfd until its recording holds `poses` OK poses (the machine may be
// loaded: preloading and tracking take what they take), then stops it.
void RunKerfd(const std::string& config, const std::string& bag, size_t poses,
              const std::string& log) {
  testing::ChildProcess kerfd;
  ASSERT_TRUE(
      kerfd.Start({Bin("server/service/kerfd/kerfd"), "--config", config}, {LoopbackUri()}, log));
  EXPECT_TRUE(testing::WaitUntil(
      [&] {
        std::this_thread::sleep_for(std::chrono::milliseconds(500));  // reading scans the frames
        std::vector<BagPose> got;
        return ReadBagPoses(bag + ":drill", &got).ok() && got.size() >= poses;
      },
      240.0))
      << "fewer than " << poses << " OK poses recorded; see " << log;
  kerfd.Signal(SIGTERM);
  ASSERT_EQ(kerfd.Wait(60.0), std::optional<int>(0)) << "see " << log;
}

struct Image {
  double stamp;
  std::vector<uint8_t> cdr;
};

std::vector<Image> Images(const std::string& bag) {
  std::vector<Image> out;
  std::unique_ptr<BagReader> r;
  EXPECT_TRUE(BagReader::Open(bag, &r).ok());
  if (!r) return out;
  const int topic = r->FindTopic("/kerf/drill/image/compressed");
  EXPECT_GE(topic, 0);
  if (topic < 0) return out;
  r->SetFilter({topic});
  BagMessage m;
  bool end = false;
  CdrSample s(&sensor_msgs_msg_dds__CompressedImage__desc);
  while (r->Next(&m, &end).ok() && !end) {
    EXPECT_TRUE(s.Decode(m.data).ok());
    const auto* img = s.as<sensor_msgs_msg_dds__CompressedImage_>();
    out.push_back({wire::ToSeconds(img->header.stamp.sec, img->header.stamp.nanosec), m.data});
  }
  return out;
}

TEST(RecordKerfdTest, RecordsTheSessionAndRetracksToTheSamePoses) {
  const fs::path dir = testing::TempDir();
  const fs::path rec = dir / "rec";
  const fs::path w = Workshop();
  const std::string live = (rec / "live").string();
  RunKerfd(Config(74, (w / "drill/frames").string(), rec.string(), "live", "live"), live, 20,
           (dir / "kerfd-live.log").string());

  std::unique_ptr<BagReader> r;
  ASSERT_TRUE(BagReader::Open(live, &r).ok());
  std::map<std::string, uint64_t> counts;
  for (const BagTopicSummary& t : r->topics()) counts[t.info.name] = t.message_count;
  for (const char* topic :
       {"/kerf/tool_pose", "/kerf/beam_mesh", "/kerf/beam_info", "/kerf/status", "/kerf/recording",
        "/tf", "/kerf/drill/pose", "/kerf/drill/image/compressed", "/kerf/drill/camera_info"})
    EXPECT_GT(counts[topic], 0u) << topic;
  // One frame (and camera_info) per tracked pose, but for what the bounded
  // queue dropped (counted) on a loaded machine.
  const uint64_t dropped = r->metadata().counters.dropped;
  EXPECT_LE(counts["/kerf/drill/image/compressed"], counts["/kerf/tool_pose"]);
  EXPECT_GE(counts["/kerf/drill/image/compressed"] + dropped, counts["/kerf/tool_pose"]);
  EXPECT_LE(counts["/kerf/drill/camera_info"], counts["/kerf/drill/image/compressed"]);
  EXPECT_GE(counts["/kerf/drill/camera_info"] + dropped, counts["/kerf/drill/image/compressed"]);

  // Every frame is the one a pose was tracked on (same exposure), PNG of the calibrated size.
  std::vector<BagPose> poses;
  ASSERT_TRUE(ReadBagPoses(live + ":drill", &poses).ok());
  ASSERT_GE(poses.size(), 20u);
  const std::vector<Image> images = Images(live);
  std::map<int64_t, const Image*> by_stamp;
  for (const Image& i : images) by_stamp[std::llround(i.stamp * 1e6)] = &i;
  size_t with_frame = 0;
  for (const BagPose& p : poses) with_frame += by_stamp.count(std::llround(p.exposure_time * 1e6));
  EXPECT_GE(with_frame + dropped, poses.size()) << "frames recorded with their poses' exposure";
  {
    CdrSample s(&sensor_msgs_msg_dds__CompressedImage__desc);
    ASSERT_TRUE(s.Decode(images.front().cdr).ok());
    const auto* img = s.as<sensor_msgs_msg_dds__CompressedImage_>();
    EXPECT_STREQ(img->format, "png");
    EXPECT_STREQ(img->header.frame_id, "kerf_tool_drill");
    const cv::Mat decoded =
        cv::imdecode(cv::Mat(1, static_cast<int>(img->data._length), CV_8UC1, img->data._buffer),
                     cv::IMREAD_COLOR);
    const cv::Mat original =
        cv::imread((w / "drill/frames").string() + "/" +
                   fs::directory_iterator(w / "drill/frames")->path().filename().string());
    EXPECT_EQ(decoded.size(), original.size());
  }
  {  // Lossless: each recorded frame is one of the rendered PNGs, pixel for pixel.
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(w / "drill/frames")) files.push_back(e.path());
    std::sort(files.begin(), files.end());
    CdrSample s(&sensor_msgs_msg_dds__CompressedImage__desc);
    ASSERT_TRUE(s.Decode(images[3].cdr).ok());
    const auto* img = s.as<sensor_msgs_msg_dds__CompressedImage_>();
    const cv::Mat decoded =
        cv::imdecode(cv::Mat(1, static_cast<int>(img->data._length), CV_8UC1, img->data._buffer),
                     cv::IMREAD_COLOR);
    bool found = false;
    for (const fs::path& f : files) {
      const cv::Mat original = cv::imread(f.string());
      if (original.size() == decoded.size() && cv::norm(original, decoded, cv::NORM_INF) == 0)
        found = true;
    }
    EXPECT_TRUE(found) << "the recorded frame is not any rendered frame, pixel for pixel";
  }

  // Re-track the recorded frames offline: the poses kerfd published.
  const std::string retrack = (dir / "retrack.tum").string();
  testing::ChildProcess track;
  ASSERT_TRUE(track.Start(
      {Bin("tools/kerf/kerf"), "track", "--map",
       (w / "store/beams/demo-beam/v000001/map.kmap").string(), "--input", "bag:" + live + ":drill",
       "--calib", (w / "drill/calib.yml").string(), "-o", retrack, "-q"},
      {}, (dir / "track.log").string()));
  ASSERT_EQ(track.Wait(300.0), std::optional<int>(0)) << "see " << (dir / "track.log");
  std::vector<TumPose> offline;
  ASSERT_TRUE(ReadTumTrajectory(retrack, &offline).ok());
  std::map<int64_t, const TumPose*> offline_by_stamp;
  for (const TumPose& t : offline) offline_by_stamp[std::llround(t.timestamp * 1e6)] = &t;
  size_t compared = 0;
  double max_dt = 0, max_dr = 0;
  for (const BagPose& p : poses) {
    const auto it = offline_by_stamp.find(std::llround(p.exposure_time * 1e6));
    if (it == offline_by_stamp.end()) continue;
    ++compared;
    const double dt = (it->second->T.translation() - p.T_beam_camera.translation()).norm();
    max_dt = std::max(max_dt, dt);
    max_dr = std::max(
        max_dr,
        Eigen::AngleAxisd(it->second->T.linear().transpose() * p.T_beam_camera.linear()).angle());
  }
  EXPECT_GE(compared, poses.size() * 9 / 10) << "the re-tracked frames are the live ones";
  // `kerf track` is not kerfd's pipeline: on these identical (lossless)
  // frames its poses differ from kerfd's by a steady ~0.09 mm (seen at
  // 9051115); kerfd re-tracking the bag (below) must match exactly.
  EXPECT_LT(max_dt, 2e-4) << "m: kerf track on the recording vs live kerfd";
  EXPECT_LT(max_dr, 2e-4) << "rad: kerf track on the recording vs live kerfd";
  RecordProperty("retrack_max_dt_m", std::to_string(max_dt));
  std::printf("kerf track on the recording vs live: max %.3g m, %.3g rad over %zu frames\n", max_dt,
              max_dr, compared);

  // kerf eval poses reads the recording directly (against the re-tracked TUM: ~0).
  testing::ChildProcess eval;
  const std::string eval_json = (dir / "eval.json").string();
  ASSERT_TRUE(
      eval.Start({Bin("tools/kerf/kerf"), "eval", "poses", "--est", "bag:" + live + ":drill",
                  "--gt", retrack, "--json", eval_json, "--no-plots"},
                 {}, (dir / "eval.log").string()));
  ASSERT_EQ(eval.Wait(120.0), std::optional<int>(0)) << "see " << (dir / "eval.log");
  nlohmann::json ej;
  std::ifstream(eval_json) >> ej;
  // The recording's OK poses, each matched to a re-tracked one.
  EXPECT_EQ(ej["sequence"]["position_error_mm"]["count"].get<size_t>(), poses.size());
  EXPECT_LT(ej["sequence"]["position_error_mm"]["mean"].get<double>(), 0.2);

  // Replay with images into a client recording: every frame comes back unchanged.
  const std::string again = (dir / "again").string();
  testing::ChildProcess client_rec;
  ASSERT_TRUE(client_rec.Start({Bin("tools/kerf/kerf"), "record", "-o", again, "--domain", "75",
                                "--images", "drill", "--duration", "40"},
                               {LoopbackUri()}, (dir / "record-again.log").string()));
  testing::ChildProcess play;
  ASSERT_TRUE(play.Start(
      {Bin("tools/kerf/kerf"), "replay", live, "--domain", "75", "--rate", "2", "--wait", "10"},
      {LoopbackUri()}, (dir / "replay.log").string()));
  EXPECT_EQ(play.Wait(120.0), std::optional<int>(0));
  client_rec.Signal(SIGINT);
  EXPECT_EQ(client_rec.Wait(30.0), std::optional<int>(0));
  const std::vector<Image> replayed = Images(again);
  ASSERT_EQ(replayed.size(), images.size());
  // The same message; DDS may add alignment padding at the end, which the
  // encapsulation's option bits count (00 01 00 0n): compare without it.
  auto body = [](const std::vector<uint8_t>& cdr) {
    return std::vector<uint8_t>(cdr.begin() + 4, cdr.end() - (cdr[3] & 3));
  };
  for (size_t i = 0; i < images.size(); ++i)
    EXPECT_EQ(body(replayed[i].cdr), body(images[i].cdr)) << "frame " << i;

  // A kerfd tool whose source is the recording tracks it again.
  RunKerfd(Config(76, "bag:" + live + ":drill", rec.string(), "second", "second"),
           (rec / "second").string(), 5, (dir / "kerfd-second.log").string());
  std::vector<BagPose> second;
  ASSERT_TRUE(ReadBagPoses((rec / "second").string() + ":drill", &second).ok());
  ASSERT_GE(second.size(), 5u);
  std::map<int64_t, const BagPose*> live_by_stamp;
  for (const BagPose& p : poses) live_by_stamp[std::llround(p.exposure_time * 1e6)] = &p;
  size_t same_frames = 0;
  double max_second = 0;
  for (const BagPose& p : second) {
    const auto it = live_by_stamp.find(std::llround(p.exposure_time * 1e6));
    if (it == live_by_stamp.end()) continue;
    ++same_frames;
    max_second =
        std::max(max_second,
                 (it->second->T_beam_camera.translation() - p.T_beam_camera.translation()).norm());
  }
  std::printf("kerfd on the recording vs live: max %.3g m over %zu frames\n", max_second,
              same_frames);
  EXPECT_LT(max_second, 1e-9) << "m: kerfd re-tracking its own recording";
  EXPECT_GT(same_frames, second.size() / 2) << "frames keep their recorded exposure times";
}

// kerfd recording into a 3 MB tmpfs (its own mount namespace: nothing leaks
// into the machine's mounts): the disk fills after a few PNG frames; the
// error shows on kerf/recording and the tool keeps publishing OK poses.
TEST(RecordKerfdTest, FullDiskIsReportedAndTrackingGoesOn) {
  constexpr int kDomain = 77;
  const fs::path dir = testing::TempDir();
  const fs::path small = dir / "small";
  fs::create_directories(small);
  const std::string config =
      Config(kDomain, (Workshop() / "drill/frames").string(), small.string(), "full", "full");
  testing::ChildProcess probe;
  ASSERT_TRUE(probe.Start({"/usr/bin/unshare", "-m", "true"}));
  if (probe.Wait(10.0) != std::optional<int>(0))
    GTEST_SKIP() << "no mount namespaces here (needs CAP_SYS_ADMIN)";
  testing::ChildProcess kerfd;
  const std::string cmd = "mount -t tmpfs -o size=3m tmpfs '" + small.string() + "' && exec '" +
                          Bin("server/service/kerfd/kerfd") + "' --config '" + config + "'";
  ASSERT_TRUE(kerfd.Start({"/usr/bin/unshare", "-m", "/bin/sh", "-c", cmd}, {LoopbackUri()},
                          (dir / "kerfd.log").string()));

  const dds_entity_t p = dds_create_participant(kDomain, nullptr, nullptr);
  ASSERT_GT(p, 0);
  wire::Entity participant(p);
  std::string error;
  const dds_entity_t rec_reader =
      wire::CreateReader(p, &kerf_RecordingStatus_desc, wire::kRecordingTopic,
                         wire::BeamInfoQos(wire::Endpoint::kReader), &error);
  const dds_entity_t pose_reader =
      wire::CreateReader(p, &kerf_ToolPose_desc, wire::kToolPoseTopic,
                         wire::ToolPoseQos(wire::Endpoint::kReader), &error);
  ASSERT_GT(rec_reader, 0) << error;
  ASSERT_GT(pose_reader, 0) << error;
  std::string last_error;
  uint64_t failures = 0, written = 0;
  uint64_t max_ok_seq = 0;
  auto take = [&] {
    void* samples[8] = {};
    dds_sample_info_t infos[8];
    dds_return_t n = dds_take(rec_reader, samples, infos, 8, 8);
    for (int i = 0; i < n; ++i) {
      if (!infos[i].valid_data) continue;
      const auto* s = static_cast<const kerf_RecordingStatus*>(samples[i]);
      last_error = s->error ? s->error : "";
      failures = s->write_failures;
      written = s->messages_written;
    }
    if (n > 0) dds_return_loan(rec_reader, samples, n);
    n = dds_take(pose_reader, samples, infos, 8, 8);
    for (int i = 0; i < n; ++i) {
      const auto* s = static_cast<const kerf_ToolPose*>(samples[i]);
      if (infos[i].valid_data && s->state == 1)
        max_ok_seq = std::max<uint64_t>(max_ok_seq, s->frame_seq);
    }
    if (n > 0) dds_return_loan(pose_reader, samples, n);
  };
  ASSERT_TRUE(testing::WaitUntil(
      [&] {
        take();
        return failures > 0 && last_error.find("full") != std::string::npos;
      },
      90.0))
      << "kerf/recording: error '" << last_error << "', " << failures << " lost, " << written
      << " written; see " << (dir / "kerfd.log");
  const uint64_t seq_at_error = max_ok_seq;
  EXPECT_TRUE(testing::WaitUntil(
      [&] {
        take();
        return max_ok_seq >= seq_at_error + 6;  // 6 fps: a second of tracking after the error
      },
      30.0))
      << "tracking stopped with the disk full: last OK frame " << max_ok_seq;
  kerfd.Signal(SIGTERM);
  EXPECT_EQ(kerfd.Wait(30.0), std::optional<int>(0)) << "see " << (dir / "kerfd.log");
}

}  // namespace
}  // namespace kerf::record
