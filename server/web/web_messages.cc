#include "server/web/web_messages.h"

#include <cmath>
#include <cstring>
#include <nlohmann/json.hpp>

#include "server/core/geometry.h"

namespace kerf::web {
namespace {

using nlohmann::json;

json CameraJson(const Camera& c) {
  return {{"model", ToString(c.model)},
          {"width", c.width},
          {"height", c.height},
          {"fx", c.fx()},
          {"fy", c.fy()},
          {"cx", c.cx()},
          {"cy", c.cy()}};
}

// Non-finite doubles have no JSON form: null, so a bad number never makes
// the whole message invalid.
json Number(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

}  // namespace

const char* TrackingStateName(int state) {
  switch (state) {
    case service::kTrackingIdle:
      return "idle";
    case service::kTrackingOk:
      return "ok";
    case service::kTrackingLost:
      return "lost";
    case service::kTrackingRelocalizing:
      return "relocalizing";
    case service::kTrackingMapping:
      return "mapping";
  }
  return "unknown";
}

std::string HelloJson(const std::string& server_id, const std::string& version,
                      const std::string& client_id, const std::vector<ToolInfo>& tools,
                      double ar_fps, int max_message_bytes) {
  json t = json::array();
  for (const ToolInfo& tool : tools) {
    t.push_back({{"tool_id", tool.tool_id},
                 {"camera", tool.camera ? CameraJson(*tool.camera) : json(nullptr)},
                 {"ar", tool.camera.has_value()}});
  }
  return json{{"type", "hello"},        {"protocol", kProtocolVersion},
              {"server_id", server_id}, {"version", version},
              {"client_id", client_id}, {"tools", t},
              {"ar_fps", ar_fps},       {"max_message_bytes", max_message_bytes}}
      .dump(-1, ' ', false, json::error_handler_t::replace);
}

std::string PoseJson(const service::PoseOut& pose, double publish_time) {
  const service::TrackResult& r = pose.result;
  json j{{"type", "pose"},
         {"tool_id", pose.tool_id},
         {"beam_id", pose.beam_id},
         {"map_version", pose.map_version},
         {"frame_seq", pose.frame_seq},
         {"state", r.state},
         {"state_name", TrackingStateName(r.state)},
         {"exposure_time", Number(pose.exposure_time)},
         {"publish_time", Number(publish_time)},
         {"markers_used", r.markers_used},
         {"reprojection_rms_px", Number(r.reprojection_rms_px)}};
  if (r.state == service::kTrackingOk) {
    const Eigen::Vector3d t = r.T_beam_camera.translation();
    const std::array<double, 4> q = QuaternionXYZW(r.T_beam_camera);
    j["position"] = {Number(t.x()), Number(t.y()), Number(t.z())};
    j["orientation"] = {Number(q[0]), Number(q[1]), Number(q[2]), Number(q[3])};
    json diag = json::array();
    for (int i = 0; i < 6; ++i) diag.push_back(Number(r.covariance[i * 6 + i]));
    j["covariance_diagonal"] = diag;
  } else {
    j["position"] = nullptr;
    j["orientation"] = nullptr;
    j["covariance_diagonal"] = nullptr;
  }
  return j.dump(-1, ' ', false, json::error_handler_t::replace);
}

std::string StatusJson(const service::ServerStatusOut& status, double stamp, const WebStats& web) {
  json tools = json::array();
  for (const service::ToolSnapshot& s : status.tools) {
    tools.push_back({{"tool_id", s.tool_id},
                     {"camera", s.camera_uri},
                     {"camera_state", s.camera_state},
                     {"camera_message", s.camera_message},
                     {"state", s.state},
                     {"state_name", TrackingStateName(s.state)},
                     {"beam_id", s.beam_id},
                     {"map_version", s.map_version},
                     {"fps", Number(s.latency.fps)},
                     {"latency_p50_ms", Number(s.latency.p50_s * 1e3)},
                     {"latency_p99_ms", Number(s.latency.p99_s * 1e3)},
                     {"frames_captured", s.frames_captured},
                     {"frames_published", s.frames_published},
                     {"frames_dropped", s.frames_dropped},
                     {"camera_reopens", s.camera_reopens},
                     {"mapping", s.mapping}});
  }
  json ar = json::array();
  for (const WebStats::Ar& a : web.ar) {
    ar.push_back({{"tool_id", a.tool_id},
                  {"subscribers", a.subscribers},
                  {"encoded", a.encoded},
                  {"offered", a.offered},
                  {"fps", Number(a.fps)},
                  {"encode_ms_p50", Number(a.encode_ms_p50)},
                  {"encode_ms_p99", Number(a.encode_ms_p99)}});
  }
  return json{{"type", "status"},
              {"server_id", status.server_id},
              {"version", status.version},
              {"stamp", Number(stamp)},
              {"num_beams", status.num_beams},
              {"mapping_busy", status.mapping_busy},
              {"tools", tools},
              {"web", {{"clients", web.clients}, {"ar", ar}}}}
      .dump(-1, ' ', false, json::error_handler_t::replace);
}

namespace {
json BeamInfoJson(const service::BeamRecord& b) {
  return {{"beam_id", b.beam_id},
          {"map_version", b.map_version},
          {"family", b.family},
          {"tag_size", Number(b.tag_size)},
          {"num_markers", b.marker_ids.size()},
          {"num_vertices", b.mesh ? b.mesh->vertices.size() : 0},
          {"num_triangles", b.mesh ? b.mesh->triangles.size() : 0},
          {"updated", Number(b.updated_unix)}};
}
}  // namespace

std::string BeamsJson(const std::vector<service::BeamRecord>& beams) {
  json list = json::array();
  for (const service::BeamRecord& b : beams) list.push_back(BeamInfoJson(b));
  return json{{"type", "beams"}, {"beams", list}}.dump(-1, ' ', false,
                                                       json::error_handler_t::replace);
}

std::string ReplyJson(const service::ReplyMsg& reply) {
  json beams = json::array();
  for (const service::BeamRecord& b : reply.beams) beams.push_back(BeamInfoJson(b));
  const auto kind = static_cast<service::RequestKind>(reply.kind);
  const bool known_kind = reply.kind >= 1 && reply.kind <= 5;
  return json{{"type", "reply"},
              {"request_id", reply.request_id},
              {"kind", reply.kind},
              {"kind_name", known_kind ? service::ToString(kind) : "unknown"},
              {"code", static_cast<int>(reply.code)},
              {"code_name", service::ToString(reply.code)},
              {"message", reply.message},
              {"beam_id", reply.beam_id},
              {"map_version", reply.map_version},
              {"beams", beams},
              {"mesh_error", reply.mesh_error}}
      .dump(-1, ' ', false, json::error_handler_t::replace);
}

std::string ErrorJson(const std::string& message) {
  return json{{"type", "error"}, {"message", message}}.dump(-1, ' ', false,
                                                            json::error_handler_t::replace);
}

std::string TickJson(double now) {
  return json{{"type", "tick"}, {"time", now}}.dump(-1, ' ', false, json::error_handler_t::replace);
}

std::string BinaryMessage(const std::string& header_json, const void* payload, size_t bytes) {
  const uint32_t header_len = static_cast<uint32_t>(header_json.size());
  const size_t padded = (4 + header_len + 3) / 4 * 4;
  std::string out(padded + bytes, '\0');
  const unsigned char len_le[4] = {static_cast<unsigned char>(header_len & 0xff),
                                   static_cast<unsigned char>((header_len >> 8) & 0xff),
                                   static_cast<unsigned char>((header_len >> 16) & 0xff),
                                   static_cast<unsigned char>((header_len >> 24) & 0xff)};
  std::memcpy(out.data(), len_le, 4);
  std::memcpy(out.data() + 4, header_json.data(), header_len);
  if (bytes > 0) std::memcpy(out.data() + padded, payload, bytes);
  return out;
}

std::string MeshMessage(const service::BeamRecord& beam, const std::vector<TagCorners>& tags) {
  std::vector<float> vertices;
  std::vector<uint32_t> triangles;
  if (beam.mesh) {
    vertices.reserve(beam.mesh->vertices.size() * 3);
    for (const Eigen::Vector3d& v : beam.mesh->vertices) {
      for (int k = 0; k < 3; ++k) vertices.push_back(static_cast<float>(v[k]));
    }
    triangles.reserve(beam.mesh->triangles.size() * 3);
    for (const auto& t : beam.mesh->triangles) {
      for (int k = 0; k < 3; ++k) triangles.push_back(static_cast<uint32_t>(t[k]));
    }
  }
  json tag_list = json::array();
  for (const TagCorners& t : tags) {
    json c = json::array();
    for (const Eigen::Vector3d& p : t.corners) {
      for (int k = 0; k < 3; ++k) c.push_back(Number(p[k]));
    }
    tag_list.push_back({{"id", t.id}, {"corners", c}});
  }
  const json header{{"type", "mesh"},
                    {"beam_id", beam.beam_id},
                    {"map_version", beam.map_version},
                    {"tag_size", Number(beam.tag_size)},
                    {"num_vertices", vertices.size() / 3},
                    {"num_triangles", triangles.size() / 3},
                    {"tags", tag_list}};
  std::string payload(vertices.size() * 4 + triangles.size() * 4, '\0');
  if (!vertices.empty()) std::memcpy(payload.data(), vertices.data(), vertices.size() * 4);
  if (!triangles.empty()) {
    std::memcpy(payload.data() + vertices.size() * 4, triangles.data(), triangles.size() * 4);
  }
  return BinaryMessage(header.dump(-1, ' ', false, json::error_handler_t::replace), payload.data(),
                       payload.size());
}

std::string FrameMessage(const FrameHeader& h, const std::vector<unsigned char>& jpeg) {
  const json header{{"type", "frame"},
                    {"tool_id", h.tool_id},
                    {"beam_id", h.beam_id},
                    {"map_version", h.map_version},
                    {"frame_seq", h.frame_seq},
                    {"exposure_time", Number(h.exposure_time)},
                    {"encoded_time", Number(h.encoded_time)},
                    {"state", h.state},
                    {"state_name", TrackingStateName(h.state)},
                    {"width", h.width},
                    {"height", h.height},
                    {"source_width", h.source_width},
                    {"source_height", h.source_height},
                    {"format", "jpeg"}};
  return BinaryMessage(header.dump(-1, ' ', false, json::error_handler_t::replace), jpeg.data(),
                       jpeg.size());
}

namespace {

Status RequestKindFrom(const json& kind, int32_t* out) {
  if (kind.is_number_integer()) {
    // Unknown numbers are passed on: the service replies MALFORMED, as on DDS.
    const int64_t k = kind.get<int64_t>();
    *out = k < INT32_MIN || k > INT32_MAX ? 0 : static_cast<int32_t>(k);
    return Status::Ok();
  }
  if (!kind.is_string()) return Status::Error("request.kind: expected a name or a number");
  const std::string name = kind.get<std::string>();
  for (int k = 1; k <= 5; ++k) {
    if (name == service::ToString(static_cast<service::RequestKind>(k))) {
      *out = k;
      return Status::Ok();
    }
  }
  return Status::Error("request.kind: unknown '" + name +
                       "' (relocalize, start_mapping, finish_mapping, list_beams, get_mesh)");
}

Status OptionalString(const json& j, const char* key, std::string* out) {
  const auto it = j.find(key);
  if (it == j.end() || it->is_null()) return Status::Ok();
  if (!it->is_string()) return Status::Error(std::string("request.") + key + ": expected a string");
  *out = it->get<std::string>();
  return Status::Ok();
}

}  // namespace

Status ParseClientMessage(const std::string& text, ClientMessage* m) {
  const json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return Status::Error("not JSON");
  if (!j.is_object()) return Status::Error("expected a JSON object");
  const auto type = j.find("type");
  if (type == j.end() || !type->is_string()) return Status::Error("type: missing");
  const std::string t = type->get<std::string>();
  if (t == "ack") {
    const auto count = j.find("count");
    if (count == j.end() || !count->is_number_unsigned())
      return Status::Error("ack.count: expected a non-negative integer");
    m->type = ClientMessage::Type::kAck;
    m->ack_count = count->get<uint64_t>();
    return Status::Ok();
  }
  if (t == "subscribe") {
    const auto frames = j.find("frames");
    if (frames == j.end() || !frames->is_array())
      return Status::Error("subscribe.frames: expected a list of tool ids");
    m->type = ClientMessage::Type::kSubscribe;
    m->frame_tools.clear();
    for (const json& f : *frames) {
      if (!f.is_string()) return Status::Error("subscribe.frames: expected tool ids (strings)");
      m->frame_tools.push_back(f.get<std::string>());
    }
    return Status::Ok();
  }
  if (t == "request") {
    m->type = ClientMessage::Type::kRequest;
    m->request = service::RequestMsg{};
    const auto id = j.find("request_id");
    if (id == j.end() || !id->is_number_unsigned())
      return Status::Error("request.request_id: expected a non-negative integer");
    m->request.request_id = id->get<uint64_t>();
    const auto kind = j.find("kind");
    if (kind == j.end()) return Status::Error("request.kind: missing");
    KERF_RETURN_IF_ERROR(RequestKindFrom(*kind, &m->request.kind));
    KERF_RETURN_IF_ERROR(OptionalString(j, "tool_id", &m->request.tool_id));
    KERF_RETURN_IF_ERROR(OptionalString(j, "beam_id", &m->request.beam_id));
    return Status::Ok();
  }
  return Status::Error("type: unknown '" + t + "' (ack, subscribe, request)");
}

}  // namespace kerf::web
