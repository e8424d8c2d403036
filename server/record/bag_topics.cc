#include "server/record/bag_topics.h"

#include "idl/wire.h"
#include "kerf.h"
#include "ros2/geometry_msgs.h"
#include "ros2/sensor_msgs.h"
#include "ros2/tf2_msgs.h"

namespace kerf::record {
namespace {

bool StartsWith(const std::string& s, const std::string& prefix) {
  return s.compare(0, prefix.size(), prefix) == 0;
}

bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

}  // namespace

const std::vector<TopicType>& KnownTopicTypes() {
  static const std::vector<TopicType> kTypes = {
      {kToolPoseType, &kerf_ToolPose_desc},
      {kBeamMeshType, &kerf_BeamMesh_desc},
      {kBeamInfoType, &kerf_BeamInfo_desc},
      {kServerStatusType, &kerf_ServerStatus_desc},
      {kReplyType, &kerf_Reply_desc},
      {kRecordingStatusType, &kerf_RecordingStatus_desc},
      {kTfType, &tf2_msgs_msg_dds__TFMessage__desc},
      {kPoseStampedType, &geometry_msgs_msg_dds__PoseStamped__desc},
      {kCompressedImageType, &sensor_msgs_msg_dds__CompressedImage__desc},
      {kCameraInfoType, &sensor_msgs_msg_dds__CameraInfo__desc},
  };
  return kTypes;
}

const dds_topic_descriptor_t* DescriptorOf(const std::string& bag_type) {
  for (const TopicType& t : KnownTopicTypes())
    if (bag_type == t.bag_type) return t.descriptor;
  return nullptr;
}

std::string BagTopicName(const std::string& dds_topic) {
  if (StartsWith(dds_topic, "rt/")) return dds_topic.substr(2);
  return "/" + dds_topic;
}

std::string DdsTopicName(const std::string& bag_topic, const std::string& bag_type) {
  const std::string name = StartsWith(bag_topic, "/") ? bag_topic : "/" + bag_topic;
  if (StartsWith(bag_type, "kerf/msg/")) return name.substr(1);
  return "rt" + name;
}

std::string ImageTopic(const std::string& tool_id) {
  return "rt/kerf/" + wire::RosName(tool_id) + "/image/compressed";
}

std::string CameraInfoTopic(const std::string& tool_id) {
  return "rt/kerf/" + wire::RosName(tool_id) + "/camera_info";
}

std::string OfferedQosYaml(bool reliable, bool transient_local, int depth) {
  // Durations of "infinite" as rmw writes them.
  const std::string infinite = "\n    sec: 9223372036\n    nsec: 854775807";
  return "- history: 1\n  depth: " + std::to_string(depth) +
         "\n  reliability: " + (reliable ? "1" : "2") +
         "\n  durability: " + (transient_local ? "1" : "2") + "\n  deadline:" + infinite +
         "\n  lifespan:" + infinite + "\n  liveliness: 1\n  liveliness_lease_duration:" + infinite +
         "\n  avoid_ros_namespace_conventions: false";
}

std::string OfferedQosOfTopic(const std::string& dds_topic) {
  if (dds_topic == wire::kToolPoseTopic) return OfferedQosYaml(true, false, 1);
  if (dds_topic == wire::kBeamMeshTopic || dds_topic == wire::kBeamInfoTopic ||
      dds_topic == wire::kStatusTopic || dds_topic == wire::kRecordingTopic)
    return OfferedQosYaml(true, true, 1);
  if (dds_topic == wire::kReplyTopic) return OfferedQosYaml(true, true, 64);
  if (dds_topic == wire::kRosTfTopic) return OfferedQosYaml(true, false, 100);
  if (EndsWith(dds_topic, "/camera_info")) return OfferedQosYaml(true, true, 1);
  return OfferedQosYaml(true, false, 10);  // ROS 2's default profile
}

dds_qos_t* ReplayWriterQos(const std::string& dds_topic) {
  using wire::Endpoint;
  if (dds_topic == wire::kToolPoseTopic) return wire::ToolPoseQos(Endpoint::kWriter);
  if (dds_topic == wire::kBeamMeshTopic) return wire::BeamMeshQos(Endpoint::kWriter);
  if (dds_topic == wire::kBeamInfoTopic) return wire::BeamInfoQos(Endpoint::kWriter);
  if (dds_topic == wire::kStatusTopic) return wire::StatusQos(Endpoint::kWriter);
  if (dds_topic == wire::kReplyTopic) return wire::ReplyQos(Endpoint::kWriter);
  if (dds_topic == wire::kRecordingTopic) return wire::BeamInfoQos(Endpoint::kWriter);
  if (dds_topic == wire::kRosTfTopic) return wire::RosTfQos(Endpoint::kWriter);
  if (EndsWith(dds_topic, "/camera_info")) return wire::BeamInfoQos(Endpoint::kWriter);
  return wire::RosPoseQos(Endpoint::kWriter);
}

}  // namespace kerf::record
