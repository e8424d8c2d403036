// The message types Kerf records and replays, their names in a bag and on
// DDS, and rosbag2's QoS description of each topic.
//
// Names: a ROS 2 topic "rt/X" on DDS is "/X" in the bag ("rt/tf" -> "/tf"),
// as rosbag2 records it. Kerf's own topics (kerf/tool_pose ...) are not ROS
// topics; in the bag they are "/" + their DDS name ("/kerf/tool_pose") with a
// `kerf/msg/<Type>` type whose schema is idl/kerf.idl. Replay maps back by
// type: kerf/msg/* to the DDS name without the "/", every other type to "rt" +
// the bag name.
#pragma once

#include <dds/dds.h>

#include <string>
#include <vector>

namespace kerf::record {

struct TopicType {
  const char* bag_type;  // "tf2_msgs/msg/TFMessage", "kerf/msg/ToolPose"
  const dds_topic_descriptor_t* descriptor;
};

// Every type Kerf can record (known to the reader, the player, the interop test).
const std::vector<TopicType>& KnownTopicTypes();
// Null for a type Kerf has no descriptor for (such a topic can still be
// listed and copied, not decoded or replayed).
const dds_topic_descriptor_t* DescriptorOf(const std::string& bag_type);

// Bag types of Kerf's DDS topics and the ROS 2 message types used.
inline constexpr const char* kToolPoseType = "kerf/msg/ToolPose";
inline constexpr const char* kBeamMeshType = "kerf/msg/BeamMesh";
inline constexpr const char* kBeamInfoType = "kerf/msg/BeamInfo";
inline constexpr const char* kServerStatusType = "kerf/msg/ServerStatus";
inline constexpr const char* kReplyType = "kerf/msg/Reply";
inline constexpr const char* kRecordingStatusType = "kerf/msg/RecordingStatus";
inline constexpr const char* kTfType = "tf2_msgs/msg/TFMessage";
inline constexpr const char* kPoseStampedType = "geometry_msgs/msg/PoseStamped";
inline constexpr const char* kCompressedImageType = "sensor_msgs/msg/CompressedImage";
inline constexpr const char* kCameraInfoType = "sensor_msgs/msg/CameraInfo";

std::string BagTopicName(const std::string& dds_topic);
std::string DdsTopicName(const std::string& bag_topic, const std::string& bag_type);

// ROS 2 topics of a tool's camera, DDS names.
std::string ImageTopic(const std::string& tool_id);       // rt/kerf/<tool>/image/compressed
std::string CameraInfoTopic(const std::string& tool_id);  // rt/kerf/<tool>/camera_info

// rosbag2's `offered_qos_profiles` (a YAML list in a string, as `ros2 bag
// record` writes it): rmw numbers, reliability 1 reliable / 2 best effort,
// durability 1 transient local / 2 volatile, history 1 keep last.
std::string OfferedQosYaml(bool reliable, bool transient_local, int depth);
// The profile Kerf's writer of `dds_topic` offers (idl/wire.h, docs/protocol.md).
std::string OfferedQosOfTopic(const std::string& dds_topic);
// The writer QoS for replaying `dds_topic` (caller owns it).
dds_qos_t* ReplayWriterQos(const std::string& dds_topic);

}  // namespace kerf::record
