#include "server/record/bag_poses.h"

#include <filesystem>
#include <set>

#include "idl/wire.h"
#include "kerf.h"
#include "server/record/bag_reader.h"
#include "server/record/bag_topics.h"
#include "server/record/cdr.h"

namespace kerf::record {

Status ReadBagPoses(const std::string& spec, std::vector<BagPose>* poses) {
  poses->clear();
  std::string session = spec, tool;
  // SESSION may itself contain ':' only if it exists as a folder as given.
  if (!std::filesystem::is_directory(spec)) {
    const size_t colon = spec.rfind(':');
    if (colon != std::string::npos) {
      session = spec.substr(0, colon);
      tool = spec.substr(colon + 1);
    }
  }
  std::unique_ptr<BagReader> reader;
  KERF_RETURN_IF_ERROR(BagReader::Open(session, &reader));
  const int topic = reader->FindTopic(BagTopicName(wire::kToolPoseTopic));
  if (topic < 0) return Status::Error("bag " + session + ": no /kerf/tool_pose topic");
  reader->SetFilter({topic});
  std::set<std::string> tools;
  BagMessage m;
  bool end = false;
  CdrSample sample(&kerf_ToolPose_desc);
  std::vector<BagPose> all;
  while (true) {
    KERF_RETURN_IF_ERROR(reader->Next(&m, &end));
    if (end) break;
    KERF_RETURN_IF_ERROR(sample.Decode(m.data).WithContext("bag " + session));
    const auto* p = sample.as<kerf_ToolPose>();
    const std::string id = p->tool_id ? p->tool_id : "";
    tools.insert(id);
    if (p->state != 1 || (!tool.empty() && id != tool)) continue;
    BagPose pose;
    pose.exposure_time = wire::ToSeconds(p->exposure_time.sec, p->exposure_time.nanosec);
    pose.publish_time = wire::ToSeconds(p->publish_time.sec, p->publish_time.nanosec);
    pose.frame_seq = p->frame_seq;
    pose.beam_id = p->beam_id ? p->beam_id : "";
    const Eigen::Quaterniond q(p->orientation[3], p->orientation[0], p->orientation[1],
                               p->orientation[2]);
    pose.T_beam_camera = Rigid3d::Identity();
    pose.T_beam_camera.linear() = q.normalized().toRotationMatrix();
    pose.T_beam_camera.translation() =
        Eigen::Vector3d(p->position[0], p->position[1], p->position[2]);
    pose.markers_used = static_cast<int>(p->markers_used);
    pose.reprojection_rms_px = p->reprojection_rms_px;
    all.push_back(pose);
  }
  std::string list;
  for (const std::string& t : tools) list += (list.empty() ? "" : ", ") + t;
  if (tool.empty() && tools.size() > 1)
    return Status::Error("bag " + session + ": poses of several tools (" + list +
                         "): name one, SESSION:TOOL");
  if (!tool.empty() && !tools.count(tool))
    return Status::Error("bag " + session + ": no poses of tool '" + tool +
                         "' (tools: " + (list.empty() ? "none" : list) + ")");
  *poses = std::move(all);
  return Status::Ok();
}

}  // namespace kerf::record
