// kerf::Client over Cyclone DDS's C API. Readers deliver through listeners
// (lowest latency: the callback runs on the receive thread); one worker
// thread sends requests once a server matches and expires their deadlines.
#include "client-sdk/client.h"

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <map>
#include <mutex>
#include <random>
#include <thread>

#include "client-sdk/predict.h"
#include "idl/wire.h"
#include "kerf.h"

namespace kerf::client {
namespace {

using Steady = std::chrono::steady_clock;

std::string MakeClientId() {
  char host[64] = "host";
  gethostname(host, sizeof(host) - 1);
  std::random_device rd;
  std::mt19937_64 rng((static_cast<uint64_t>(rd()) << 32) ^ rd() ^
                      static_cast<uint64_t>(Steady::now().time_since_epoch().count()));
  char buf[160];
  std::snprintf(buf, sizeof(buf), "%s-%d-%016llx", host, static_cast<int>(getpid()),
                static_cast<unsigned long long>(rng()));
  return buf;
}

std::string S(const char* s) { return s ? std::string(s) : std::string(); }
double T(const kerf_Time& t) { return wire::ToSeconds(t.sec, t.nanosec); }

BeamInfo ToInfo(const kerf_BeamInfo& s) {
  BeamInfo b;
  b.beam_id = S(s.beam_id);
  b.map_version = s.map_version;
  b.family = S(s.family);
  b.tag_size = s.tag_size;
  b.num_markers = s.num_markers;
  b.num_vertices = s.num_vertices;
  b.num_triangles = s.num_triangles;
  b.updated = T(s.updated);
  return b;
}

struct Pending {
  int32_t kind = 0;
  std::string tool_id;
  std::string beam_id;
  Steady::time_point deadline;
  bool sent = false;
  bool awaiting_mesh = false;
  // A finish mapping's reply came before its kerf/mapping_result: resolved
  // when that arrives, or without it at result_deadline (a protocol 2 kerfd
  // sends none; its reply message says the decision).
  bool awaiting_result = false;
  Steady::time_point result_deadline;
  RequestResult result;
  std::promise<RequestResult> promise;
};

class ClientImpl final : public Client {
 public:
  ~ClientImpl() override {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    cv_.notify_all();
    if (worker_.joinable()) worker_.join();
    // Deleting the participant first stops the listeners before members die.
    participant_.Reset();
    std::lock_guard<std::mutex> lock(mutex_);
    for (auto& [id, p] : pending_) {
      p.result = Fail(RequestResult::kTimeout, "client destroyed before the reply");
      p.promise.set_value(p.result);
    }
  }

  bool Init(const ClientOptions& options, std::string* error) {
    options_ = options;
    client_id_ = options.client_id.empty() ? MakeClientId() : options.client_id;
    const dds_domainid_t domain =
        options.domain_id < 0 ? DDS_DOMAIN_DEFAULT : static_cast<dds_domainid_t>(options.domain_id);
    const dds_entity_t p = dds_create_participant(domain, nullptr, nullptr);
    if (p < 0) {
      *error = wire::DdsError("dds_create_participant", p);
      return false;
    }
    participant_ = wire::Entity(p);
    using wire::Endpoint;
    request_writer_ = wire::CreateWriter(p, &kerf_Request_desc, wire::kRequestTopic,
                                         wire::RequestQos(Endpoint::kWriter), error);
    if (request_writer_ <= 0) return false;

    auto make_listener = [this](void (*fn)(dds_entity_t, void*)) {
      dds_listener_t* l = dds_create_listener(this);
      dds_lset_data_available(l, fn);
      return l;
    };
    struct Spec {
      const dds_topic_descriptor_t* type;
      const char* topic;
      dds_qos_t* qos;
      void (*fn)(dds_entity_t, void*);
      dds_entity_t* out;
    };
    const Spec specs[] = {
        {&kerf_ToolPose_desc, wire::kToolPoseTopic, wire::ToolPoseQos(Endpoint::kReader),
         [](dds_entity_t r, void* a) { static_cast<ClientImpl*>(a)->OnPoseData(r); },
         &pose_reader_},
        {&kerf_BeamMesh_desc, wire::kBeamMeshTopic, wire::BeamMeshQos(Endpoint::kReader),
         [](dds_entity_t r, void* a) { static_cast<ClientImpl*>(a)->OnMeshData(r); },
         &mesh_reader_},
        {&kerf_BeamInfo_desc, wire::kBeamInfoTopic, wire::BeamInfoQos(Endpoint::kReader),
         [](dds_entity_t r, void* a) { static_cast<ClientImpl*>(a)->OnInfoData(r); },
         &info_reader_},
        {&kerf_Reply_desc, wire::kReplyTopic, wire::ReplyQos(Endpoint::kReader),
         [](dds_entity_t r, void* a) { static_cast<ClientImpl*>(a)->OnReplyData(r); },
         &reply_reader_},
        {&kerf_ServerStatus_desc, wire::kStatusTopic, wire::StatusQos(Endpoint::kReader),
         [](dds_entity_t r, void* a) { static_cast<ClientImpl*>(a)->OnStatusData(r); },
         &status_reader_},
        {&kerf_LoadStatus_desc, wire::kLoadTopic, wire::BeamInfoQos(Endpoint::kReader),
         [](dds_entity_t r, void* a) { static_cast<ClientImpl*>(a)->OnLoadData(r); },
         &load_reader_},
        {&kerf_MappingResult_desc, wire::kMappingResultTopic, wire::ReplyQos(Endpoint::kReader),
         [](dds_entity_t r, void* a) { static_cast<ClientImpl*>(a)->OnMappingResultData(r); },
         &result_reader_},
    };
    for (const Spec& s : specs) {
      dds_listener_t* l = make_listener(s.fn);
      if (s.out == &status_reader_) {
        dds_lset_liveliness_changed(
            l, [](dds_entity_t, const dds_liveliness_changed_status_t st, void* a) {
              static_cast<ClientImpl*>(a)->alive_count_ = static_cast<int>(st.alive_count);
            });
      }
      *s.out = wire::CreateReader(p, s.type, s.topic, s.qos, error, l);
      dds_delete_listener(l);
      if (*s.out <= 0) return false;
    }
    worker_ = std::thread([this] { WorkerLoop(); });
    return true;
  }

  const std::string& client_id() const override { return client_id_; }

  // ---- poses ----
  int OnPose(const std::string& tool_id, PoseCallback callback) override {
    std::lock_guard<std::mutex> lock(callbacks_mutex_);
    const int id = next_callback_++;
    pose_callbacks_[id] = {tool_id, std::make_shared<PoseCallback>(std::move(callback))};
    return id;
  }
  void RemoveCallback(int id) override {
    std::lock_guard<std::mutex> lock(callbacks_mutex_);
    pose_callbacks_.erase(id);
    mesh_callbacks_.erase(id);
  }
  std::optional<ToolPose> Latest(const std::string& tool_id) const override {
    std::lock_guard<std::mutex> lock(data_mutex_);
    auto it = tools_.find(tool_id);
    if (it == tools_.end()) return std::nullopt;
    return it->second.latest;
  }
  std::vector<std::string> Tools() const override {
    std::lock_guard<std::mutex> lock(data_mutex_);
    std::vector<std::string> out;
    for (const auto& [id, t] : tools_) out.push_back(id);
    return out;
  }
  std::optional<ToolPose> Predict(const std::string& tool_id, double unix_time) const override {
    std::lock_guard<std::mutex> lock(data_mutex_);
    auto it = tools_.find(tool_id);
    if (it == tools_.end()) return std::nullopt;
    const ToolTrack& t = it->second;
    if (t.latest.state != TrackingState::kOk || t.num_ok < 2) {
      ToolPose out = t.latest;
      if (t.latest.state == TrackingState::kOk) out.exposure_time = unix_time;
      return out;
    }
    return PredictConstantVelocity(t.previous_ok, t.latest, unix_time,
                                   options_.max_extrapolation_s);
  }

  // ---- beams ----
  std::optional<BeamMesh> Mesh(const std::string& beam_id) const override {
    std::lock_guard<std::mutex> lock(data_mutex_);
    auto it = meshes_.find(beam_id);
    if (it == meshes_.end()) return std::nullopt;
    return *it->second;
  }
  std::vector<std::string> MeshIds() const override {
    std::lock_guard<std::mutex> lock(data_mutex_);
    std::vector<std::string> out;
    for (const auto& [id, m] : meshes_) out.push_back(id);
    return out;
  }
  int OnMesh(MeshCallback callback) override {
    std::lock_guard<std::mutex> lock(callbacks_mutex_);
    const int id = next_callback_++;
    mesh_callbacks_[id] = std::make_shared<MeshCallback>(std::move(callback));
    return id;
  }
  std::vector<BeamInfo> Beams() const override {
    std::lock_guard<std::mutex> lock(data_mutex_);
    std::vector<BeamInfo> out;
    for (const auto& [id, b] : infos_) out.push_back(b);
    return out;
  }

  // ---- requests ----
  std::future<RequestResult> ListBeams(double timeout_s) override {
    return SendRaw(kerf_REQUEST_LIST_BEAMS, "", "", timeout_s);
  }
  std::future<RequestResult> Relocalize(const std::string& tool_id, const std::string& beam_id,
                                        double timeout_s) override {
    return SendRaw(kerf_REQUEST_RELOCALIZE, tool_id, beam_id, timeout_s);
  }
  std::future<RequestResult> StartMapping(const std::string& tool_id, const std::string& beam_id,
                                          double timeout_s) override {
    return SendRaw(kerf_REQUEST_START_MAPPING, tool_id, beam_id, timeout_s);
  }
  std::future<RequestResult> FinishMapping(const std::string& tool_id, double timeout_s,
                                           bool replace_current) override {
    return SendRaw(
        replace_current ? kerf_REQUEST_FINISH_MAPPING_REPLACE : kerf_REQUEST_FINISH_MAPPING,
        tool_id, "", timeout_s < 0 ? options_.finish_mapping_timeout_s : timeout_s);
  }
  std::future<RequestResult> GetMesh(const std::string& beam_id, double timeout_s) override {
    return SendRaw(kerf_REQUEST_GET_MESH, "", beam_id, timeout_s);
  }
  std::future<RequestResult> SendRaw(int32_t kind, const std::string& tool_id,
                                     const std::string& beam_id, double timeout_s) override {
    if (timeout_s < 0) timeout_s = options_.request_timeout_s;
    std::lock_guard<std::mutex> lock(mutex_);
    const uint64_t id = ++next_request_;
    Pending& p = pending_[id];
    p.kind = kind;
    p.tool_id = tool_id;
    p.beam_id = beam_id;
    p.deadline = Steady::now() + std::chrono::duration_cast<Steady::duration>(
                                     std::chrono::duration<double>(timeout_s));
    std::future<RequestResult> f = p.promise.get_future();
    cv_.notify_all();
    return f;
  }

  // ---- server ----
  std::optional<ServerStatus> Status() const override {
    std::lock_guard<std::mutex> lock(data_mutex_);
    if (!status_) return status_;
    ServerStatus st = *status_;
    // The load report of the same server (kerf/load, protocol 3): left at
    // its defaults when the server sends none.
    auto it = loads_.find(st.server_id);
    if (it != loads_.end()) MergeLoad(it->second, &st);
    return st;
  }
  bool ServerAlive() const override { return alive_count_ > 0; }
  bool WaitForServer(double timeout_s) override {
    const auto deadline = Steady::now() + std::chrono::duration_cast<Steady::duration>(
                                              std::chrono::duration<double>(timeout_s));
    while (Steady::now() < deadline) {
      if (ServerAlive() && RequestMatched()) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return ServerAlive() && RequestMatched();
  }

 private:
  struct ToolTrack {
    ToolPose latest;
    ToolPose previous_ok;
    int num_ok = 0;
  };

  static RequestResult Fail(int32_t code, std::string message) {
    RequestResult r;
    r.ok = false;
    r.code = code;
    r.message = std::move(message);
    return r;
  }

  bool RequestMatched() const {
    dds_publication_matched_status_t st{};
    if (dds_get_publication_matched_status(request_writer_, &st) < 0) return false;
    return st.current_count > 0;
  }

  void WorkerLoop() {
    std::unique_lock<std::mutex> lock(mutex_);
    while (!stop_) {
      const bool matched = RequestMatched();
      const auto now = Steady::now();
      for (auto it = pending_.begin(); it != pending_.end();) {
        Pending& p = it->second;
        if (!p.sent && matched) {
          kerf_Request s{};
          s.client_id = const_cast<char*>(client_id_.c_str());
          s.request_id = it->first;
          s.kind = p.kind;
          s.tool_id = const_cast<char*>(p.tool_id.c_str());
          s.beam_id = const_cast<char*>(p.beam_id.c_str());
          const dds_return_t rc = dds_write(request_writer_, &s);
          if (rc >= 0) p.sent = true;
        }
        if (p.awaiting_result && now >= p.result_deadline) {
          p.promise.set_value(p.result);
          it = pending_.erase(it);
          continue;
        }
        if (p.awaiting_mesh && MeshAtLeast(p.result.beam_id, p.result.map_version)) {
          p.promise.set_value(p.result);
          it = pending_.erase(it);
          continue;
        }
        if (now >= p.deadline) {
          if (p.awaiting_mesh) {
            p.result = Fail(RequestResult::kTimeout,
                            "the server published mesh '" + p.result.beam_id + "' version " +
                                std::to_string(p.result.map_version) +
                                " but it did not arrive before the timeout");
          } else if (!p.sent) {
            p.result = Fail(RequestResult::kNoServer,
                            "no kerfd server matched on the DDS domain before the timeout");
          } else {
            p.result = Fail(RequestResult::kTimeout, "no reply from kerfd before the timeout");
          }
          p.promise.set_value(p.result);
          decisions_.erase(it->first);
          it = pending_.erase(it);
          continue;
        }
        ++it;
      }
      cv_.wait_for(lock, std::chrono::milliseconds(matched ? 20 : 5));
    }
  }

  bool MeshAtLeast(const std::string& beam_id, uint32_t version) const {
    std::lock_guard<std::mutex> lock(data_mutex_);
    auto it = meshes_.find(beam_id);
    return it != meshes_.end() && it->second->map_version >= version;
  }

  template <typename Fn>
  void TakeAll(dds_entity_t reader, Fn&& fn) {
    constexpr int kBatch = 8;
    void* samples[kBatch] = {};
    dds_sample_info_t infos[kBatch];
    while (true) {
      const dds_return_t n = dds_take(reader, samples, infos, kBatch, kBatch);
      if (n <= 0) break;
      for (int i = 0; i < n; ++i) {
        if (infos[i].valid_data) fn(samples[i]);
      }
      dds_return_loan(reader, samples, n);
      if (n < kBatch) break;
    }
  }

  void OnPoseData(dds_entity_t reader) {
    TakeAll(reader, [this](void* v) {
      const auto* s = static_cast<const kerf_ToolPose*>(v);
      ToolPose p;
      p.receive_time = wire::NowUnixSeconds();
      p.tool_id = S(s->tool_id);
      p.beam_id = S(s->beam_id);
      p.map_version = s->map_version;
      p.frame_seq = s->frame_seq;
      p.exposure_time = T(s->exposure_time);
      p.publish_time = T(s->publish_time);
      for (int i = 0; i < 3; ++i) p.position[i] = s->position[i];
      for (int i = 0; i < 4; ++i) p.orientation[i] = s->orientation[i];
      for (int i = 0; i < 36; ++i) p.covariance[i] = s->covariance[i];
      p.markers_used = s->markers_used;
      p.reprojection_rms_px = s->reprojection_rms_px;
      p.state = static_cast<TrackingState>(s->state);
      {
        std::lock_guard<std::mutex> lock(data_mutex_);
        ToolTrack& t = tools_[p.tool_id];
        if (p.state == TrackingState::kOk) {
          const bool continues = t.latest.state == TrackingState::kOk &&
                                 t.latest.beam_id == p.beam_id &&
                                 t.latest.exposure_time < p.exposure_time;
          if (continues) {
            t.previous_ok = t.latest;
            t.num_ok = std::min(t.num_ok + 1, 2);
          } else {
            t.num_ok = 1;
          }
        } else {
          t.num_ok = 0;
        }
        t.latest = p;
      }
      std::vector<std::shared_ptr<PoseCallback>> cbs;
      {
        std::lock_guard<std::mutex> lock(callbacks_mutex_);
        for (const auto& [id, c] : pose_callbacks_) {
          if (c.first.empty() || c.first == p.tool_id) cbs.push_back(c.second);
        }
      }
      for (const auto& cb : cbs) (*cb)(p);
    });
  }

  void OnMeshData(dds_entity_t reader) {
    std::vector<std::shared_ptr<const BeamMesh>> arrived;
    TakeAll(reader, [&](void* v) {
      const auto* s = static_cast<const kerf_BeamMesh*>(v);
      auto m = std::make_shared<BeamMesh>();
      m->beam_id = S(s->beam_id);
      m->map_version = s->map_version;
      m->vertices.assign(s->vertices._buffer, s->vertices._buffer + s->vertices._length);
      m->triangles.assign(s->triangles._buffer, s->triangles._buffer + s->triangles._length);
      m->receive_time = wire::NowUnixSeconds();
      arrived.push_back(m);
    });
    {
      std::lock_guard<std::mutex> lock(data_mutex_);
      for (const auto& m : arrived) meshes_[m->beam_id] = m;
    }
    cv_.notify_all();  // GetMesh futures waiting for a version
    std::vector<std::shared_ptr<MeshCallback>> cbs;
    {
      std::lock_guard<std::mutex> lock(callbacks_mutex_);
      for (const auto& [id, c] : mesh_callbacks_) cbs.push_back(c);
    }
    for (const auto& m : arrived) {
      for (const auto& cb : cbs) (*cb)(*m);
    }
  }

  void OnInfoData(dds_entity_t reader) {
    TakeAll(reader, [&](void* v) {
      BeamInfo b = ToInfo(*static_cast<const kerf_BeamInfo*>(v));
      std::lock_guard<std::mutex> lock(data_mutex_);
      infos_[b.beam_id] = b;
    });
  }

  void OnStatusData(dds_entity_t reader) {
    TakeAll(reader, [&](void* v) {
      const auto* s = static_cast<const kerf_ServerStatus*>(v);
      ServerStatus st;
      st.server_id = S(s->server_id);
      st.version = S(s->version);
      st.stamp = T(s->stamp);
      st.num_beams = s->num_beams;
      st.mapping_busy = s->mapping_busy;
      for (uint32_t i = 0; i < s->tools._length; ++i) {
        const kerf_ToolStatus& t = s->tools._buffer[i];
        ToolStatus o;
        o.tool_id = S(t.tool_id);
        o.camera = S(t.camera);
        o.camera_state = t.camera_state;
        o.camera_message = S(t.camera_message);
        o.state = static_cast<TrackingState>(t.state);
        o.beam_id = S(t.beam_id);
        o.map_version = t.map_version;
        o.fps = t.fps;
        o.latency_p50_ms = t.latency_p50_ms;
        o.latency_p99_ms = t.latency_p99_ms;
        o.frames_captured = t.frames_captured;
        o.frames_published = t.frames_published;
        o.frames_dropped = t.frames_dropped;
        o.camera_reopens = t.camera_reopens;
        st.tools.push_back(std::move(o));
      }
      std::lock_guard<std::mutex> lock(data_mutex_);
      status_ = std::move(st);
    });
  }

  // kerf/load as a ServerStatus carrying only the load fields (merged into
  // the status by Status()).
  void OnLoadData(dds_entity_t reader) {
    TakeAll(reader, [&](void* v) {
      const auto* s = static_cast<const kerf_LoadStatus*>(v);
      ServerStatus load;
      load.server_id = S(s->server_id);
      load.stamp = T(s->stamp);
      for (uint32_t i = 0; i < s->tools._length; ++i) {
        const kerf_ToolLoad& t = s->tools._buffer[i];
        ToolStatus o;
        o.tool_id = S(t.tool_id);
        o.fps_target = t.fps_target;
        o.process_ms_p50 = t.process_ms_p50;
        o.process_ms_p99 = t.process_ms_p99;
        o.cpu_ms_per_frame = t.cpu_ms_per_frame;
        o.overloaded = t.overloaded;
        o.load_message = S(t.load_message);
        load.tools.push_back(std::move(o));
      }
      load.cpu_cores_needed = s->cpu_cores_needed;
      load.cpu_cores = s->cpu_cores;
      load.load_average = s->load_average;
      load.overloaded = s->overloaded;
      load.load_message = S(s->load_message);
      std::lock_guard<std::mutex> lock(data_mutex_);
      loads_[load.server_id] = std::move(load);
    });
  }

  static void MergeLoad(const ServerStatus& load, ServerStatus* st) {
    st->cpu_cores_needed = load.cpu_cores_needed;
    st->cpu_cores = load.cpu_cores;
    st->load_average = load.load_average;
    st->overloaded = load.overloaded;
    st->load_message = load.load_message;
    for (ToolStatus& t : st->tools) {
      for (const ToolStatus& l : load.tools) {
        if (l.tool_id != t.tool_id) continue;
        t.fps_target = l.fps_target;
        t.process_ms_p50 = l.process_ms_p50;
        t.process_ms_p99 = l.process_ms_p99;
        t.cpu_ms_per_frame = l.cpu_ms_per_frame;
        t.overloaded = l.overloaded;
        t.load_message = l.load_message;
      }
    }
  }

  // The current-version decision of a finish mapping (kerf/mapping_result).
  struct MappingDecision {
    bool made_current = false;
    uint32_t current_version = 0;
    std::string current_reason;
    RequestResult::Quality quality, previous_quality;
    double coverage = 0.0;
  };
  static void Apply(const MappingDecision& d, RequestResult* r) {
    r->made_current = d.made_current;
    r->current_version = d.current_version;
    r->current_reason = d.current_reason;
    r->quality = d.quality;
    r->previous_quality = d.previous_quality;
    r->coverage = d.coverage;
  }

  void OnMappingResultData(dds_entity_t reader) {
    TakeAll(reader, [&](void* v) {
      const auto* s = static_cast<const kerf_MappingResult*>(v);
      if (S(s->client_id) != client_id_) return;  // another client's
      MappingDecision d;
      d.made_current = s->made_current;
      d.current_version = s->current_version;
      d.current_reason = S(s->current_reason);
      d.quality = {s->quality.tags, s->quality.residual_rms_px, s->quality.reconstructed};
      d.previous_quality = {s->previous_quality.tags, s->previous_quality.residual_rms_px,
                            s->previous_quality.reconstructed};
      d.coverage = s->coverage;
      std::lock_guard<std::mutex> lock(mutex_);
      auto it = pending_.find(s->request_id);
      if (it == pending_.end()) return;   // already resolved or timed out
      if (!it->second.awaiting_result) {  // before its reply (the usual order)
        decisions_[s->request_id] = std::move(d);
        return;
      }
      Apply(d, &it->second.result);
      it->second.promise.set_value(it->second.result);
      pending_.erase(it);
    });
  }

  void OnReplyData(dds_entity_t reader) {
    TakeAll(reader, [&](void* v) {
      const auto* s = static_cast<const kerf_Reply*>(v);
      if (S(s->client_id) != client_id_) return;  // another client's reply
      RequestResult r;
      r.code = s->code;
      r.ok = s->code == kerf_REPLY_OK;
      r.message = S(s->message);
      r.beam_id = S(s->beam_id);
      r.map_version = s->map_version;
      r.mesh_error = S(s->mesh_error);
      for (uint32_t i = 0; i < s->beams._length; ++i)
        r.beams.push_back(ToInfo(s->beams._buffer[i]));
      std::lock_guard<std::mutex> lock(mutex_);
      auto it = pending_.find(s->request_id);
      if (it == pending_.end()) return;  // already timed out
      if (r.ok && s->kind == kerf_REQUEST_GET_MESH) {
        it->second.result = r;
        it->second.awaiting_mesh = true;  // resolved when the mesh is cached
        cv_.notify_all();
        return;
      }
      if (r.ok && s->kind == kerf_REQUEST_FINISH_MAPPING) {
        auto d = decisions_.find(s->request_id);
        if (d != decisions_.end()) {
          Apply(d->second, &r);
          decisions_.erase(d);
        } else {
          it->second.result = r;
          it->second.awaiting_result = true;
          it->second.result_deadline = Steady::now() + std::chrono::seconds(2);
          return;
        }
      }
      it->second.promise.set_value(std::move(r));
      pending_.erase(it);
    });
  }

  ClientOptions options_;
  std::string client_id_;
  wire::Entity participant_;
  dds_entity_t request_writer_ = 0, pose_reader_ = 0, mesh_reader_ = 0, info_reader_ = 0,
               reply_reader_ = 0, status_reader_ = 0, load_reader_ = 0, result_reader_ = 0;
  std::atomic<int> alive_count_{0};

  std::mutex mutex_;  // requests
  std::condition_variable cv_;
  std::map<uint64_t, Pending> pending_;
  std::map<uint64_t, MappingDecision> decisions_;  // arrived before their reply
  uint64_t next_request_ = 0;
  bool stop_ = false;
  std::thread worker_;

  mutable std::mutex data_mutex_;
  std::map<std::string, ToolTrack> tools_;
  std::map<std::string, std::shared_ptr<const BeamMesh>> meshes_;
  std::map<std::string, BeamInfo> infos_;
  std::optional<ServerStatus> status_;
  std::map<std::string, ServerStatus> loads_;  // kerf/load by server_id

  std::mutex callbacks_mutex_;
  int next_callback_ = 1;
  std::map<int, std::pair<std::string, std::shared_ptr<PoseCallback>>> pose_callbacks_;
  std::map<int, std::shared_ptr<MeshCallback>> mesh_callbacks_;
};

}  // namespace

const char* ToString(TrackingState state) {
  switch (state) {
    case TrackingState::kIdle:
      return "idle";
    case TrackingState::kOk:
      return "ok";
    case TrackingState::kLost:
      return "lost";
    case TrackingState::kRelocalizing:
      return "relocalizing";
    case TrackingState::kMapping:
      return "mapping";
  }
  return "unknown";
}

const char* CameraStateName(int32_t camera_state) {
  switch (camera_state) {
    case kerf_CAMERA_OK:
      return "ok";
    case kerf_CAMERA_OPENING:
      return "opening";
    case kerf_CAMERA_FAULT:
      return "fault";
    case kerf_CAMERA_ENDED:
      return "ended";
  }
  return "unknown";
}

const char* ReplyCodeName(int32_t code) {
  switch (code) {
    case 0:
      return "ok";
    case 1:
      return "malformed";
    case 2:
      return "unknown_tool";
    case 3:
      return "unknown_beam";
    case 4:
      return "busy";
    case 5:
      return "failed";
    case 6:
      return "not_available";
    case RequestResult::kTimeout:
      return "timeout";
    case RequestResult::kNoServer:
      return "no_server";
  }
  return "unknown";
}

double NowUnixSeconds() { return wire::NowUnixSeconds(); }

std::unique_ptr<Client> Client::Create(const ClientOptions& options, std::string* error) {
  auto client = std::make_unique<ClientImpl>();
  std::string local_error;
  if (!client->Init(options, error ? error : &local_error)) return nullptr;
  return client;
}

}  // namespace kerf::client
