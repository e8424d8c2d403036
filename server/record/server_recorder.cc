#include "server/record/server_recorder.h"

#include <algorithm>
#include <chrono>
#include <ctime>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>

#include "idl/wire.h"
#include "kerf.h"
#include "ros2/sensor_msgs.h"
#include "server/record/bag_topics.h"
#include "server/record/cdr.h"

namespace kerf::record {
namespace fs = std::filesystem;
namespace {

int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

char* Str(const std::string& s) { return const_cast<char*>(s.c_str()); }

void SetRosTime(double unix_s, builtin_interfaces_msg_dds__Time_* t) {
  const wire::SecNanosec sn = wire::ToSecNanosec(unix_s);
  t->sec = static_cast<int32_t>(sn.sec);
  t->nanosec = sn.nanosec;
}

const char* BagTypeOf(const void* descriptor) {
  for (const TopicType& t : KnownTopicTypes())
    if (t.descriptor == descriptor) return t.bag_type;
  return nullptr;
}

std::string SessionFolder(const service::RecordConfig& c) {
  std::string name = c.session;
  if (name.empty()) {
    const time_t now = std::time(nullptr);
    std::tm tm{};
    gmtime_r(&now, &tm);
    char buf[64];
    std::strftime(buf, sizeof(buf), "kerfd-%Y%m%d-%H%M%S", &tm);
    name = buf;
  }
  fs::path folder = fs::path(c.path) / name;
  std::error_code ec;
  for (int n = 1; fs::exists(folder, ec); ++n)
    folder = fs::path(c.path) / (name + "-" + std::to_string(n));
  return folder.string();
}

}  // namespace

Status CameraInfoMessage(const Camera& camera, const std::string& frame_id, double stamp_unix,
                         std::vector<uint8_t>* cdr) {
  sensor_msgs_msg_dds__CameraInfo_ ci{};
  SetRosTime(stamp_unix, &ci.header.stamp);
  ci.header.frame_id = Str(frame_id);
  ci.width = static_cast<uint32_t>(camera.width);
  ci.height = static_cast<uint32_t>(camera.height);
  std::vector<double> d(camera.params.begin() + 4, camera.params.end());
  std::string model;
  if (camera.model == CameraModelType::kFisheye) {
    model = "equidistant";
  } else {
    const bool rational = d.size() > 5 && (d[5] != 0 || d[6] != 0 || d[7] != 0);
    model = rational ? "rational_polynomial" : "plumb_bob";
    d.resize(rational ? 8 : 5);
  }
  ci.distortion_model = Str(model);
  ci.d._buffer = d.data();
  ci.d._length = ci.d._maximum = static_cast<uint32_t>(d.size());
  ci.d._release = false;
  const double fx = camera.fx(), fy = camera.fy(), cx = camera.cx(), cy = camera.cy();
  const double k[9] = {fx, 0, cx, 0, fy, cy, 0, 0, 1};
  const double r[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  const double p[12] = {fx, 0, cx, 0, 0, fy, cy, 0, 0, 0, 1, 0};
  std::copy(k, k + 9, ci.k);
  std::copy(r, r + 9, ci.r);
  std::copy(p, p + 12, ci.p);
  return CdrSerialize(&sensor_msgs_msg_dds__CameraInfo__desc, &ci, cdr);
}

struct ServerRecorder::Impl {
  wire::Entity participant;
  dds_entity_t writer = 0;
};

Status ServerRecorder::Start(const ServerRecorderOptions& options,
                             std::unique_ptr<ServerRecorder>* out) {
  KERF_RETURN_IF_ERROR(options.config.Check());
  std::unique_ptr<ServerRecorder> r(new ServerRecorder());
  r->options_ = options;
  r->folder_ = SessionFolder(options.config);
  for (const auto& [tool, camera] : options.cameras) {
    const auto& listed = options.config.image_tools;
    if (options.config.images &&
        (listed.empty() || std::find(listed.begin(), listed.end(), tool) != listed.end()))
      r->image_tools_.insert(tool);
  }
  for (const std::string& tool : options.config.image_tools)
    if (!options.cameras.count(tool))
      return Status::Error("record.images: '" + tool + "' is not an image tool of this kerfd");
  RecorderOptions ro;
  ro.folder = r->folder_;
  ro.writer.max_file_bytes = static_cast<int64_t>(options.config.max_file_mb * 1e6);
  ro.writer.max_file_duration_s = options.config.max_file_duration_s;
  ro.queue_bytes = static_cast<size_t>(options.config.queue_mb * 1e6);
  ro.queue_messages = 20000;
  std::error_code ec;
  fs::create_directories(options.config.path, ec);
  KERF_RETURN_IF_ERROR(Recorder::Start(ro, &r->recorder_).WithContext("record"));

  r->impl_ = std::make_unique<Impl>();
  const dds_domainid_t domain =
      options.domain_id < 0 ? DDS_DOMAIN_DEFAULT : static_cast<dds_domainid_t>(options.domain_id);
  const dds_entity_t p = dds_create_participant(domain, nullptr, nullptr);
  if (p < 0) return Status::Error(wire::DdsError("record: dds_create_participant", p));
  r->impl_->participant = wire::Entity(p);
  std::string error;
  r->impl_->writer = wire::CreateWriter(p, &kerf_RecordingStatus_desc, wire::kRecordingTopic,
                                        ReplayWriterQos(wire::kRecordingTopic), &error);
  if (r->impl_->writer <= 0) return Status::Error("record: " + error);
  *out = std::move(r);
  return Status::Ok();
}

ServerRecorder::~ServerRecorder() { (void)Stop(); }

std::shared_ptr<const BagTopicInfo> ServerRecorder::TopicFor(const std::string& dds_topic,
                                                             const char* type) {
  std::lock_guard<std::mutex> lock(topics_mutex_);
  auto it = topics_.find(dds_topic);
  if (it != topics_.end()) return it->second;
  auto info = std::make_shared<BagTopicInfo>();
  info->name = BagTopicName(dds_topic);
  info->type = type;
  info->offered_qos_profiles = OfferedQosOfTopic(dds_topic);
  topics_[dds_topic] = info;
  return info;
}

service::ServiceDds::SampleTap ServerRecorder::Tap() {
  return [this](const char* topic, const void* type, const void* sample) {
    const char* bag_type = BagTypeOf(type);
    if (!bag_type) return;
    RecordMessage m;
    m.topic = TopicFor(topic, bag_type);
    m.timestamp_ns = NowNs();
    if (!CdrSerialize(static_cast<const dds_topic_descriptor_t*>(type), sample, &m.data).ok())
      return;
    recorder_->Push(std::move(m));
  };
}

void ServerRecorder::OnPose(const service::PoseOut& pose, double /*publish_time*/) {
  if (!pose.image || !image_tools_.count(pose.tool_id)) return;
  const auto image = std::static_pointer_cast<const cv::Mat>(pose.image);
  if (image->empty()) return;
  const std::string frame_id = wire::RosToolFrame(pose.tool_id);
  const int64_t now = NowNs();
  const double exposure = pose.exposure_time;
  const std::string format = options_.config.image_format;
  const int quality = options_.config.jpeg_quality;

  RecordMessage m;
  m.topic = TopicFor(ImageTopic(pose.tool_id), kCompressedImageType);
  m.timestamp_ns = now;
  m.estimated_bytes = image->total() * image->elemSize();
  m.encode = [image, frame_id, exposure, format, quality](std::vector<uint8_t>* out) {
    std::vector<uint8_t> encoded;
    const std::vector<int> params = format == "jpeg"
                                        ? std::vector<int>{cv::IMWRITE_JPEG_QUALITY, quality}
                                        : std::vector<int>{cv::IMWRITE_PNG_COMPRESSION, 1};
    if (!cv::imencode(format == "jpeg" ? ".jpg" : ".png", *image, encoded, params))
      return Status::Error("cannot encode a frame as " + format);
    sensor_msgs_msg_dds__CompressedImage_ msg{};
    SetRosTime(exposure, &msg.header.stamp);
    msg.header.frame_id = Str(frame_id);
    msg.format = Str(format);
    msg.data._buffer = encoded.data();
    msg.data._length = msg.data._maximum = static_cast<uint32_t>(encoded.size());
    msg.data._release = false;
    return CdrSerialize(&sensor_msgs_msg_dds__CompressedImage__desc, &msg, out);
  };
  if (!recorder_->Push(std::move(m))) return;  // dropped (counted): no camera_info either

  const auto camera = options_.cameras.find(pose.tool_id);
  if (camera == options_.cameras.end()) return;
  RecordMessage info;
  info.topic = TopicFor(CameraInfoTopic(pose.tool_id), kCameraInfoType);
  info.timestamp_ns = now;
  info.estimated_bytes = 512;
  const Camera cam = camera->second;
  info.encode = [cam, frame_id, exposure](std::vector<uint8_t>* out) {
    return CameraInfoMessage(cam, frame_id, exposure, out);
  };
  recorder_->Push(std::move(info));
}

void ServerRecorder::OnStatus(const service::ServerStatusOut& /*status*/) {
  const RecorderStats st = recorder_->Stats();
  kerf_RecordingStatus s{};
  s.server_id = Str(options_.server_id);
  const wire::SecNanosec now = wire::ToSecNanosec(wire::NowUnixSeconds());
  s.stamp.sec = now.sec;
  s.stamp.nanosec = now.nanosec;
  s.recording = st.recording;
  s.path = Str(folder_);
  s.messages_written = st.written;
  s.bytes_written = static_cast<uint64_t>(st.bytes);
  s.dropped = st.dropped;
  s.write_failures = st.write_failures;
  s.error = Str(st.error);
  if (impl_ && impl_->writer > 0) dds_write(impl_->writer, &s);
  RecordMessage m;
  m.topic = TopicFor(wire::kRecordingTopic, kRecordingStatusType);
  m.timestamp_ns = NowNs();
  if (CdrSerialize(&kerf_RecordingStatus_desc, &s, &m.data).ok()) recorder_->Push(std::move(m));
}

Status ServerRecorder::Stop() {
  if (!recorder_) return Status::Ok();
  const Status s = recorder_->Stop();
  if (impl_) impl_->participant.Reset();
  return s;
}

}  // namespace kerf::record
