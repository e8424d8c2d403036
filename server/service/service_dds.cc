#include "server/service/service_dds.h"

#include <map>
#include <mutex>

#include "idl/wire.h"
#include "kerf.h"
#include "ros2/geometry_msgs.h"
#include "ros2/tf2_msgs.h"

namespace kerf::service {
namespace {

using wire::Endpoint;

char* Str(const std::string& s) { return const_cast<char*>(s.c_str()); }

void SetTime(double unix_s, kerf_Time* t) {
  const wire::SecNanosec sn = wire::ToSecNanosec(unix_s);
  t->sec = sn.sec;
  t->nanosec = sn.nanosec;
}

void SetRosTime(double unix_s, builtin_interfaces_msg_dds__Time_* t) {
  const wire::SecNanosec sn = wire::ToSecNanosec(unix_s);
  t->sec = static_cast<int32_t>(sn.sec);
  t->nanosec = sn.nanosec;
}

void FillInfo(const BeamRecord& r, kerf_BeamInfo* info) {
  info->beam_id = Str(r.beam_id);
  info->map_version = r.map_version;
  info->family = Str(r.family);
  info->tag_size = r.tag_size;
  info->num_markers = static_cast<uint32_t>(r.marker_ids.size());
  info->num_vertices = r.mesh ? static_cast<uint32_t>(r.mesh->vertices.size()) : 0;
  info->num_triangles = r.mesh ? static_cast<uint32_t>(r.mesh->triangles.size()) : 0;
  SetTime(r.updated_unix, &info->updated);
}

}  // namespace

struct ServiceDds::Impl {
  ServiceDdsOptions options;
  wire::Entity participant;
  dds_entity_t pose_writer = 0, mesh_writer = 0, info_writer = 0, status_writer = 0,
               reply_writer = 0, request_reader = 0, tf_writer = 0, load_writer = 0,
               result_writer = 0;
  std::map<std::string, dds_entity_t> ros_pose_writers;
  wire::Entity waitset;
  dds_entity_t guard = 0;
  std::mutex reply_mutex;
};

ServiceDds::ServiceDds() : impl_(std::make_unique<Impl>()) {}
ServiceDds::~ServiceDds() { Close(); }

Status ServiceDds::Open(const ServiceDdsOptions& options,
                        const std::vector<std::string>& tool_ids) {
  Impl& d = *impl_;
  d.options = options;
  const dds_domainid_t domain =
      options.domain_id < 0 ? DDS_DOMAIN_DEFAULT : static_cast<dds_domainid_t>(options.domain_id);
  const dds_entity_t p = dds_create_participant(domain, nullptr, nullptr);
  if (p < 0) return Status::Error(wire::DdsError("dds_create_participant", p));
  d.participant = wire::Entity(p);

  std::string error;
  auto check = [&](dds_entity_t e) { return e > 0; };
  d.pose_writer = wire::CreateWriter(p, &kerf_ToolPose_desc, wire::kToolPoseTopic,
                                     wire::ToolPoseQos(Endpoint::kWriter), &error);
  if (!check(d.pose_writer)) return Status::Error(error);
  d.mesh_writer = wire::CreateWriter(p, &kerf_BeamMesh_desc, wire::kBeamMeshTopic,
                                     wire::BeamMeshQos(Endpoint::kWriter), &error);
  if (!check(d.mesh_writer)) return Status::Error(error);
  d.info_writer = wire::CreateWriter(p, &kerf_BeamInfo_desc, wire::kBeamInfoTopic,
                                     wire::BeamInfoQos(Endpoint::kWriter), &error);
  if (!check(d.info_writer)) return Status::Error(error);
  d.status_writer = wire::CreateWriter(p, &kerf_ServerStatus_desc, wire::kStatusTopic,
                                       wire::StatusQos(Endpoint::kWriter), &error);
  if (!check(d.status_writer)) return Status::Error(error);
  d.reply_writer = wire::CreateWriter(p, &kerf_Reply_desc, wire::kReplyTopic,
                                      wire::ReplyQos(Endpoint::kWriter), &error);
  if (!check(d.reply_writer)) return Status::Error(error);
  d.load_writer = wire::CreateWriter(p, &kerf_LoadStatus_desc, wire::kLoadTopic,
                                     wire::BeamInfoQos(Endpoint::kWriter), &error);
  if (!check(d.load_writer)) return Status::Error(error);
  d.result_writer = wire::CreateWriter(p, &kerf_MappingResult_desc, wire::kMappingResultTopic,
                                       wire::ReplyQos(Endpoint::kWriter), &error);
  if (!check(d.result_writer)) return Status::Error(error);
  d.request_reader = wire::CreateReader(p, &kerf_Request_desc, wire::kRequestTopic,
                                        wire::RequestQos(Endpoint::kReader), &error);
  if (!check(d.request_reader)) return Status::Error(error);
  if (options.ros2) {
    d.tf_writer = wire::CreateWriter(p, &tf2_msgs_msg_dds__TFMessage__desc, wire::kRosTfTopic,
                                     wire::RosTfQos(Endpoint::kWriter), &error);
    if (!check(d.tf_writer)) return Status::Error(error);
    for (const std::string& tool : tool_ids) {
      const std::string topic = wire::RosPoseTopic(tool);
      const dds_entity_t w =
          wire::CreateWriter(p, &geometry_msgs_msg_dds__PoseStamped__desc, topic.c_str(),
                             wire::RosPoseQos(Endpoint::kWriter), &error);
      if (!check(w)) return Status::Error(error);
      d.ros_pose_writers[tool] = w;
    }
  }
  const dds_entity_t ws = dds_create_waitset(p);
  if (ws < 0) return Status::Error(wire::DdsError("dds_create_waitset", ws));
  d.waitset = wire::Entity(ws);
  const dds_entity_t rc = dds_create_readcondition(d.request_reader, DDS_ANY_STATE);
  d.guard = dds_create_guardcondition(p);
  if (rc < 0 || d.guard < 0) return Status::Error("request waitset: cannot create conditions");
  dds_waitset_attach(ws, rc, 1);
  dds_waitset_attach(ws, d.guard, 2);
  return Status::Ok();
}

void ServiceDds::Close() {
  Impl& d = *impl_;
  d.waitset.Reset();
  d.participant.Reset();  // deletes every child entity
  d.ros_pose_writers.clear();
}

double ServiceDds::PublishPose(const PoseOut& pose) {
  Impl& d = *impl_;
  kerf_ToolPose s{};
  s.tool_id = Str(pose.tool_id);
  s.beam_id = Str(pose.beam_id);
  s.map_version = pose.map_version;
  s.frame_seq = pose.frame_seq;
  SetTime(pose.exposure_time, &s.exposure_time);
  const Eigen::Vector3d t = pose.result.T_beam_camera.translation();
  const std::array<double, 4> q = QuaternionXYZW(pose.result.T_beam_camera);
  for (int i = 0; i < 3; ++i) s.position[i] = t[i];
  for (int i = 0; i < 4; ++i) s.orientation[i] = q[i];
  for (int i = 0; i < 36; ++i) s.covariance[i] = pose.result.covariance[i];
  s.markers_used = static_cast<uint32_t>(pose.result.markers_used);
  s.reprojection_rms_px = static_cast<float>(pose.result.reprojection_rms_px);
  s.state = pose.result.state;
  const double now = wire::NowUnixSeconds();
  SetTime(now, &s.publish_time);
  dds_write(d.pose_writer, &s);
  if (tap_) tap_(wire::kToolPoseTopic, &kerf_ToolPose_desc, &s);

  // ROS 2: only valid poses (a ROS consumer has no state field to check).
  if (d.options.ros2 && pose.result.state == kTrackingOk && !pose.beam_id.empty()) {
    const std::string beam_frame = wire::RosBeamFrame(pose.beam_id);
    const std::string tool_frame = wire::RosToolFrame(pose.tool_id);
    geometry_msgs_msg_dds__TransformStamped_ ts{};
    SetRosTime(pose.exposure_time, &ts.header.stamp);
    ts.header.frame_id = Str(beam_frame);
    ts.child_frame_id = Str(tool_frame);
    ts.transform.translation = {t.x(), t.y(), t.z()};
    ts.transform.rotation = {q[0], q[1], q[2], q[3]};
    tf2_msgs_msg_dds__TFMessage_ tf{};
    tf.transforms._buffer = &ts;
    tf.transforms._length = tf.transforms._maximum = 1;
    tf.transforms._release = false;
    dds_write(d.tf_writer, &tf);
    if (tap_) tap_(wire::kRosTfTopic, &tf2_msgs_msg_dds__TFMessage__desc, &tf);
    auto it = d.ros_pose_writers.find(pose.tool_id);
    if (it != d.ros_pose_writers.end()) {
      geometry_msgs_msg_dds__PoseStamped_ ps{};
      ps.header = ts.header;
      ps.pose.position = {t.x(), t.y(), t.z()};
      ps.pose.orientation = {q[0], q[1], q[2], q[3]};
      dds_write(it->second, &ps);
      if (tap_)
        tap_(wire::RosPoseTopic(pose.tool_id).c_str(), &geometry_msgs_msg_dds__PoseStamped__desc,
             &ps);
    }
  }
  return now;
}

Status ServiceDds::PublishMesh(const BeamRecord& record) {
  Impl& d = *impl_;
  kerf_BeamInfo info{};
  FillInfo(record, &info);
  dds_return_t rc = dds_write(d.info_writer, &info);
  if (rc < 0)
    return Status::Error(wire::DdsError(("kerf/beam_info " + record.beam_id).c_str(), rc));
  if (tap_) tap_(wire::kBeamInfoTopic, &kerf_BeamInfo_desc, &info);

  std::vector<float> vertices;
  std::vector<uint32_t> triangles;
  if (record.mesh) {
    vertices.reserve(record.mesh->vertices.size() * 3);
    for (const Eigen::Vector3d& v : record.mesh->vertices) {
      vertices.push_back(static_cast<float>(v.x()));
      vertices.push_back(static_cast<float>(v.y()));
      vertices.push_back(static_cast<float>(v.z()));
    }
    triangles.reserve(record.mesh->triangles.size() * 3);
    for (const auto& tri : record.mesh->triangles) {
      for (int i : tri) triangles.push_back(static_cast<uint32_t>(i));
    }
  }
  kerf_BeamMesh m{};
  m.beam_id = Str(record.beam_id);
  m.map_version = record.map_version;
  m.vertices._buffer = vertices.data();
  m.vertices._length = m.vertices._maximum = static_cast<uint32_t>(vertices.size());
  m.vertices._release = false;
  m.triangles._buffer = triangles.data();
  m.triangles._length = m.triangles._maximum = static_cast<uint32_t>(triangles.size());
  m.triangles._release = false;
  rc = dds_write(d.mesh_writer, &m);
  if (rc < 0)
    return Status::Error(wire::DdsError(("kerf/beam_mesh " + record.beam_id).c_str(), rc));
  if (tap_) tap_(wire::kBeamMeshTopic, &kerf_BeamMesh_desc, &m);
  return Status::Ok();
}

Status ServiceDds::PublishStatus(const ServerStatusOut& st) {
  Impl& d = *impl_;
  std::vector<kerf_ToolStatus> tools(st.tools.size());
  std::vector<kerf_ToolLoad> loads(st.tools.size());
  for (size_t i = 0; i < st.tools.size(); ++i) {
    const ToolSnapshot& t = st.tools[i];
    kerf_ToolStatus& o = tools[i];
    o = kerf_ToolStatus{};
    o.tool_id = Str(t.tool_id);
    o.camera = Str(t.camera_uri);
    o.camera_state = t.camera_state;
    o.camera_message = Str(t.camera_message);
    o.state = t.state;
    o.beam_id = Str(t.beam_id);
    o.map_version = t.map_version;
    o.fps = t.latency.fps;
    o.latency_p50_ms = t.latency.p50_s * 1e3;
    o.latency_p99_ms = t.latency.p99_s * 1e3;
    o.frames_captured = t.frames_captured;
    o.frames_published = t.frames_published;
    o.frames_dropped = t.frames_dropped;
    o.camera_reopens = t.camera_reopens;
    kerf_ToolLoad& l = loads[i];
    l = kerf_ToolLoad{};
    l.tool_id = Str(t.tool_id);
    l.fps_target = t.fps_target;
    l.process_ms_p50 = t.process_wall.p50_s * 1e3;
    l.process_ms_p99 = t.process_wall.p99_s * 1e3;
    l.cpu_ms_per_frame = t.process_cpu.mean_s * 1e3;
    l.load_message = Str("");
    if (i < st.load.tools.size()) {
      l.overloaded = st.load.tools[i].overloaded;
      l.load_message = Str(st.load.tools[i].why);
    }
  }
  const double now = wire::NowUnixSeconds();
  kerf_ServerStatus s{};
  s.server_id = Str(st.server_id);
  SetTime(now, &s.stamp);
  s.version = Str(st.version);
  s.num_beams = st.num_beams;
  s.mapping_busy = st.mapping_busy;
  s.tools._buffer = tools.data();
  s.tools._length = s.tools._maximum = static_cast<uint32_t>(tools.size());
  s.tools._release = false;
  // kerf/load first: a client that sees a status sample has its load.
  kerf_LoadStatus load{};
  load.server_id = Str(st.server_id);
  SetTime(now, &load.stamp);
  load.tools._buffer = loads.data();
  load.tools._length = load.tools._maximum = static_cast<uint32_t>(loads.size());
  load.tools._release = false;
  load.cpu_cores_needed = st.load.cpu_cores_needed;
  load.cpu_cores = static_cast<uint32_t>(st.load.cpu_cores);
  load.load_average = st.load.load_average;
  load.overloaded = st.load.overloaded;
  load.load_message = Str(st.load.message);
  dds_return_t rc = dds_write(d.load_writer, &load);
  if (rc < 0) return Status::Error(wire::DdsError("kerf/load", rc));
  rc = dds_write(d.status_writer, &s);
  if (rc < 0) return Status::Error(wire::DdsError("kerf/status", rc));
  if (tap_) tap_(wire::kStatusTopic, &kerf_ServerStatus_desc, &s);
  return Status::Ok();
}

Status ServiceDds::PublishReply(const ReplyMsg& r) {
  Impl& d = *impl_;
  std::vector<kerf_BeamInfo> beams(r.beams.size());
  for (size_t i = 0; i < r.beams.size(); ++i) FillInfo(r.beams[i], &beams[i]);
  kerf_Reply s{};
  s.client_id = Str(r.client_id);
  s.request_id = r.request_id;
  s.kind = r.kind;
  s.code = static_cast<int32_t>(r.code);
  s.message = Str(r.message);
  s.beam_id = Str(r.beam_id);
  s.map_version = r.map_version;
  s.mesh_error = Str(r.mesh_error);
  s.beams._buffer = beams.data();
  s.beams._length = s.beams._maximum = static_cast<uint32_t>(beams.size());
  s.beams._release = false;
  std::lock_guard<std::mutex> lock(d.reply_mutex);
  // A finish mapping that stored a version: its current-version decision on
  // kerf/mapping_result first (protocol 3), then the reply.
  if (r.kind == static_cast<int32_t>(RequestKind::kFinishMapping) && r.current_version != 0) {
    kerf_MappingResult m{};
    m.client_id = Str(r.client_id);
    m.request_id = r.request_id;
    m.beam_id = Str(r.beam_id);
    m.map_version = r.map_version;
    m.made_current = r.made_current;
    m.current_version = r.current_version;
    m.current_reason = Str(r.current_reason);
    m.quality = kerf_MapQuality{r.tags, r.residual_rms_px, r.reconstructed};
    m.previous_quality =
        kerf_MapQuality{r.previous_tags, r.previous_residual_rms_px, r.previous_reconstructed};
    m.coverage = r.coverage;
    const dds_return_t rc = dds_write(d.result_writer, &m);
    if (rc < 0) return Status::Error(wire::DdsError("kerf/mapping_result", rc));
  }
  const dds_return_t rc = dds_write(d.reply_writer, &s);
  if (rc < 0) return Status::Error(wire::DdsError("kerf/reply", rc));
  if (tap_) tap_(wire::kReplyTopic, &kerf_Reply_desc, &s);
  return Status::Ok();
}

std::vector<RequestMsg> ServiceDds::TakeRequests(int timeout_ms) {
  Impl& d = *impl_;
  std::vector<RequestMsg> out;
  if (!d.waitset.valid()) return out;
  dds_attach_t triggered[2];
  dds_waitset_wait(d.waitset.get(), triggered, 2, DDS_MSECS(timeout_ms));
  dds_set_guardcondition(d.guard, false);
  constexpr int kBatch = 16;
  void* samples[kBatch] = {};
  dds_sample_info_t infos[kBatch];
  while (true) {
    const dds_return_t n = dds_take(d.request_reader, samples, infos, kBatch, kBatch);
    if (n <= 0) break;
    for (int i = 0; i < n; ++i) {
      if (!infos[i].valid_data) continue;
      const auto* s = static_cast<const kerf_Request*>(samples[i]);
      RequestMsg m;
      m.client_id = s->client_id ? s->client_id : "";
      m.request_id = s->request_id;
      m.kind = s->kind;
      m.tool_id = s->tool_id ? s->tool_id : "";
      m.beam_id = s->beam_id ? s->beam_id : "";
      if (m.kind == kerf_REQUEST_FINISH_MAPPING_REPLACE) {  // replied to as a finish mapping
        m.kind = kerf_REQUEST_FINISH_MAPPING;
        m.flags = kRequestFlagReplaceCurrent;
      }
      out.push_back(std::move(m));
    }
    dds_return_loan(d.request_reader, samples, n);
    if (n < kBatch) break;
  }
  return out;
}

void ServiceDds::AssertAlive() {
  if (impl_->status_writer > 0) dds_assert_liveliness(impl_->status_writer);
}

void ServiceDds::Wake() {
  if (impl_->guard > 0) dds_set_guardcondition(impl_->guard, true);
}

}  // namespace kerf::service
