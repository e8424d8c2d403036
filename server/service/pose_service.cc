#include "server/service/pose_service.h"

#include <chrono>

#include "idl/wire.h"

namespace kerf::service {

PoseService::PoseService(PoseServiceOptions options, std::shared_ptr<BeamCatalog> catalog,
                         std::shared_ptr<MappingBackend> mapping, LogFn log)
    : options_(std::move(options)),
      catalog_(std::move(catalog)),
      mapping_(std::move(mapping)),
      log_(std::move(log)) {}

PoseService::~PoseService() { Stop(); }

void PoseService::Log(int level, const std::string& message) const {
  if (log_) log_(level, message);
}

Status PoseService::AddTool(ToolSpec spec) {
  if (running_)
    return Status::Error("tool '" + spec.session.tool_id + "': service already started");
  const std::string id = spec.session.tool_id;
  if (!IsValidId(id))
    return Status::Error("tool_id '" + id + "' is not a valid id ([A-Za-z0-9_.-])");
  if (tools_.count(id)) return Status::Error("tool_id '" + id + "' is configured twice");
  if (!spec.source || !spec.tracker)
    return Status::Error("tool '" + id + "': no source or tracker");
  auto identify =
      [this](const std::vector<int>& ids) -> std::optional<std::pair<std::string, uint32_t>> {
    std::optional<std::string> beam = catalog_->Identify(ids, 1);
    if (!beam) return std::nullopt;
    std::optional<BeamRecord> r = catalog_->Get(*beam);
    if (!r) return std::nullopt;
    return std::make_pair(r->beam_id, r->map_version);
  };
  auto publish = [this](const PoseOut& pose) {
    const double published_at = dds_.PublishPose(pose);
    for (ServiceObserver* o : observers_) o->OnPose(pose, published_at);
    return published_at;
  };
  // A tool configured with a beam names that beam's current version from its
  // first pose (not 0 until a relocalize request).
  if (!spec.session.initial_beam.empty() && spec.session.initial_beam != "auto") {
    if (std::optional<BeamRecord> r = catalog_->Get(spec.session.initial_beam)) {
      spec.session.initial_version = r->map_version;
    }
  }
  tools_[id] = std::make_unique<ToolSession>(std::move(spec.session), std::move(spec.source),
                                             std::move(spec.tracker), publish, identify, log_);
  return Status::Ok();
}

void PoseService::AddObserver(ServiceObserver* observer) {
  if (!running_ && observer) observers_.push_back(observer);
}

Status PoseService::PublishMesh(const BeamRecord& record) {
  Status s = dds_.PublishMesh(record);
  for (ServiceObserver* o : observers_) o->OnMesh(record);
  return s;
}

Status PoseService::Start() {
  if (running_) return Status::Ok();
  std::vector<std::string> ids;
  for (const auto& [id, tool] : tools_) ids.push_back(id);
  KERF_RETURN_IF_ERROR(dds_.Open(options_.dds, ids).WithContext("kerfd DDS"));
  for (const BeamRecord& r : catalog_->List()) {
    Status s = PublishMesh(r);
    if (!s.ok()) Log(4, s.message());
  }
  stop_ = false;
  running_ = true;
  for (auto& [id, tool] : tools_) tool->Start();
  request_thread_ = std::thread([this] { RequestLoop(); });
  status_thread_ = std::thread([this] { StatusLoop(); });
  mapping_thread_ = std::thread([this] { MappingLoop(); });
  Log(6, "serving " + std::to_string(tools_.size()) + " tools, " +
             std::to_string(catalog_->List().size()) + " beams");
  return Status::Ok();
}

void PoseService::Stop() {
  if (!running_.exchange(false)) return;
  stop_ = true;
  dds_.Wake();
  wait_cv_.notify_all();
  jobs_cv_.notify_all();
  for (auto& [id, tool] : tools_) tool->Stop();
  if (request_thread_.joinable()) request_thread_.join();
  if (status_thread_.joinable()) status_thread_.join();
  if (mapping_thread_.joinable()) mapping_thread_.join();
  dds_.Close();
  Log(6, "stopped");
}

void PoseService::Reply(const ReplyMsg& reply) {
  if (reply.code != ReplyCode::kOk) {
    Log(5, "request " + std::to_string(reply.request_id) + " from " + reply.client_id + ": " +
               ToString(reply.code) + ": " + reply.message);
  }
  Status s = dds_.PublishReply(reply);
  if (!s.ok()) Log(3, s.message());
  for (ServiceObserver* o : observers_) o->OnReply(reply);
}

void PoseService::RequestLoop() {
  while (!stop_) {
    for (const RequestMsg& r : dds_.TakeRequests(200)) {
      std::optional<ReplyMsg> reply = Handle(r);
      if (reply) Reply(*reply);
    }
  }
}

std::optional<ReplyMsg> PoseService::Handle(const RequestMsg& r) {
  std::lock_guard<std::mutex> lock(handle_mutex_);
  Status valid = ValidateRequest(r);
  if (!valid.ok()) return ReplyTo(r, ReplyCode::kMalformed, valid.message());
  const auto kind = static_cast<RequestKind>(r.kind);

  ToolSession* tool = nullptr;
  if (kind == RequestKind::kRelocalize || kind == RequestKind::kStartMapping ||
      kind == RequestKind::kFinishMapping) {
    auto it = tools_.find(r.tool_id);
    if (it == tools_.end()) {
      std::string known;
      for (const auto& [id, t] : tools_) known += (known.empty() ? "" : ", ") + id;
      return ReplyTo(r, ReplyCode::kUnknownTool,
                     "unknown tool '" + r.tool_id + "' (this server has: " + known + ")");
    }
    tool = it->second.get();
  }

  switch (kind) {
    case RequestKind::kListBeams: {
      ReplyMsg reply = ReplyTo(r, ReplyCode::kOk, "");
      reply.beams = catalog_->List();
      // Meshes stay shared pointers: the reply carries only their sizes.
      reply.message = std::to_string(reply.beams.size()) + " beams";
      return reply;
    }
    case RequestKind::kGetMesh: {
      std::optional<BeamRecord> b = catalog_->Get(r.beam_id);
      if (!b) return ReplyTo(r, ReplyCode::kUnknownBeam, "unknown beam '" + r.beam_id + "'");
      if (!b->mesh) {
        return ReplyTo(r, ReplyCode::kNotAvailable, "beam '" + r.beam_id + "' has no mesh yet");
      }
      Status s = PublishMesh(*b);
      if (!s.ok()) return ReplyTo(r, ReplyCode::kFailed, s.message());
      ReplyMsg reply = ReplyTo(r, ReplyCode::kOk, "mesh published on kerf/beam_mesh");
      reply.map_version = b->map_version;
      return reply;
    }
    case RequestKind::kRelocalize: {
      uint32_t version = 0;
      if (r.beam_id != "auto") {
        std::optional<BeamRecord> b = catalog_->Get(r.beam_id);
        if (!b) return ReplyTo(r, ReplyCode::kUnknownBeam, "unknown beam '" + r.beam_id + "'");
        version = b->map_version;
      }
      Status s = tool->Relocalize(r.beam_id, version);
      if (!s.ok()) return ReplyTo(r, ReplyCode::kBusy, s.message());
      ReplyMsg reply = ReplyTo(r, ReplyCode::kOk,
                               r.beam_id == "auto" ? "identifying the beam from the tags seen"
                                                   : "relocalizing against " + r.beam_id);
      reply.map_version = version;
      return reply;
    }
    case RequestKind::kStartMapping: {
      if (!mapping_) {
        return ReplyTo(r, ReplyCode::kNotAvailable, "mapping is not available in this server");
      }
      if (tool->mapping()) {
        return ReplyTo(r, ReplyCode::kBusy, "tool '" + r.tool_id + "' is already mapping");
      }
      std::optional<BeamRecord> existing = catalog_->Get(r.beam_id);
      std::unique_ptr<MappingSession> session;
      Status s = mapping_->Start(r.tool_id, r.beam_id, existing ? &*existing : nullptr, &session);
      if (!s.ok()) return ReplyTo(r, ReplyCode::kFailed, s.message());
      s = tool->BeginMapping(std::move(session), r.beam_id);
      if (!s.ok()) return ReplyTo(r, ReplyCode::kBusy, s.message());
      return ReplyTo(r, ReplyCode::kOk, "mapping beam '" + r.beam_id + "' with " + r.tool_id);
    }
    case RequestKind::kFinishMapping: {
      if (!mapping_) {
        return ReplyTo(r, ReplyCode::kNotAvailable, "mapping is not available in this server");
      }
      if (!tool->mapping()) {
        return ReplyTo(r, ReplyCode::kFailed, "tool '" + r.tool_id + "' is not mapping");
      }
      if (mapping_busy_) {
        return ReplyTo(r, ReplyCode::kBusy, "the mapping worker is finishing another map");
      }
      // Global BA + reconstruction take seconds: run on the mapping worker
      // and reply from there; tracking of other tools goes on meanwhile.
      mapping_busy_ = true;
      {
        std::lock_guard<std::mutex> lock(jobs_mutex_);
        jobs_.push_back([this, r, tool] { Reply(FinishMapping(r, tool)); });
      }
      jobs_cv_.notify_one();
      return std::nullopt;
    }
  }
  return ReplyTo(r, ReplyCode::kMalformed, "unhandled request kind");
}

ReplyMsg PoseService::FinishMapping(const RequestMsg& r, ToolSession* tool) {
  std::string beam_id;
  std::unique_ptr<MappingSession> session = tool->TakeMapping(&beam_id);
  ReplyMsg reply;
  if (!session) {
    reply = ReplyTo(r, ReplyCode::kFailed, "tool '" + r.tool_id + "' is not mapping");
  } else {
    BeamRecord record;
    record.beam_id = beam_id;
    FinishMappingOptions options;
    options.replace_current = (r.flags & kRequestFlagReplaceCurrent) != 0;
    FinishMappingResult result;
    Status s;
    try {  // the mapping worker must survive whatever the map's BA throws
      s = session->Finish(options, &record, &result);
    } catch (const std::exception& e) {
      s = Status::Error(std::string("mapping threw: ") + e.what());
    }
    record.beam_id = beam_id;
    // A version that did not become current is history: the catalogue (what
    // tools track, "auto" identifies and clients see) keeps the current one.
    BeamRecord stored = record;
    if (s.ok() && result.made_current) {
      s = catalog_->Put(record, &stored);
      if (s.ok()) s = PublishMesh(stored);
    }
    if (!s.ok()) {
      reply =
          ReplyTo(r, ReplyCode::kFailed, "finishing the map of '" + beam_id + "': " + s.message());
    } else {
      // The map is stored even when its mesh failed or it did not become
      // current: still OK, and the reply says which (message, mesh_error,
      // made_current, current_reason) - not only the store's report.
      // The catalogue numbers the version when the backend did not store it.
      const uint32_t version = result.made_current ? stored.map_version : record.map_version;
      std::string message = "stored '" + beam_id + "' version " + std::to_string(version) + " (" +
                            std::to_string(result.frames_mapped) + " of " +
                            std::to_string(result.frames_received) + " frames mapped)";
      if (!result.mesh_error.empty()) {
        message += " without a mesh: reconstruction failed: " + result.mesh_error;
      }
      message += "; " + result.current_reason;
      reply = ReplyTo(r, ReplyCode::kOk, message);
      reply.mesh_error = result.mesh_error;
      reply.beam_id = beam_id;
      reply.map_version = version;
      reply.made_current = result.made_current;
      reply.current_version = result.made_current ? version : result.current_version;
      reply.current_reason = result.current_reason;
      reply.tags = result.tags;
      reply.previous_tags = result.previous_tags;
      reply.residual_rms_px = result.residual_rms_px;
      reply.previous_residual_rms_px = result.previous_residual_rms_px;
      reply.reconstructed = result.reconstructed;
      reply.previous_reconstructed = result.previous_reconstructed;
      reply.coverage = result.coverage;
      // The tool tracks the beam's current version (the new one, or the
      // better one that stayed current).
      std::optional<BeamRecord> current = catalog_->Get(beam_id);
      Status rs = current ? tool->Relocalize(beam_id, current->map_version)
                          : Status::Error("beam '" + beam_id + "' is not in the catalogue");
      if (!rs.ok()) Log(4, rs.message());
    }
  }
  mapping_busy_ = false;
  return reply;
}

void PoseService::MappingLoop() {
  // Finishing a map (global BA, mesh) runs below the tool pipelines, like
  // the mapping sessions' workers (thread_priority.h).
  const Status priority = SetCurrentThreadPriority(options_.mapping_priority);
  if (!priority.ok()) Log(4, "mapping worker: " + priority.message());
  while (true) {
    std::function<void()> job;
    {
      std::unique_lock<std::mutex> lock(jobs_mutex_);
      jobs_cv_.wait(lock, [&] { return stop_ || !jobs_.empty(); });
      if (stop_) return;  // an unfinished map is abandoned on shutdown
      job = std::move(jobs_.front());
      jobs_.pop_front();
    }
    job();
  }
}

std::vector<ToolSnapshot> PoseService::Snapshots() const {
  std::vector<ToolSnapshot> out;
  for (const auto& [id, tool] : tools_) out.push_back(tool->Snapshot());
  return out;
}

void PoseService::StatusLoop() {
  std::vector<ToolSnapshot> previous;
  bool was_overloaded = false;
  while (!stop_) {
    ServerStatusOut st;
    st.server_id = options_.dds.server_id;
    st.version = options_.version;
    st.num_beams = static_cast<uint32_t>(catalog_->List().size());
    st.mapping_busy = mapping_busy_;
    st.tools = Snapshots();
    st.load = AssessLoad(LoadReportOptions(), st.tools, previous);
    previous = st.tools;
    // Said in the log too, when it starts and ends (not every second).
    if (st.load.overloaded != was_overloaded) {
      Log(st.load.overloaded ? 4 : 5,
          st.load.overloaded ? st.load.message : "the tools keep up with their rates again");
      was_overloaded = st.load.overloaded;
    }
    Status s = dds_.PublishStatus(st);
    if (!s.ok()) Log(4, s.message());
    for (ServiceObserver* o : observers_) o->OnStatus(st);
    // Between samples, keep the liveliness lease renewed (a long status
    // period must not look like a dead server).
    const auto next = std::chrono::steady_clock::now() +
                      std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                          std::chrono::duration<double>(options_.status_period_s));
    std::unique_lock<std::mutex> lock(wait_mutex_);
    while (!stop_ && std::chrono::steady_clock::now() < next) {
      const auto until = std::min(
          next, std::chrono::steady_clock::now() + std::chrono::nanoseconds(wire::kStatusAssertNs));
      wait_cv_.wait_until(lock, until, [&] { return stop_.load(); });
      if (!stop_ && std::chrono::steady_clock::now() < next) dds_.AssertAlive();
    }
  }
}

}  // namespace kerf::service
