// The workshop screen's WebSocket messages (docs/protocol.md, "Web view"):
// JSON text for poses, status, beams, replies; binary for meshes and AR
// frames (a little-endian uint32 header length, the JSON header, zero padding
// to a multiple of 4, then the payload). Built once per value and shared by
// every connection; nothing here knows about sockets.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "server/core/camera.h"
#include "server/core/status.h"
#include "server/service/beam_catalog.h"
#include "server/service/requests.h"
#include "server/service/service_dds.h"
#include "server/service/tool_session.h"

namespace kerf::web {

inline constexpr int kProtocolVersion = 1;

// One tag of a beam's map, for the 3D view (corners 0 TL, 1 TR, 2 BR, 3 BL,
// metres, beam frame).
struct TagCorners {
  int id = 0;
  std::array<Eigen::Vector3d, 4> corners;
};

// What the hello message says about a tool.
struct ToolInfo {
  std::string tool_id;
  std::optional<Camera> camera;  // image tools: intrinsics (frustum, AR view)
};

std::string HelloJson(const std::string& server_id, const std::string& version,
                      const std::string& client_id, const std::vector<ToolInfo>& tools,
                      double ar_fps, int max_message_bytes);
std::string PoseJson(const service::PoseOut& pose, double publish_time);
// The web server's own figures, appended to the status ("web").
struct WebStats {
  int clients = 0;
  struct Ar {
    std::string tool_id;
    int subscribers = 0;
    uint64_t encoded = 0;  // JPEG frames made
    uint64_t offered = 0;  // tracked frames handed over (the rest were skipped)
    double fps = 0.0;
    double encode_ms_p50 = 0.0;
    double encode_ms_p99 = 0.0;
  };
  std::vector<Ar> ar;
};
std::string StatusJson(const service::ServerStatusOut& status, double stamp, const WebStats& web);
std::string BeamsJson(const std::vector<service::BeamRecord>& beams);
std::string ReplyJson(const service::ReplyMsg& reply);
// A client's message that was not understood (not a request: those get replies).
std::string ErrorJson(const std::string& message);
std::string TickJson(double now);

// Binary envelope: header JSON + payload, as described above.
std::string BinaryMessage(const std::string& header_json, const void* payload, size_t bytes);
// The mesh as float32 x, y, z per vertex then uint32 triangle indices (the
// DDS BeamMesh layout), with its tags in the header.
std::string MeshMessage(const service::BeamRecord& beam, const std::vector<TagCorners>& tags);
struct FrameHeader {
  std::string tool_id;
  std::string beam_id;
  uint32_t map_version = 0;
  uint64_t frame_seq = 0;
  double exposure_time = 0.0;
  double encoded_time = 0.0;
  int state = 0;
  int width = 0, height = 0;  // of the JPEG
  int source_width = 0, source_height = 0;
};
std::string FrameMessage(const FrameHeader& header, const std::vector<unsigned char>& jpeg);

// The client's messages.
struct ClientMessage {
  enum class Type { kAck, kSubscribe, kRequest };
  Type type = Type::kAck;
  uint64_t ack_count = 0;                // ack: messages received so far
  std::vector<std::string> frame_tools;  // subscribe: AR frames of these tools
  service::RequestMsg request;           // request (client_id filled by the caller)
};
// Errors say what was wrong ("request.kind: unknown 'fly'").
Status ParseClientMessage(const std::string& text, ClientMessage* message);

const char* TrackingStateName(int state);

}  // namespace kerf::web
