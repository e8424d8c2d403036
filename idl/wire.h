// Topic names, QoS and small conversions shared by the server (kerf_service)
// and the client SDK (kerf_client), so both ends of every topic agree. The
// protocol itself (fields, request kinds, error codes) is in kerf.idl and
// docs/protocol.md.
//
// This header includes Cyclone DDS's C API: it is for Kerf's DDS code only,
// never for a public Kerf header.
#pragma once

#include <dds/dds.h>

#include <cstdint>
#include <string>

namespace kerf::wire {

// Topic names. ROS 2 topics carry the "rt/" prefix ROS 2's rmw layers use.
inline constexpr const char* kToolPoseTopic = "kerf/tool_pose";
inline constexpr const char* kBeamMeshTopic = "kerf/beam_mesh";
inline constexpr const char* kBeamInfoTopic = "kerf/beam_info";
inline constexpr const char* kStatusTopic = "kerf/status";
inline constexpr const char* kRequestTopic = "kerf/request";
inline constexpr const char* kReplyTopic = "kerf/reply";
// Protocol 3 (docs/versioning.md): BeamInfoQos and ReplyQos respectively.
inline constexpr const char* kLoadTopic = "kerf/load";
inline constexpr const char* kMappingResultTopic = "kerf/mapping_result";
inline constexpr const char* kRosTfTopic = "rt/tf";
// kerfd's own recording (kerf::RecordingStatus; QoS as kerf/beam_info).
inline constexpr const char* kRecordingTopic = "kerf/recording";
// rt/kerf/<tool>/pose (tool ids are sanitised for ROS 2 names: see RosName).
std::string RosPoseTopic(const std::string& tool_id);
// ROS 2 frame names: kerf_beam_<id>, kerf_tool_<id>.
std::string RosBeamFrame(const std::string& beam_id);
std::string RosToolFrame(const std::string& tool_id);
// Characters outside [A-Za-z0-9_] become '_' (ROS 2 topic/frame token rules).
std::string RosName(const std::string& token);

// Liveliness lease of the status writer: a client sees the server as dead
// this long after its last sign of life. The server asserts it every
// kStatusAssertNs.
inline constexpr int64_t kStatusLeaseNs = 3'000'000'000;
inline constexpr int64_t kStatusAssertNs = 500'000'000;

// QoS for each topic. The caller owns the result (dds_delete_qos). Readers
// and writers of a topic use the same function, so they always match (a
// reader may ask for less than the writer offers, never more).
enum class Endpoint { kWriter, kReader };
dds_qos_t* ToolPoseQos(
    Endpoint endpoint);  // KEEP_LAST 1, volatile; writer reliable, reader best-effort
dds_qos_t* BeamMeshQos(Endpoint endpoint);  // reliable, TRANSIENT_LOCAL, KEEP_LAST 1
dds_qos_t* BeamInfoQos(Endpoint endpoint);  // reliable, TRANSIENT_LOCAL, KEEP_LAST 1
dds_qos_t* StatusQos(Endpoint endpoint);    // reliable, TRANSIENT_LOCAL, KEEP_LAST 1, liveliness
dds_qos_t* RequestQos(Endpoint endpoint);   // reliable, volatile, KEEP_LAST 64
dds_qos_t* ReplyQos(Endpoint endpoint);     // reliable, TRANSIENT_LOCAL, KEEP_LAST 64
dds_qos_t* RosTfQos(Endpoint endpoint);  // ROS 2 tf broadcaster: reliable, volatile, KEEP_LAST 100
dds_qos_t* RosPoseQos(
    Endpoint endpoint);  // ROS 2 default profile: reliable, volatile, KEEP_LAST 10

// Unix-epoch seconds <-> sec + nanosec, as in kerf::Time and ROS 2's Time.
struct SecNanosec {
  int64_t sec = 0;
  uint32_t nanosec = 0;
};
SecNanosec ToSecNanosec(double unix_seconds);
double ToSeconds(int64_t sec, uint32_t nanosec);
// The wall clock now, Unix seconds.
double NowUnixSeconds();

// A dds_entity_t deleted on destruction (a participant deletes its children).
class Entity {
 public:
  Entity() = default;
  explicit Entity(dds_entity_t e) : e_(e) {}
  ~Entity() { Reset(); }
  Entity(const Entity&) = delete;
  Entity& operator=(const Entity&) = delete;
  Entity(Entity&& o) noexcept : e_(o.e_) { o.e_ = 0; }
  Entity& operator=(Entity&& o) noexcept {
    if (this != &o) {
      Reset();
      e_ = o.e_;
      o.e_ = 0;
    }
    return *this;
  }
  void Reset() {
    if (e_ > 0) dds_delete(e_);
    e_ = 0;
  }
  dds_entity_t get() const { return e_; }
  bool valid() const { return e_ > 0; }

 private:
  dds_entity_t e_ = 0;
};

// "dds_create_writer(kerf/tool_pose): <Cyclone's error text>".
std::string DdsError(const char* what, dds_return_t rc);

// Creates a topic + writer/reader with the given QoS (which this function
// deletes). Returns <= 0 and sets *error on failure.
dds_entity_t CreateWriter(dds_entity_t participant, const dds_topic_descriptor_t* type,
                          const char* topic, dds_qos_t* qos, std::string* error);
dds_entity_t CreateReader(dds_entity_t participant, const dds_topic_descriptor_t* type,
                          const char* topic, dds_qos_t* qos, std::string* error,
                          const dds_listener_t* listener = nullptr);

}  // namespace kerf::wire
