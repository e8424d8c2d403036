// kerf::Client — the C++ SDK for Kerf's pose server (kerfd) over DDS.
//
//   std::string error;
//   auto client = kerf::Client::Create({}, &error);           // joins the DDS domain
//   client->WaitForServer(5.0);
//   client->Relocalize("drill", "auto").get();                 // future<RequestResult>
//   client->OnPose("drill", [](const kerf::client::ToolPose& p) { ... });  // every pose
//   auto now = client->Predict("drill", kerf::client::NowUnixSeconds() + 0.016);
//
// Everything here is plain C++ (no DDS types); the wire protocol is in
// idl/kerf.idl and docs/protocol.md. Callbacks run on a DDS receive thread:
// keep them short and never call blocking Client methods from them. All
// methods are thread-safe. The SDK's value types live in kerf::client (so
// they never clash with the engine's types of the same concept);
// kerf::Client and kerf::ClientOptions name the entry points.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <future>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace kerf::client {

// Tracking states (kerf.idl TRACKING_*).
enum class TrackingState : int32_t {
  kIdle = 0,
  kOk = 1,
  kLost = 2,
  kRelocalizing = 3,
  kMapping = 4
};
const char* ToString(TrackingState state);

// One pose sample of a tool: T_beam_camera, metres, quaternion x, y, z, w.
struct ToolPose {
  std::string tool_id;
  std::string beam_id;
  uint32_t map_version = 0;
  uint64_t frame_seq = 0;
  double exposure_time = 0.0;  // Unix s, mid-exposure
  double publish_time = 0.0;   // Unix s, when the server wrote it
  double receive_time = 0.0;   // Unix s, when this client received it
  std::array<double, 3> position{};
  std::array<double, 4> orientation{0, 0, 0, 1};  // x, y, z, w
  std::array<double, 36> covariance{};            // row-major (x y z rx ry rz)
  uint32_t markers_used = 0;
  float reprojection_rms_px = 0.0f;
  TrackingState state = TrackingState::kIdle;
};

struct BeamInfo {
  std::string beam_id;
  uint32_t map_version = 0;
  std::string family;
  double tag_size = 0.0;  // metres
  uint32_t num_markers = 0;
  uint32_t num_vertices = 0;
  uint32_t num_triangles = 0;
  double updated = 0.0;  // Unix s
};

struct BeamMesh {
  std::string beam_id;
  uint32_t map_version = 0;
  std::vector<float> vertices;      // x, y, z per vertex, metres, beam frame
  std::vector<uint32_t> triangles;  // 3 indices per triangle, CCW from outside
  double receive_time = 0.0;
};

struct ToolStatus {
  std::string tool_id;
  std::string camera;
  int32_t camera_state = 0;  // 0 ok, 1 opening, 2 fault (retrying), 3 ended (reopening)
  std::string camera_message;
  TrackingState state = TrackingState::kIdle;
  std::string beam_id;
  uint32_t map_version = 0;
  double fps = 0.0;
  double latency_p50_ms = 0.0;  // exposure -> publish, at the server
  double latency_p99_ms = 0.0;
  uint64_t frames_captured = 0;
  uint64_t frames_published = 0;
  uint64_t frames_dropped = 0;
  uint32_t camera_reopens = 0;
  // Per-frame costs and whether the tool keeps up (docs/protocol.md, "Under load").
  double fps_target = 0.0;  // configured rate (0: the source's own)
  double process_ms_p50 = 0.0;
  double process_ms_p99 = 0.0;
  double cpu_ms_per_frame = 0.0;
  bool overloaded = false;
  std::string load_message;  // why ("" when it keeps up)
};

// "ok", "opening", "fault", "ended" (kerf.idl CAMERA_*).
const char* CameraStateName(int32_t camera_state);

struct ServerStatus {
  std::string server_id;
  std::string version;
  double stamp = 0.0;
  uint32_t num_beams = 0;
  bool mapping_busy = false;
  std::vector<ToolStatus> tools;
  double cpu_cores_needed = 0.0;  // by the tools at their configured rates
  uint32_t cpu_cores = 0;
  double load_average = 0.0;
  bool overloaded = false;
  std::string load_message;  // "" when every tool keeps up
};

// The outcome of a request. `code` is kerf.idl's REPLY_* (0 ok) or
// kTimeout / kNoServer for failures on this side.
struct RequestResult {
  static constexpr int32_t kTimeout = -1;
  static constexpr int32_t kNoServer = -2;
  bool ok = false;
  int32_t code = kTimeout;
  std::string message;  // the server's message, or what failed here
  std::string beam_id;
  uint32_t map_version = 0;     // the store's version number
  std::vector<BeamInfo> beams;  // ListBeams
  // FinishMapping: the map was stored (ok) but its mesh could not be
  // reconstructed, and why; "" when the new version has a mesh.
  std::string mesh_error;
  // FinishMapping: whether the stored version (map_version) became the
  // beam's current one; if not, a better version stayed current. Which
  // version is current now, why (with the numbers), and the measures the
  // server compared (docs/formats.md, "Which version is current").
  bool made_current = false;
  uint32_t current_version = 0;
  std::string current_reason;
  struct Quality {
    uint32_t tags = 0;
    double residual_rms_px = -1.0;  // < 0: not measured
    bool reconstructed = false;     // has a mesh
  };
  Quality quality;           // of the stored version
  Quality previous_quality;  // of the version current before (tags 0: a new beam)
  double coverage = 0.0;     // fraction of the previous current's tag ids in the new map
};
// "ok", "malformed", "unknown_tool", "unknown_beam", "busy", "failed",
// "not_available", "timeout", "no_server".
const char* ReplyCodeName(int32_t code);

struct ClientOptions {
  int32_t domain_id = -1;                   // -1: DDS_DOMAIN_DEFAULT (CYCLONEDDS_URI's domain)
  std::string client_id;                    // "" = generated (host, pid, random)
  double request_timeout_s = 5.0;           // default for requests
  double finish_mapping_timeout_s = 180.0;  // global BA + reconstruction
  // Constant-velocity prediction extrapolates at most this far past the
  // newest sample (seconds); beyond it Predict() holds the pose at this limit.
  double max_extrapolation_s = 0.25;
};

// Unix seconds now (the clock poses are stamped with).
double NowUnixSeconds();

class Client {
 public:
  using PoseCallback = std::function<void(const ToolPose&)>;
  using MeshCallback = std::function<void(const BeamMesh&)>;

  // Joins the DDS domain and subscribes to every Kerf topic. Null with
  // *error set when DDS cannot start.
  static std::unique_ptr<Client> Create(const ClientOptions& options, std::string* error);
  virtual ~Client() = default;

  virtual const std::string& client_id() const = 0;

  // ---- Poses ----
  // Calls `callback` for every pose of `tool_id` ("" = every tool). Returns
  // an id for RemoveCallback.
  virtual int OnPose(const std::string& tool_id, PoseCallback callback) = 0;
  virtual void RemoveCallback(int id) = 0;
  // The newest pose of a tool (latest-value polling).
  virtual std::optional<ToolPose> Latest(const std::string& tool_id) const = 0;
  // Tools heard from so far.
  virtual std::vector<std::string> Tools() const = 0;
  // Constant-velocity extrapolation of the tool's pose to `unix_time` (e.g.
  // the display time): from the last two OK samples of the same beam; with
  // fewer, the newest pose as it is. exposure_time of the result is
  // `unix_time`.
  virtual std::optional<ToolPose> Predict(const std::string& tool_id, double unix_time) const = 0;

  // ---- Beams ----
  // The cached mesh of a beam (kept up to date from kerf/beam_mesh).
  virtual std::optional<BeamMesh> Mesh(const std::string& beam_id) const = 0;
  virtual std::vector<std::string> MeshIds() const = 0;
  virtual int OnMesh(MeshCallback callback) = 0;
  virtual std::vector<BeamInfo> Beams() const = 0;  // from kerf/beam_info

  // ---- Requests (futures resolve with the reply, or timeout) ----
  // timeout_s < 0: the option's default.
  virtual std::future<RequestResult> ListBeams(double timeout_s = -1) = 0;
  // beam_id: a beam of the store, or "auto" (identify from the tags seen).
  virtual std::future<RequestResult> Relocalize(const std::string& tool_id,
                                                const std::string& beam_id = "auto",
                                                double timeout_s = -1) = 0;
  virtual std::future<RequestResult> StartMapping(const std::string& tool_id,
                                                  const std::string& beam_id,
                                                  double timeout_s = -1) = 0;
  // The new version becomes current only when it is at least as good as the
  // current one, unless `replace_current` (RequestResult::made_current says
  // which happened).
  virtual std::future<RequestResult> FinishMapping(const std::string& tool_id,
                                                   double timeout_s = -1,
                                                   bool replace_current = false) = 0;
  // Resolves when the beam's mesh at the replied version is in the cache.
  virtual std::future<RequestResult> GetMesh(const std::string& beam_id, double timeout_s = -1) = 0;
  // Any request kind (for tools and tests: malformed requests included).
  virtual std::future<RequestResult> SendRaw(int32_t kind, const std::string& tool_id,
                                             const std::string& beam_id, double timeout_s) = 0;

  // ---- Server ----
  virtual std::optional<ServerStatus> Status() const = 0;
  // True while the server's status writer is alive (DDS liveliness; lost
  // ~3 s after the server dies, at once when it shuts down cleanly).
  virtual bool ServerAlive() const = 0;
  // Waits until a server is alive and can take requests.
  virtual bool WaitForServer(double timeout_s) = 0;
};

}  // namespace kerf::client

namespace kerf {
using Client = client::Client;
using ClientOptions = client::ClientOptions;
}  // namespace kerf
