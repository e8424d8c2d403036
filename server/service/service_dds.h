// The server's DDS side: one participant, a writer per Kerf topic (and the
// ROS 2 ones), the request reader. Converts Kerf's C++ values to the
// generated C types; knows nothing of tools' threads or the store.
#pragma once

#include <functional>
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

  // Told every sample right after its DDS write: the DDS topic name, the
  // generated type descriptor (a `const dds_topic_descriptor_t*`, opaque
  // here) and the sample as written. kerfd's recorder (server/record)
  // serializes what went out. Runs on the publishing thread: must return at once.
  using SampleTap = std::function<void(const char* topic, const void* type, const void* sample)>;
  void SetSampleTap(SampleTap tap) { tap_ = std::move(tap); }  // before Open()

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
  SampleTap tap_;
};

}  // namespace kerf::service
