// The server's DDS side: one participant, a writer per Kerf topic (and the
// ROS 2 ones), the request reader. Converts Kerf's C++ values to the
// generated C types; knows nothing of tools' threads or the store.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "server/service/beam_catalog.h"
#include "server/service/load_report.h"
#include "server/service/requests.h"
#include "server/service/tool_session.h"

namespace kerf::service {

struct ServiceDdsOptions {
  int32_t domain_id = -1;  // -1: DDS_DOMAIN_DEFAULT (CYCLONEDDS_URI's domain)
  std::string server_id = "kerfd";
  bool ros2 = true;  // rt/tf and rt/kerf/<tool>/pose
};

struct ServerStatusOut {
  std::string server_id;
  std::string version;
  uint32_t num_beams = 0;
  bool mapping_busy = false;
  std::vector<ToolSnapshot> tools;
  LoadReport load;  // one ToolLoad per tool, same order
};

class ServiceDds {
 public:
  ServiceDds();
  ~ServiceDds();
  ServiceDds(const ServiceDds&) = delete;
  ServiceDds& operator=(const ServiceDds&) = delete;

  // Creates the participant and every writer/reader; `tool_ids` get their
  // ROS 2 pose topics. Errors name the entity.
  Status Open(const ServiceDdsOptions& options, const std::vector<std::string>& tool_ids);
  void Close();

  // Each returns the publish time written into the sample (Unix s).
  double PublishPose(const PoseOut& pose);
  Status PublishMesh(const BeamRecord& record);  // kerf/beam_mesh (+ kerf/beam_info)
  Status PublishStatus(const ServerStatusOut& status);
  Status PublishReply(const ReplyMsg& reply);
  // Renews the status writer's liveliness (between status samples).
  void AssertAlive();

  // Waits up to `timeout_ms` for requests and takes them all.
  std::vector<RequestMsg> TakeRequests(int timeout_ms);
  // Wakes a TakeRequests() waiter (on shutdown).
  void Wake();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace kerf::service
