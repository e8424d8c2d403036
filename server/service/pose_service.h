// The pose server: tool sessions + the store + mapping, served over DDS.
// kerfd is a thin main around this class; tests run it in-process.
//
//   auto catalog = std::make_shared<InMemoryBeamCatalog>();
//   PoseService service(options, catalog, /*mapping=*/nullptr, log);
//   service.AddTool({...});
//   KERF_RETURN_IF_ERROR(service.Start());
//   ...
//   service.Stop();
#pragma once

#include <atomic>
#include <condition_variable>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "server/service/beam_catalog.h"
#include "server/service/mapping_backend.h"
#include "server/service/requests.h"
#include "server/service/service_dds.h"
#include "server/service/service_observer.h"
#include "server/service/tool_session.h"

namespace kerf::service {

struct PoseServiceOptions {
  ServiceDdsOptions dds;
  double status_period_s = 1.0;  // kerf/status rate
  std::string version = "0.1.0";
  // The thread that finishes maps (global BA, mesh): below the tools
  // (thread_priority.h).
  ThreadPriority mapping_priority{5, true, 0};
};

struct ToolSpec {
  ToolSessionOptions session;
  std::unique_ptr<FrameSource> source;
  std::unique_ptr<FrameTracker> tracker;
};

class PoseService {
 public:
  using LogFn = ToolSession::LogFn;

  // `mapping` may be null: mapping requests then get REPLY_NOT_AVAILABLE.
  PoseService(PoseServiceOptions options, std::shared_ptr<BeamCatalog> catalog,
              std::shared_ptr<MappingBackend> mapping, LogFn log);
  ~PoseService();

  // Before Start(). Tool ids must be valid and unique.
  Status AddTool(ToolSpec spec);
  // Before Start(): also tells `observer` (not owned; outlives Stop()) every
  // pose, mesh, reply and status (service_observer.h).
  void AddObserver(ServiceObserver* observer);
  // Before Start(): every DDS sample the service writes, serialized by the
  // tap's owner (kerfd's recorder; service_dds.h).
  void SetSampleTap(ServiceDds::SampleTap tap) { dds_.SetSampleTap(std::move(tap)); }
  // Opens DDS, publishes every stored beam's mesh, starts the tools and the
  // request, status and mapping threads.
  Status Start();
  // Prompt and idempotent: joins every thread, deletes the participant.
  void Stop();

  // The reply a request gets (synchronous part); finish-mapping replies
  // come later from the mapping worker and this returns nullopt for them.
  // Thread-safe: DDS requests and the web view's come from different threads.
  std::optional<ReplyMsg> Handle(const RequestMsg& request);

  std::vector<ToolSnapshot> Snapshots() const;

 private:
  void RequestLoop();
  void StatusLoop();
  void MappingLoop();
  void Reply(const ReplyMsg& reply);
  ReplyMsg FinishMapping(const RequestMsg& request, ToolSession* tool);
  void Log(int level, const std::string& message) const;

  PoseServiceOptions options_;
  std::shared_ptr<BeamCatalog> catalog_;
  std::shared_ptr<MappingBackend> mapping_;
  LogFn log_;
  ServiceDds dds_;
  std::map<std::string, std::unique_ptr<ToolSession>> tools_;
  std::vector<ServiceObserver*> observers_;
  std::mutex handle_mutex_;                      // one request at a time, whichever client sent it
  Status PublishMesh(const BeamRecord& record);  // DDS + observers

  std::atomic<bool> running_{false};
  std::atomic<bool> stop_{false};
  std::thread request_thread_;
  std::thread status_thread_;
  std::thread mapping_thread_;
  std::mutex wait_mutex_;
  std::condition_variable wait_cv_;

  std::mutex jobs_mutex_;
  std::condition_variable jobs_cv_;
  std::deque<std::function<void()>> jobs_;
  std::atomic<bool> mapping_busy_{false};
};

}  // namespace kerf::service
