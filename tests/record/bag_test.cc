// The bag writer and reader, CDR through Cyclone's serializer, and an
// independent reader (tests/record/read_bag.py: Python's sqlite3 and a CDR
// decoder of its own) that must see the same topics, types, timestamps and
// contents. Faults: a writer killed mid-recording leaves a readable bag; a
// full disk (a 1 MB tmpfs) is reported while Push() goes on.
#include <gtest/gtest.h>
#include <sched.h>
#include <signal.h>
#include <sys/mount.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "kerf.h"
#include "ros2/geometry_msgs.h"
#include "ros2/sensor_msgs.h"
#include "ros2/tf2_msgs.h"
#include "server/record/bag_reader.h"
#include "server/record/bag_topics.h"
#include "server/record/bag_writer.h"
#include "server/record/cdr.h"
#include "server/record/recorder.h"
#include "server/service/kerfd_config.h"
#include "tests/support/test_env.h"

namespace kerf::record {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

char* Str(const std::string& s) { return const_cast<char*>(s.c_str()); }

// A ToolPose with every field distinct and derived from `i`.
struct PoseFixture {
  std::string tool = "drill", beam = "beam-7";
  kerf_ToolPose s{};
  explicit PoseFixture(uint64_t i) {
    s.tool_id = Str(tool);
    s.beam_id = Str(beam);
    s.map_version = 3;
    s.frame_seq = i;
    s.exposure_time = {1700000000 + static_cast<int64_t>(i), static_cast<uint32_t>(1000 * i + 7)};
    s.publish_time = {1700000000 + static_cast<int64_t>(i), static_cast<uint32_t>(1000 * i + 9)};
    for (int k = 0; k < 3; ++k) s.position[k] = 0.1 * k + 1e-3 * i;
    s.orientation[0] = 0.0;
    s.orientation[1] = 0.0;
    s.orientation[2] = std::sin(0.01 * i);
    s.orientation[3] = std::cos(0.01 * i);
    for (int k = 0; k < 36; ++k) s.covariance[k] = k == 0 ? 1e-8 : 1e-9 * k;
    s.markers_used = 5;
    s.reprojection_rms_px = 0.25f;
    s.state = 1;
  }
  json Json() const {
    json j;
    j["tool_id"] = tool;
    j["beam_id"] = beam;
    j["map_version"] = s.map_version;
    j["frame_seq"] = s.frame_seq;
    j["exposure_time"] = {{"sec", s.exposure_time.sec}, {"nanosec", s.exposure_time.nanosec}};
    j["publish_time"] = {{"sec", s.publish_time.sec}, {"nanosec", s.publish_time.nanosec}};
    j["position"] = std::vector<double>(s.position, s.position + 3);
    j["orientation"] = std::vector<double>(s.orientation, s.orientation + 4);
    j["covariance"] = std::vector<double>(s.covariance, s.covariance + 36);
    j["markers_used"] = s.markers_used;
    j["reprojection_rms_px"] = static_cast<double>(s.reprojection_rms_px);
    j["state"] = s.state;
    return j;
  }
};

Bytes Serialize(const dds_topic_descriptor_t* type, const void* sample) {
  Bytes b;
  const Status s = CdrSerialize(type, sample, &b);
  EXPECT_TRUE(s.ok()) << s.message();
  return b;
}

std::shared_ptr<const BagTopicInfo> Topic(const std::string& dds_topic, const char* type) {
  auto t = std::make_shared<BagTopicInfo>();
  t->name = BagTopicName(dds_topic);
  t->type = type;
  t->offered_qos_profiles = OfferedQosOfTopic(dds_topic);
  return t;
}

TEST(CdrTest, ToolPoseRoundTripAndHeader) {
  PoseFixture p(42);
  const Bytes b = Serialize(&kerf_ToolPose_desc, &p.s);
  ASSERT_GE(b.size(), 4u);
  EXPECT_EQ(b[0], 0x00);
  EXPECT_EQ(b[1], 0x01);  // CDR little-endian
  CdrSample decoded(&kerf_ToolPose_desc);
  ASSERT_TRUE(decoded.Decode(b).ok());
  const kerf_ToolPose* d = decoded.as<kerf_ToolPose>();
  EXPECT_STREQ(d->tool_id, "drill");
  EXPECT_STREQ(d->beam_id, "beam-7");
  EXPECT_EQ(d->frame_seq, 42u);
  EXPECT_EQ(d->exposure_time.nanosec, 42007u);
  EXPECT_EQ(std::memcmp(d->covariance, p.s.covariance, sizeof(d->covariance)), 0);
  EXPECT_EQ(d->reprojection_rms_px, 0.25f);
  // Decoding again into the same sample frees the previous strings (ASan).
  ASSERT_TRUE(decoded.Decode(b).ok());
}

TEST(CdrTest, EveryTruncationAndGarbageIsAnErrorNeverACrash) {
  std::string beam = "b";
  std::vector<float> vertices(30, 0.5f);
  std::vector<uint32_t> triangles = {0, 1, 2, 2, 3, 4};
  kerf_BeamMesh m{};
  m.beam_id = Str(beam);
  m.map_version = 2;
  m.vertices = {static_cast<uint32_t>(vertices.size()), static_cast<uint32_t>(vertices.size()),
                vertices.data(), false};
  m.triangles = {static_cast<uint32_t>(triangles.size()), static_cast<uint32_t>(triangles.size()),
                 triangles.data(), false};
  const Bytes b = Serialize(&kerf_BeamMesh_desc, &m);
  CdrSample d(&kerf_BeamMesh_desc);
  for (size_t n = 0; n < b.size(); ++n)
    EXPECT_FALSE(d.Decode(b.data(), n).ok())
        << "a prefix of " << n << " of " << b.size() << " bytes decoded";
  ASSERT_TRUE(d.Decode(b).ok());
  EXPECT_EQ(d.as<kerf_BeamMesh>()->vertices._length, 30u);
  // A huge sequence length must be refused, not allocated.
  Bytes huge = b;
  huge[4 + 8 + 4] = 0xff;  // "b\0" string (4 + 2 -> 8 aligned), map_version, vertices length
  huge[4 + 8 + 4 + 3] = 0x7f;
  EXPECT_FALSE(d.Decode(huge).ok());
  Bytes bad_header = b;
  bad_header[0] = 0x07;
  EXPECT_FALSE(d.Decode(bad_header).ok());
}

TEST(BagTest, WritesRotatesAndReadsBackInOrder) {
  const fs::path bag = testing::TempDir() / "session";
  BagWriterOptions options;
  options.max_file_bytes = 20000;  // ~50 poses per file
  std::unique_ptr<BagWriter> w;
  ASSERT_TRUE(BagWriter::Create(bag.string(), options, &w).ok());
  int pose_topic = -1, tf_topic = -1;
  ASSERT_TRUE(w->AddTopic(*Topic("kerf/tool_pose", kToolPoseType), &pose_topic).ok());
  ASSERT_TRUE(w->AddTopic(*Topic("rt/tf", kTfType), &tf_topic).ok());
  BagTopicInfo clash = *Topic("rt/tf", kPoseStampedType);
  int ignored;
  EXPECT_FALSE(w->AddTopic(clash, &ignored).ok());  // same name, other type
  constexpr int kPoses = 300;
  std::vector<Bytes> written;
  for (int i = 0; i < kPoses; ++i) {
    PoseFixture p(i);
    written.push_back(Serialize(&kerf_ToolPose_desc, &p.s));
    ASSERT_TRUE(w->Write(pose_topic, 1'000'000'000LL * 1700000000 + i * 1'000'000,
                         written.back().data(), written.back().size())
                    .ok());
  }
  ASSERT_TRUE(w->Close().ok());
  EXPECT_FALSE(fs::exists(bag / "session_0.db3-wal"));  // checkpointed at close

  std::unique_ptr<BagReader> r;
  ASSERT_TRUE(BagReader::Open(bag.string(), &r).ok());
  EXPECT_GT(r->files().size(), 3u) << "rotation by size";
  EXPECT_EQ(r->metadata().files.size(), r->files().size());
  EXPECT_EQ(r->metadata().message_count, static_cast<uint64_t>(kPoses));
  ASSERT_EQ(r->message_count(), static_cast<uint64_t>(kPoses));
  const int t = r->FindTopic("/kerf/tool_pose");
  ASSERT_GE(t, 0);
  EXPECT_EQ(r->topics()[t].info.type, kToolPoseType);
  EXPECT_EQ(r->topics()[t].message_count, static_cast<uint64_t>(kPoses));
  for (int pass = 0; pass < 2; ++pass) {
    BagMessage m;
    bool end = false;
    int i = 0;
    while (r->Next(&m, &end).ok() && !end) {
      ASSERT_LT(i, kPoses);
      EXPECT_EQ(m.data, written[i]) << "message " << i;
      EXPECT_EQ(m.timestamp_ns, 1'000'000'000LL * 1700000000 + i * 1'000'000);
      ++i;
    }
    EXPECT_EQ(i, kPoses);
    ASSERT_TRUE(r->Rewind().ok());
  }
  // Not a bag: named errors.
  std::unique_ptr<BagReader> none;
  const Status s = BagReader::Open((testing::TempDir() / "nothing").string(), &none);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("nothing"), std::string::npos) << s.message();
  fs::create_directories(testing::TempDir() / "empty");
  EXPECT_FALSE(BagReader::Open((testing::TempDir() / "empty").string(), &none).ok());
  EXPECT_FALSE(BagWriter::Create(bag.string(), options, &w).ok()) << "an existing bag is kept";
}

// Every type Kerf records, with known contents, through the Recorder; the
// Python reader must decode the same values.
TEST(BagInteropTest, IndependentPythonReaderSeesTheSameMessages) {
  const fs::path bag = testing::TempDir() / "interop";
  RecorderOptions options;
  options.folder = bag.string();
  std::unique_ptr<Recorder> rec;
  ASSERT_TRUE(Recorder::Start(options, &rec).ok());
  json expect;
  expect["messages"] = json::array();
  expect["topics"] = json::object();
  int64_t t_ns = 1'700'000'000'000'000'000LL;
  auto push = [&](const std::string& dds_topic, const char* type,
                  const dds_topic_descriptor_t* desc, const void* sample, json value) {
    RecordMessage m;
    m.topic = Topic(dds_topic, type);
    m.timestamp_ns = t_ns;
    m.data = Serialize(desc, sample);
    ASSERT_TRUE(rec->Push(std::move(m)));
    expect["messages"].push_back({{"topic", BagTopicName(dds_topic)},
                                  {"type", type},
                                  {"timestamp", t_ns},
                                  {"value", value}});
    expect["topics"][BagTopicName(dds_topic)] = type;
    t_ns += 33'333'333;
  };

  std::string frame = "kerf_beam_beam_7", child = "kerf_tool_drill", fmt = "jpeg";
  for (int i = 0; i < 5; ++i) {
    PoseFixture p(i);
    push("kerf/tool_pose", kToolPoseType, &kerf_ToolPose_desc, &p.s, p.Json());
    geometry_msgs_msg_dds__TransformStamped_ ts{};
    ts.header.stamp = {1700000000 + i, 500u};
    ts.header.frame_id = Str(frame);
    ts.child_frame_id = Str(child);
    ts.transform.translation = {p.s.position[0], p.s.position[1], p.s.position[2]};
    ts.transform.rotation = {0, 0, p.s.orientation[2], p.s.orientation[3]};
    tf2_msgs_msg_dds__TFMessage_ tf{};
    tf.transforms = {1, 1, &ts, false};
    json header = {{"stamp", {{"sec", 1700000000 + i}, {"nanosec", 500}}}, {"frame_id", frame}};
    push("rt/tf", kTfType, &tf2_msgs_msg_dds__TFMessage__desc, &tf,
         {{"transforms",
           {{{"header", header},
             {"child_frame_id", child},
             {"translation", std::vector<double>(p.s.position, p.s.position + 3)},
             {"rotation", {0.0, 0.0, p.s.orientation[2], p.s.orientation[3]}}}}}});
    geometry_msgs_msg_dds__PoseStamped_ ps{};
    ps.header = ts.header;
    ps.pose.position = {p.s.position[0], p.s.position[1], p.s.position[2]};
    ps.pose.orientation = ts.transform.rotation;
    push("rt/kerf/drill/pose", kPoseStampedType, &geometry_msgs_msg_dds__PoseStamped__desc, &ps,
         {{"header", header},
          {"position", std::vector<double>(p.s.position, p.s.position + 3)},
          {"orientation", {0.0, 0.0, p.s.orientation[2], p.s.orientation[3]}}});
    std::vector<uint8_t> jpeg = {0xff, 0xd8, 0xff, 0xe0, static_cast<uint8_t>(i), 1, 2};
    sensor_msgs_msg_dds__CompressedImage_ img{};
    img.header = ts.header;
    img.format = Str(fmt);
    img.data = {static_cast<uint32_t>(jpeg.size()), static_cast<uint32_t>(jpeg.size()), jpeg.data(),
                false};
    push("rt/kerf/drill/image/compressed", kCompressedImageType,
         &sensor_msgs_msg_dds__CompressedImage__desc, &img,
         {{"header", header}, {"format", fmt}, {"data_len", 7}, {"data_head", "ffd8ffe0"}});
  }
  std::string beam = "beam-7", model = "plumb_bob";
  std::vector<float> vertices = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  std::vector<uint32_t> triangles = {0, 1, 2};
  kerf_BeamMesh mesh{};
  mesh.beam_id = Str(beam);
  mesh.map_version = 3;
  mesh.vertices = {9, 9, vertices.data(), false};
  mesh.triangles = {3, 3, triangles.data(), false};
  push("kerf/beam_mesh", kBeamMeshType, &kerf_BeamMesh_desc, &mesh,
       {{"beam_id", beam},
        {"map_version", 3},
        {"vertices", std::vector<double>(vertices.begin(), vertices.end())},
        {"triangles", triangles}});
  std::vector<double> dist = {0.1, -0.2, 0.001, 0.002, 0.0};
  sensor_msgs_msg_dds__CameraInfo_ ci{};
  ci.header.stamp = {1700000000, 1u};
  ci.header.frame_id = Str(child);
  ci.height = 720;
  ci.width = 1280;
  ci.distortion_model = Str(model);
  ci.d = {5, 5, dist.data(), false};
  const double k[9] = {900, 0, 640, 0, 901, 360, 0, 0, 1};
  std::memcpy(ci.k, k, sizeof(k));
  std::vector<double> r(9, 0.0), pm(12, 0.0);
  ci.r[0] = ci.r[4] = ci.r[8] = r[0] = r[4] = r[8] = 1.0;
  ci.p[0] = pm[0] = 900;
  push("rt/kerf/drill/camera_info", kCameraInfoType, &sensor_msgs_msg_dds__CameraInfo__desc, &ci,
       {{"header", {{"stamp", {{"sec", 1700000000}, {"nanosec", 1}}}, {"frame_id", child}}},
        {"height", 720},
        {"width", 1280},
        {"distortion_model", model},
        {"d", dist},
        {"k", std::vector<double>(k, k + 9)},
        {"r", r},
        {"p", pm},
        {"binning_x", 0},
        {"binning_y", 0},
        {"roi",
         {{"x_offset", 0}, {"y_offset", 0}, {"height", 0}, {"width", 0}, {"do_rectify", false}}}});
  ASSERT_TRUE(rec->Stop().ok());
  EXPECT_EQ(rec->Stats().written, expect["messages"].size());
  const fs::path expect_path = testing::TempDir() / "expect.json";
  std::ofstream(expect_path) << expect.dump();
  const std::string cmd = std::string("/usr/bin/python3 ") + KERF_READ_BAG_PY + " " + bag.string() +
                          " " + expect_path.string();
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
}

// A recording process killed with SIGKILL mid-write: the bag reads up to its
// last committed batch, every message whole, in order, with no gap.
TEST(BagFaultTest, SigkillDuringRecordingLeavesAReadableBag) {
  const fs::path bag = testing::TempDir() / "killed";
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    RecorderOptions options;
    options.folder = bag.string();
    options.writer.commit_period_s = 0.05;
    options.writer.max_file_bytes = 200000;
    std::unique_ptr<Recorder> rec;
    if (!Recorder::Start(options, &rec).ok()) _exit(3);
    auto topic = Topic("kerf/tool_pose", kToolPoseType);
    for (uint64_t i = 0;; ++i) {
      PoseFixture p(i);
      RecordMessage m;
      m.topic = topic;
      m.timestamp_ns = 1'700'000'000'000'000'000LL + static_cast<int64_t>(i) * 1000;
      (void)CdrSerialize(&kerf_ToolPose_desc, &p.s, &m.data);
      while (!rec->Push(m)) std::this_thread::sleep_for(std::chrono::microseconds(200));
      if (i % 50 == 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  }
  // Kill it once it has committed a few batches and rotated at least once.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (!fs::exists(bag / "killed_2.db3") && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  std::this_thread::sleep_for(std::chrono::milliseconds(150));
  kill(child, SIGKILL);
  int status = 0;
  waitpid(child, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status)) << "the recorder exited by itself: " << status;

  std::unique_ptr<BagReader> r;
  const Status s = BagReader::Open(bag.string(), &r);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_GE(r->files().size(), 3u);
  ASSERT_GT(r->message_count(), 500u);
  BagMessage m;
  bool end = false;
  uint64_t expected_seq = 0;
  CdrSample pose(&kerf_ToolPose_desc);
  while (r->Next(&m, &end).ok() && !end) {
    ASSERT_TRUE(pose.Decode(m.data).ok()) << "message " << expected_seq;
    ASSERT_EQ(pose.as<kerf_ToolPose>()->frame_seq, expected_seq) << "a gap or a reorder";
    ++expected_seq;
  }
  EXPECT_EQ(expected_seq, r->message_count());
  // The independent reader too (no expectations: decodes all, checks order).
  const std::string cmd =
      std::string("/usr/bin/python3 ") + KERF_READ_BAG_PY + " " + bag.string() + " > /dev/null";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
}

// A full disk: a 1 MB tmpfs in a private mount namespace (a child process,
// so nothing leaks into the machine's mounts). Push() never blocks or fails
// loudly; Stats() reports the error and the lost messages; what was committed
// before the disk filled reads back.
TEST(BagFaultTest, FullDiskIsReportedAndPushGoesOn) {
  const fs::path dir = testing::TempDir() / "tmpfs";
  fs::create_directories(dir);
  const fs::path result = testing::TempDir() / "full.json";
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    if (unshare(CLONE_NEWNS) != 0 ||
        mount("none", "/", nullptr, MS_REC | MS_PRIVATE, nullptr) != 0 ||
        mount("tmpfs", dir.c_str(), "tmpfs", 0, "size=1m") != 0)
      _exit(77);
    RecorderOptions options;
    options.folder = (dir / "bag").string();
    options.writer.commit_period_s = 0.02;
    options.retry_period_s = 0.1;
    std::unique_ptr<Recorder> rec;
    if (!Recorder::Start(options, &rec).ok()) _exit(3);
    auto topic = Topic("rt/kerf/drill/image/compressed", kCompressedImageType);
    uint64_t pushed = 0;
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(3);
    double max_push_s = 0;
    while (std::chrono::steady_clock::now() < end) {
      RecordMessage m;
      m.topic = topic;
      m.timestamp_ns = 1'700'000'000'000'000'000LL + static_cast<int64_t>(pushed) * 1000000;
      m.data.assign(20000, static_cast<uint8_t>(pushed));
      m.data[0] = 0;
      m.data[1] = 1;
      const auto t0 = std::chrono::steady_clock::now();
      rec->Push(std::move(m));
      max_push_s = std::max(
          max_push_s, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
      ++pushed;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    const RecorderStats during = rec->Stats();
    const Status closed = rec->Stop();
    std::unique_ptr<BagReader> reader;
    const Status opened = BagReader::Open(options.folder, &reader);
    json j = {{"pushed", pushed},
              {"written", during.written},
              {"failures", during.write_failures},
              {"error", during.error},
              {"max_push_s", max_push_s},
              {"close", closed.message()},
              {"read_ok", opened.ok()},
              {"read_error", opened.message()},
              {"read_count", opened.ok() ? reader->message_count() : 0}};
    std::ofstream(result) << j.dump();
    _exit(0);
  }
  int status = 0;
  waitpid(child, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  if (WEXITSTATUS(status) == 77) GTEST_SKIP() << "cannot mount a tmpfs here (needs CAP_SYS_ADMIN)";
  ASSERT_EQ(WEXITSTATUS(status), 0);
  json j;
  std::ifstream(result) >> j;
  SCOPED_TRACE(j.dump());
  EXPECT_GT(j["pushed"].get<uint64_t>(), 500u);
  EXPECT_GT(j["written"].get<uint64_t>(), 10u) << "recorded until the disk was full";
  EXPECT_GT(j["failures"].get<uint64_t>(), 0u);
  const std::string error = j["error"];
  EXPECT_NE(error.find("full"), std::string::npos) << error;
  EXPECT_TRUE(j["read_ok"].get<bool>()) << j["read_error"];
  EXPECT_GT(j["read_count"].get<uint64_t>(), 10u);
}

TEST(RecordConfigTest, ParsesTheRecordSectionAndNamesBadKeys) {
  const std::string tools = "tools:\n  - {tool_id: drill, source: 'orbit:0.4'}\n";
  service::KerfdConfig c;
  Status s = service::ParseKerfdConfig(
      tools +
          "record: {path: rec, session: s1, images: [drill], image_format: png, max_file_mb: 50}\n",
      "k.yaml", "/base", &c);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_TRUE(c.record.enabled);
  EXPECT_EQ(c.record.path, "/base/rec");
  EXPECT_EQ(c.record.session, "s1");
  EXPECT_EQ(c.record.image_tools, std::vector<std::string>{"drill"});
  EXPECT_EQ(c.record.image_format, "png");
  EXPECT_EQ(c.record.max_file_mb, 50.0);
  service::KerfdConfig off;
  ASSERT_TRUE(service::ParseKerfdConfig(tools, "k.yaml", "", &off).ok());
  EXPECT_FALSE(off.record.enabled);
  service::KerfdConfig defaults;
  ASSERT_TRUE(service::ParseKerfdConfig(tools + "record:\n", "k.yaml", "/b", &defaults).ok());
  EXPECT_TRUE(defaults.record.enabled);
  EXPECT_EQ(defaults.record.path, "/b/recordings");
  EXPECT_TRUE(defaults.record.images);
  for (const auto& [yaml, key] : std::vector<std::pair<std::string, std::string>>{
           {"record: {image_format: gif}\n", "record.image_format"},
           {"record: {jpeg_quality: 0}\n", "record.jpeg_quality"},
           {"record: {queue_mb: 0}\n", "record.queue_mb"},
           {"record: {session: a/b}\n", "record.session"},
           {"record: {colour: red}\n", "record.colour"},
           {"record: [1]\n", "record"}}) {
    service::KerfdConfig bad;
    s = service::ParseKerfdConfig(tools + yaml, "k.yaml", "", &bad);
    EXPECT_FALSE(s.ok()) << yaml;
    EXPECT_NE(s.message().find(key), std::string::npos) << s.message();
  }
}

}  // namespace
}  // namespace kerf::record
