// kerf record / kerf replay / kerf bag info as processes against a real
// kerfd (pose-only orbit tool tracking a PLY beam, DDS on loopback):
// record a live session, replay it on another domain while a second
// `kerf record` listens, and check every message comes back equal and in
// order; SIGKILL a `kerf record` and read what it left.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include "kerf.h"
#include "ros2/geometry_msgs.h"
#include "ros2/tf2_msgs.h"
#include "server/record/bag_reader.h"
#include "server/record/bag_topics.h"
#include "server/record/cdr.h"
#include "tests/service/process_util.h"
#include "tests/service/service_test_util.h"
#include "tests/support/test_env.h"

namespace kerf::record {
namespace {

namespace fs = std::filesystem;

std::string Kerf() { return (testing::BinaryDir() / "tools/kerf/kerf").string(); }
std::string Kerfd() { return (testing::BinaryDir() / "server/service/kerfd/kerfd").string(); }
std::string LoopbackUri() {
  return "CYCLONEDDS_URI=file://" +
         (testing::SourceDir() / "deploy/cyclonedds-loopback.xml").string();
}

// A 1 m box beam owning tag 1, served from a PLY folder.
std::string WriteKerfdConfig(int domain, double run_s) {
  const fs::path dir = testing::TempDir();
  fs::create_directories(dir / "store");
  std::ofstream(dir / "store/beam1.ply")
      << "ply\nformat ascii 1.0\nelement vertex 8\nproperty float x\nproperty float y\n"
         "property float z\nelement face 12\nproperty list uchar int vertex_indices\nend_header\n"
         "0 0 0\n1 0 0\n1 0.1 0\n0 0.1 0\n0 0 0.1\n1 0 0.1\n1 0.1 0.1\n0 0.1 0.1\n"
         "3 0 2 1\n3 0 3 2\n3 4 5 6\n3 4 6 7\n3 0 1 5\n3 0 5 4\n"
         "3 3 7 6\n3 3 6 2\n3 0 4 7\n3 0 7 3\n3 1 2 6\n3 1 6 5\n";
  std::ofstream(dir / "store/beam1.ids") << "1\n";
  const std::string path = (dir / "kerfd.yaml").string();
  std::ofstream(path) << "server_id: kerfd-rec\nstatus_period_s: 0.25\nstore: "
                      << (dir / "store").string() << "\ndds: {domain: " << domain << ", config: '"
                      << (testing::SourceDir() / "deploy/cyclonedds-loopback.xml").string()
                      << "'}\ntools:\n  - {tool_id: drill, source: 'orbit:0.4', fps: 40, beam: "
                         "beam1, markers: [1]}\n";
  (void)run_s;
  return path;
}

struct Message {
  std::string topic;
  int64_t t_ns;
  std::vector<uint8_t> data;
};

std::vector<Message> ReadAll(const std::string& bag, std::vector<BagTopicSummary>* topics) {
  std::vector<Message> out;
  std::unique_ptr<BagReader> r;
  const Status s = BagReader::Open(bag, &r);
  EXPECT_TRUE(s.ok()) << s.message();
  if (!s.ok()) return out;
  *topics = r->topics();
  BagMessage m;
  bool end = false;
  while (r->Next(&m, &end).ok() && !end)
    out.push_back({r->topics()[m.topic].info.name, m.timestamp_ns, m.data});
  return out;
}

std::vector<const Message*> OnTopic(const std::vector<Message>& all, const std::string& topic) {
  std::vector<const Message*> out;
  for (const Message& m : all)
    if (m.topic == topic) out.push_back(&m);
  return out;
}

TEST(RecordProcessTest, RecordReplayRecordGivesTheSameMessagesInOrder) {
  constexpr int kLive = 71, kReplay = 72;
  const fs::path dir = testing::TempDir();
  testing::ChildProcess kerfd;
  ASSERT_TRUE(kerfd.Start({Kerfd(), "--config", WriteKerfdConfig(kLive, 0)}, {LoopbackUri()},
                          (dir / "kerfd.log").string()));
  const std::string live = (dir / "live").string();
  testing::ChildProcess rec;
  ASSERT_TRUE(rec.Start(
      {Kerf(), "record", "-o", live, "--domain", std::to_string(kLive), "--duration", "4"},
      {LoopbackUri()}, (dir / "record-live.log").string()));
  EXPECT_EQ(rec.Wait(60.0), std::optional<int>(0));
  kerfd.Signal(SIGTERM);
  EXPECT_EQ(kerfd.Wait(20.0), std::optional<int>(0));

  std::vector<BagTopicSummary> live_topics;
  const std::vector<Message> a = ReadAll(live, &live_topics);
  std::map<std::string, std::string> types;
  for (const BagTopicSummary& t : live_topics) types[t.info.name] = t.info.type;
  EXPECT_EQ(types["/kerf/tool_pose"], "kerf/msg/ToolPose");
  EXPECT_EQ(types["/kerf/beam_mesh"], "kerf/msg/BeamMesh");
  EXPECT_EQ(types["/kerf/beam_info"], "kerf/msg/BeamInfo");
  EXPECT_EQ(types["/kerf/status"], "kerf/msg/ServerStatus");
  EXPECT_EQ(types["/tf"], "tf2_msgs/msg/TFMessage");
  EXPECT_EQ(types["/kerf/drill/pose"], "geometry_msgs/msg/PoseStamped");
  const auto poses = OnTopic(a, "/kerf/tool_pose");
  ASSERT_GT(poses.size(), 60u) << "40 Hz for ~4 s";
  ASSERT_EQ(OnTopic(a, "/kerf/beam_mesh").size(), 1u);

  // Contents: poses in frame order; each OK pose's tf and PoseStamped say the same.
  CdrSample pose(&kerf_ToolPose_desc);
  uint64_t last_seq = 0;
  bool first = true;
  std::map<std::pair<int64_t, uint32_t>, std::array<double, 3>> ok_positions;  // by exposure
  for (const Message* m : poses) {
    ASSERT_TRUE(pose.Decode(m->data).ok());
    const auto* p = pose.as<kerf_ToolPose>();
    EXPECT_STREQ(p->tool_id, "drill");
    if (!first) {
      EXPECT_GT(p->frame_seq, last_seq);
    }
    first = false;
    last_seq = p->frame_seq;
    if (p->state == 1) {
      EXPECT_STREQ(p->beam_id, "beam1");
      EXPECT_NEAR(std::hypot(std::hypot(p->orientation[0], p->orientation[1]),
                             std::hypot(p->orientation[2], p->orientation[3])),
                  1.0, 1e-9);
      ok_positions[{p->exposure_time.sec, p->exposure_time.nanosec}] = {
          p->position[0], p->position[1], p->position[2]};
    }
  }
  ASSERT_GT(ok_positions.size(), 30u);
  CdrSample ps(&geometry_msgs_msg_dds__PoseStamped__desc);
  size_t matched = 0;
  for (const Message* m : OnTopic(a, "/kerf/drill/pose")) {
    ASSERT_TRUE(ps.Decode(m->data).ok());
    const auto* p = ps.as<geometry_msgs_msg_dds__PoseStamped_>();
    EXPECT_STREQ(p->header.frame_id, "kerf_beam_beam1");
    // ROS stamps are int32 seconds: match on (sec, nanosec) of the exposure.
    const auto it = ok_positions.find({p->header.stamp.sec, p->header.stamp.nanosec});
    if (it == ok_positions.end()) continue;
    ++matched;
    EXPECT_DOUBLE_EQ(p->pose.position.x, it->second[0]);
    EXPECT_DOUBLE_EQ(p->pose.position.z, it->second[2]);
  }
  EXPECT_GT(matched, ok_positions.size() * 8 / 10) << "PoseStamped of the OK poses";

  // kerf bag info --json says the same counts.
  testing::ChildProcess info;
  const std::string info_path = (dir / "info.json").string();
  ASSERT_TRUE(info.Start({Kerf(), "bag", "info", live, "--json"}, {}, info_path));
  ASSERT_EQ(info.Wait(30.0), std::optional<int>(0));
  nlohmann::json j;
  std::ifstream(info_path) >> j;
  EXPECT_EQ(j["message_count"].get<size_t>(), a.size());
  for (const auto& t : j["topics"])
    if (t["name"] == "/kerf/tool_pose") {
      EXPECT_EQ(t["count"].get<size_t>(), poses.size());
      EXPECT_NEAR(t["rate_hz"].get<double>(), 40.0, 12.0);
    }

  // Replay on another domain into a second recording.
  const std::string again = (dir / "again").string();
  testing::ChildProcess rec2;
  ASSERT_TRUE(rec2.Start(
      {Kerf(), "record", "-o", again, "--domain", std::to_string(kReplay), "--duration", "12"},
      {LoopbackUri()}, (dir / "record-again.log").string()));
  testing::ChildProcess play;
  ASSERT_TRUE(
      play.Start({Kerf(), "replay", live, "--domain", std::to_string(kReplay), "--wait", "10"},
                 {LoopbackUri()}, (dir / "replay.log").string()));
  EXPECT_EQ(play.Wait(60.0), std::optional<int>(0));
  rec2.Signal(SIGINT);
  EXPECT_EQ(rec2.Wait(30.0), std::optional<int>(0));
  std::vector<BagTopicSummary> again_topics;
  const std::vector<Message> b = ReadAll(again, &again_topics);
  for (const char* topic : {"/kerf/tool_pose", "/kerf/beam_mesh", "/kerf/beam_info", "/tf",
                            "/kerf/drill/pose", "/kerf/status"}) {
    const auto x = OnTopic(a, topic), y = OnTopic(b, topic);
    ASSERT_EQ(x.size(), y.size()) << topic;
    std::vector<double> gap_errors;
    for (size_t i = 0; i < x.size(); ++i) {
      EXPECT_EQ(x[i]->data, y[i]->data) << topic << " message " << i;
      if (i > 0)
        gap_errors.push_back(
            std::abs((x[i]->t_ns - x[i - 1]->t_ns) - (y[i]->t_ns - y[i - 1]->t_ns)) * 1e-9);
    }
    // The timing is kept. On a loaded machine single gaps can stretch (a
    // 150 ms stall was seen at load 15); the typical gap and the span cannot.
    if (x.size() > 10) {
      std::nth_element(gap_errors.begin(), gap_errors.begin() + gap_errors.size() / 2,
                       gap_errors.end());
      EXPECT_LT(gap_errors[gap_errors.size() / 2], 0.01) << topic << ": median gap error, s";
      const double span_x = (x.back()->t_ns - x.front()->t_ns) * 1e-9,
                   span_y = (y.back()->t_ns - y.front()->t_ns) * 1e-9;
      EXPECT_NEAR(span_y, span_x, 0.05 * span_x + 0.3) << topic << ": time span, s";
    }
  }
  // The independent reader decodes both.
  for (const std::string& bag : {live, again}) {
    const std::string cmd =
        std::string("/usr/bin/python3 ") + KERF_READ_BAG_PY + " " + bag + " > /dev/null";
    EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
  }
}

TEST(RecordProcessTest, SigkilledKerfRecordLeavesAReadableBag) {
  constexpr int kDomain = 73;
  const fs::path dir = testing::TempDir();
  testing::ChildProcess kerfd;
  ASSERT_TRUE(kerfd.Start({Kerfd(), "--config", WriteKerfdConfig(kDomain, 0)}, {LoopbackUri()},
                          (dir / "kerfd.log").string()));
  const std::string bag = (dir / "killed").string();
  testing::ChildProcess rec;
  ASSERT_TRUE(rec.Start({Kerf(), "record", "-o", bag, "--domain", std::to_string(kDomain)},
                        {LoopbackUri()}, (dir / "record.log").string()));
  std::unique_ptr<BagReader> r;
  // Wait for poses to be committed, then kill.
  ASSERT_TRUE(testing::WaitUntil(
      [&] {
        std::unique_ptr<BagReader> probe;
        return BagReader::Open(bag, &probe).ok() && probe->message_count() > 40;
      },
      30.0));
  rec.Signal(SIGKILL);
  rec.Wait(10.0);
  kerfd.Signal(SIGTERM);
  kerfd.Wait(20.0);
  ASSERT_TRUE(BagReader::Open(bag, &r).ok());
  EXPECT_GT(r->message_count(), 40u);
  BagMessage m;
  bool end = false;
  size_t n = 0;
  while (r->Next(&m, &end).ok() && !end) {
    const BagTopicInfo& t = r->topics()[m.topic].info;
    CdrSample s(DescriptorOf(t.type));
    EXPECT_TRUE(s.Decode(m.data).ok()) << t.name << " message " << n;
    ++n;
  }
  EXPECT_EQ(n, r->message_count());
}

}  // namespace
}  // namespace kerf::record
