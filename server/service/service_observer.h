// In-process listeners of what the service publishes (the web view): every
// pose, mesh, reply and status, alongside DDS. Called on the service's own
// threads (a tool's pipeline thread for poses), so an observer must return at
// once: copy or reference what it needs and do its work elsewhere.
#pragma once

#include "server/service/beam_catalog.h"
#include "server/service/requests.h"
#include "server/service/service_dds.h"
#include "server/service/tool_session.h"

namespace kerf::service {

class ServiceObserver {
 public:
  virtual ~ServiceObserver() = default;
  // After the DDS write; `publish_time` is the one in the DDS sample.
  // pose.image is the tracked frame for image tools (null otherwise).
  virtual void OnPose(const PoseOut& /*pose*/, double /*publish_time*/) {}
  // A beam's mesh was published (at start, after mapping, on get-mesh).
  virtual void OnMesh(const BeamRecord& /*beam*/) {}
  // Every reply the service writes (the web view keeps those it asked for).
  virtual void OnReply(const ReplyMsg& /*reply*/) {}
  // Every status sample (about once a second).
  virtual void OnStatus(const ServerStatusOut& /*status*/) {}
};

}  // namespace kerf::service
