#include "server/record/dds_recorder.h"

#include <dds/dds.h>
#include <dds/ddsi/ddsi_serdata.h>

#include <algorithm>
#include <chrono>
#include <map>

#include "idl/wire.h"
#include "kerf.h"
#include "server/record/bag_topics.h"
#include "server/record/cdr.h"

namespace kerf::record {
namespace {

int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// Reliable, the durability the writer offers, a deep KEEP_LAST so a burst
// waits for the take instead of being overwritten (KEEP_LAST readers never
// block a writer).
dds_qos_t* RecordReaderQos(const std::string& dds_topic) {
  dds_qos_t* q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  const bool transient = OfferedQosOfTopic(dds_topic).find("durability: 1") != std::string::npos;
  dds_qset_durability(q, transient ? DDS_DURABILITY_TRANSIENT_LOCAL : DDS_DURABILITY_VOLATILE);
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 64);
  return q;
}

}  // namespace

Status DdsRecordOptions::Check() const {
  for (const std::string& t : topics)
    if (t.empty() || t[0] != '/')
      return Status::Error("--topics: '" + t + "' is not a bag topic name (starts with '/')");
  for (const std::string& t : image_tools)
    if (t.empty()) return Status::Error("--images: empty tool id");
  return Status::Ok();
}

struct DdsRecorder::Impl {
  DdsRecordOptions options;
  Recorder* recorder = nullptr;
  wire::Entity participant;
  wire::Entity waitset;
  dds_entity_t guard = 0;
  struct Reader {
    dds_entity_t reader = 0;
    std::shared_ptr<const BagTopicInfo> topic;
    bool status = false;  // kerf/status: watched for new tools
  };
  std::vector<Reader> readers;
  std::set<std::string> subscribed;  // DDS topic names
  std::set<std::string> tools;

  bool Wanted(const std::string& bag_name) const {
    return options.topics.empty() || std::find(options.topics.begin(), options.topics.end(),
                                               bag_name) != options.topics.end();
  }

  Status Subscribe(const std::string& dds_topic, const char* bag_type, bool always = false) {
    if (subscribed.count(dds_topic)) return Status::Ok();
    const std::string bag_name = BagTopicName(dds_topic);
    const bool status = dds_topic == wire::kStatusTopic;
    if (!always && !Wanted(bag_name) && !status) return Status::Ok();
    subscribed.insert(dds_topic);
    std::string error;
    const dds_entity_t r =
        wire::CreateReader(participant.get(), DescriptorOf(bag_type), dds_topic.c_str(),
                           RecordReaderQos(dds_topic), &error);
    if (r <= 0) return Status::Error(error);
    const dds_entity_t rc = dds_create_readcondition(r, DDS_ANY_STATE);
    if (rc < 0) return Status::Error(wire::DdsError("dds_create_readcondition", rc));
    dds_waitset_attach(waitset.get(), rc, static_cast<dds_attach_t>(readers.size()));
    auto info = std::make_shared<BagTopicInfo>();
    info->name = bag_name;
    info->type = bag_type;
    info->offered_qos_profiles = OfferedQosOfTopic(dds_topic);
    // kerf/status is read for tool discovery even when not recorded.
    readers.push_back(Reader{r, (always || Wanted(bag_name)) ? info : nullptr, status});
    return Status::Ok();
  }

  Status AddTool(const std::string& tool) {
    if (!tools.insert(tool).second) return Status::Ok();
    KERF_RETURN_IF_ERROR(Subscribe(wire::RosPoseTopic(tool), kPoseStampedType));
    if (std::find(options.image_tools.begin(), options.image_tools.end(), tool) !=
        options.image_tools.end()) {
      KERF_RETURN_IF_ERROR(Subscribe(ImageTopic(tool), kCompressedImageType, true));
      KERF_RETURN_IF_ERROR(Subscribe(CameraInfoTopic(tool), kCameraInfoType, true));
    }
    return Status::Ok();
  }
};

Status DdsRecorder::Start(const DdsRecordOptions& options, Recorder* recorder,
                          std::unique_ptr<DdsRecorder>* out) {
  KERF_RETURN_IF_ERROR(options.Check());
  std::unique_ptr<DdsRecorder> r(new DdsRecorder());
  r->impl_ = std::make_unique<Impl>();
  Impl& d = *r->impl_;
  d.options = options;
  d.recorder = recorder;
  const dds_domainid_t domain =
      options.domain_id < 0 ? DDS_DOMAIN_DEFAULT : static_cast<dds_domainid_t>(options.domain_id);
  const dds_entity_t p = dds_create_participant(domain, nullptr, nullptr);
  if (p < 0) return Status::Error(wire::DdsError("dds_create_participant", p));
  d.participant = wire::Entity(p);
  const dds_entity_t ws = dds_create_waitset(p);
  if (ws < 0) return Status::Error(wire::DdsError("dds_create_waitset", ws));
  d.waitset = wire::Entity(ws);
  d.guard = dds_create_guardcondition(p);
  dds_waitset_attach(ws, d.guard, -1);
  KERF_RETURN_IF_ERROR(d.Subscribe(wire::kToolPoseTopic, kToolPoseType));
  KERF_RETURN_IF_ERROR(d.Subscribe(wire::kBeamMeshTopic, kBeamMeshType));
  KERF_RETURN_IF_ERROR(d.Subscribe(wire::kBeamInfoTopic, kBeamInfoType));
  KERF_RETURN_IF_ERROR(d.Subscribe(wire::kStatusTopic, kServerStatusType));
  KERF_RETURN_IF_ERROR(d.Subscribe(wire::kReplyTopic, kReplyType));
  KERF_RETURN_IF_ERROR(d.Subscribe(wire::kRecordingTopic, kRecordingStatusType));
  KERF_RETURN_IF_ERROR(d.Subscribe(wire::kRosTfTopic, kTfType));
  for (const std::string& tool : options.image_tools) KERF_RETURN_IF_ERROR(d.AddTool(tool));
  r->thread_ = std::thread([p = r.get()] { p->Loop(); });
  *out = std::move(r);
  return Status::Ok();
}

DdsRecorder::~DdsRecorder() { Stop(); }

void DdsRecorder::Stop() {
  if (stop_.exchange(true)) return;
  if (impl_ && impl_->guard > 0) dds_set_guardcondition(impl_->guard, true);
  if (thread_.joinable()) thread_.join();
  if (impl_) {
    impl_->waitset.Reset();
    impl_->participant.Reset();
  }
}

void DdsRecorder::Loop() {
  Impl& d = *impl_;
  constexpr uint32_t kBatch = 16;
  while (!stop_) {
    dds_attach_t triggered[8];
    dds_waitset_wait(d.waitset.get(), triggered, 8, DDS_MSECS(100));
    if (stop_) break;
    for (size_t i = 0; i < d.readers.size(); ++i) {
      const Impl::Reader reader = d.readers[i];  // copy: AddTool may grow the vector
      ddsi_serdata* samples[kBatch];
      dds_sample_info_t infos[kBatch];
      while (true) {
        const dds_return_t n = dds_takecdr(reader.reader, samples, kBatch, infos, DDS_ANY_STATE);
        if (n <= 0) break;
        const int64_t now = NowNs();
        for (int k = 0; k < n; ++k) {
          if (infos[k].valid_data) {
            ++received_;
            RecordMessage m;
            m.data.resize(ddsi_serdata_size(samples[k]));
            ddsi_serdata_to_ser(samples[k], 0, m.data.size(), m.data.data());
            if (reader.status) {  // new tools: subscribe their ROS 2 topics
              CdrSample status(&kerf_ServerStatus_desc);
              if (status.Decode(m.data).ok()) {
                const auto* s = status.as<kerf_ServerStatus>();
                for (uint32_t t = 0; t < s->tools._length; ++t)
                  if (s->tools._buffer[t].tool_id) (void)d.AddTool(s->tools._buffer[t].tool_id);
              }
            }
            if (reader.topic) {
              m.topic = reader.topic;
              m.timestamp_ns = now;
              d.recorder->Push(std::move(m));
            }
          }
          ddsi_serdata_unref(samples[k]);
        }
        if (n < static_cast<dds_return_t>(kBatch)) break;
      }
    }
  }
}

}  // namespace kerf::record
