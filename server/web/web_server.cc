#include "server/web/web_server.h"

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <filesystem>
#include <map>
#include <mutex>
#include <random>
#include <set>
#include <thread>

#include "server/core/atomic_file.h"
#include "server/web/frame_encoder.h"
#include "server/web/http_transport.h"
#include "server/web/web_auth.h"
#include "server/web/web_connection.h"
#include "server/web/web_hub.h"

namespace kerf::web {

namespace fs = std::filesystem;

namespace {

double NowSeconds() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

bool IsPlainFileName(const std::string& name) {
  if (name.empty() || name[0] == '.') return false;
  for (char c : name) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '.' && c != '_' && c != '-')
      return false;
  }
  return true;
}

// Paths that serve the page itself (the app routes on location.pathname).
bool IsPagePath(const std::string& path) {
  return path == "/" || path == "/3d" || path == "/status" || path.rfind("/ar/", 0) == 0;
}

std::string ContentType(const std::string& file) {
  const std::string ext = fs::path(file).extension().string();
  if (ext == ".html") return "text/html; charset=utf-8";
  if (ext == ".js") return "text/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  if (ext == ".png") return "image/png";
  if (ext == ".svg") return "image/svg+xml";
  if (ext == ".json") return "application/json";
  if (ext == ".ico") return "image/x-icon";
  return "application/octet-stream";
}

// "a=1&token=XYZ" -> "XYZ" for key "token" (tokens need no %-decoding: they
// are URL-safe characters only, web_auth.h).
std::string QueryValue(const std::string& query, const std::string& key) {
  size_t pos = 0;
  while (pos <= query.size()) {
    const size_t amp = std::min(query.find('&', pos), query.size());
    const std::string part = query.substr(pos, amp - pos);
    if (part.rfind(key + "=", 0) == 0) return part.substr(key.size() + 1);
    pos = amp + 1;
  }
  return "";
}

// "a=b; kerf_token=XYZ" -> "XYZ".
std::string CookieValue(const std::string& cookies, const std::string& name) {
  size_t pos = 0;
  while (pos < cookies.size()) {
    const size_t semi = std::min(cookies.find(';', pos), cookies.size());
    std::string part = cookies.substr(pos, semi - pos);
    part.erase(0, part.find_first_not_of(' '));
    if (part.rfind(name + "=", 0) == 0) return part.substr(name.size() + 1);
    pos = semi + 1;
  }
  return "";
}

// Requests run here, not on the I/O thread: start-mapping loads a map, and
// no browser may wait for another's request.
class RequestWorker {
 public:
  using Job = std::function<void()>;
  RequestWorker() : thread_([this] { Loop(); }) {}
  ~RequestWorker() { Stop(); }
  // False when 256 requests wait already (a flood) or the worker stopped.
  bool Submit(Job job) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (stop_ || jobs_.size() >= 256) return false;
      jobs_.push_back(std::move(job));
    }
    cv_.notify_one();
    return true;
  }
  void Stop() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    cv_.notify_all();
    if (thread_.joinable()) thread_.join();
  }

 private:
  void Loop() {
    while (true) {
      Job job;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        cv_.wait(lock, [&] { return stop_ || !jobs_.empty(); });
        if (stop_) return;
        job = std::move(jobs_.front());
        jobs_.pop_front();
      }
      job();
    }
  }
  std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<Job> jobs_;
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace

struct WebServer::Impl : public TransportCallbacks {
  service::WebConfig config;
  WebServerOptions options;
  WebBackend backend;
  LogFn log;
  std::string token;  // "" = none required (loopback without a token file)
  std::string assets_dir;
  std::map<std::string, std::pair<std::string, std::string>> files;  // URL -> (type, body)
  std::string bind_host;
  int bind_port = 0;
  bool tls = false;

  WebHub hub;
  std::vector<ToolInfo> tools;
  std::map<std::string, std::unique_ptr<FrameEncoder>> encoders;
  std::unique_ptr<Transport> transport;
  std::unique_ptr<RequestWorker> requests;
  std::atomic<bool> running{false};
  std::atomic<bool> wake_pending{false};
  std::string client_prefix;
  uint64_t next_client = 1;

  // One entry per open WebSocket. The map is changed on the I/O thread only
  // (under the mutex, which OnReply and OnStatus take to read it).
  struct Entry {
    std::unique_ptr<WebConnection> connection;
    bool idle = false;
    bool tick_armed = false;
    uint64_t acked = 0;  // at the last watchdog round
    std::chrono::steady_clock::time_point last_progress = std::chrono::steady_clock::now();
  };
  std::mutex connections_mutex;
  std::map<ConnectionId, Entry> connections;

  std::mutex beams_mutex;
  std::map<std::string, service::BeamRecord> beams;  // newest version per beam

  void Log(int level, const std::string& m) const {
    if (log) log(level, m);
  }

  std::shared_ptr<const TriangleMesh> Mesh(const std::string& beam, uint32_t version) {
    std::lock_guard<std::mutex> lock(beams_mutex);
    const auto it = beams.find(beam);
    if (it == beams.end()) return nullptr;
    // Version 0: "the store's current one" (a tool configured with a beam id
    // tracks that); otherwise only the exact version's mesh matches the pose.
    if (version != 0 && it->second.map_version != version) return nullptr;
    return it->second.mesh;
  }

  // --- authorisation -------------------------------------------------------
  // *set_cookie when the token came in the query string (the page's later
  // requests then carry the cookie).
  bool Authorized(const HttpRequest& r, bool* set_cookie) const {
    *set_cookie = false;
    if (!HostAllowed(r.host, !token.empty())) return false;
    if (token.empty()) return true;
    if (TokensEqual(BearerToken(r.authorization), token)) return true;
    if (TokensEqual(CookieValue(r.cookie, "kerf_token"), token)) return true;
    if (TokensEqual(QueryValue(r.query, "token"), token)) {
      *set_cookie = true;
      return true;
    }
    return false;
  }

  // --- HTTP ------------------------------------------------------------------
  HttpResponse Http(const HttpRequest& r) override {
    HttpResponse resp;
    resp.headers = {{"Cache-Control", "no-store"}, {"X-Content-Type-Options", "nosniff"}};
    bool set_cookie = false;
    if (!Authorized(r, &set_cookie)) {
      resp.status = 401;  // nothing else: no page, no hint of what is served
      resp.content_type.clear();
      return resp;
    }
    if (r.method != "GET" && r.method != "HEAD") {
      resp.status = 405;
      resp.headers.push_back({"Allow", "GET, HEAD"});
      return resp;
    }
    const std::string path = IsPagePath(r.path) ? "/index.html" : r.path;
    const auto it = files.find(path);
    if (it == files.end()) {
      resp.status = 404;
      resp.body = "not found\n";
      return resp;
    }
    resp.content_type = it->second.first;
    if (r.method == "GET") resp.body = it->second.second;
    resp.headers.push_back({"X-Frame-Options", "DENY"});
    resp.headers.push_back({"Content-Security-Policy",
                            "default-src 'self'; img-src 'self' blob: data:; "
                            "style-src 'self' 'unsafe-inline'; connect-src 'self'"});
    if (set_cookie) {
      resp.headers.push_back({"Set-Cookie", "kerf_token=" + token +
                                                "; Path=/; HttpOnly; SameSite=Strict" +
                                                (tls ? "; Secure" : "")});
    }
    return resp;
  }

  // --- WebSocket (I/O thread) -----------------------------------------------
  bool AcceptSocket(const HttpRequest& r, int* status) override {
    bool set_cookie = false;
    if (!running || r.path != "/ws") {
      *status = 404;
      return false;
    }
    if (!Authorized(r, &set_cookie)) {
      *status = 401;
      return false;
    }
    if (!OriginAllowed(r.origin, r.host)) {
      Log(4, "web: WebSocket from another site's page refused (Origin " + r.origin + ")");
      *status = 403;
      return false;
    }
    std::lock_guard<std::mutex> lock(connections_mutex);
    if (static_cast<int>(connections.size()) >= config.max_clients) {
      Log(4, "web: refusing a WebSocket: " + std::to_string(config.max_clients) +
                 " clients already (web.max_clients)");
      *status = 503;
      return false;
    }
    return true;
  }

  void Opened(ConnectionId id) override {
    std::set<std::string> ar_tools;
    for (const ToolInfo& t : tools) {
      if (t.camera) ar_tools.insert(t.tool_id);
    }
    const std::string client_id = client_prefix + std::to_string(next_client++);
    auto connection = std::make_unique<WebConnection>(
        &hub, ConnectionOptions{}, client_id,
        HelloJson(options.server_id, options.version, client_id, tools, config.ar_fps,
                  config.max_message_bytes),
        std::move(ar_tools), [this](const service::RequestMsg& r) { Submit(r); });
    {
      std::lock_guard<std::mutex> lock(connections_mutex);
      connections[id].connection = std::move(connection);
    }
    Log(6, "web: client " + client_id + " connected");
    Pump(id);
  }

  void Submit(const service::RequestMsg& r) {
    const bool queued = requests->Submit([this, r] {
      std::optional<service::ReplyMsg> reply =
          backend.handle
              ? backend.handle(r)
              : std::optional<service::ReplyMsg>(service::ReplyTo(
                    r, service::ReplyCode::kNotAvailable, "this server does not take requests"));
      if (reply) DeliverReply(*reply);  // finish-mapping replies come through OnReply
    });
    if (!queued) {
      DeliverReply(service::ReplyTo(r, service::ReplyCode::kBusy,
                                    "too many web requests waiting; try again"));
    }
  }

  void DeliverReply(const service::ReplyMsg& reply) {
    std::lock_guard<std::mutex> lock(connections_mutex);
    for (auto& [id, e] : connections) e.connection->PostReply(reply);
  }

  WebConnection* Find(ConnectionId id) {
    std::lock_guard<std::mutex> lock(connections_mutex);
    const auto it = connections.find(id);
    return it == connections.end() ? nullptr : it->second.connection.get();
  }

  void Message(ConnectionId id, bool binary, const std::string& data) override {
    WebConnection* c = Find(id);
    if (!c) return;
    if (!c->OnMessage(binary, data)) {
      CloseFor(id, c, 1008);
      return;
    }
    Pump(id);
  }

  void CloseFor(ConnectionId id, WebConnection* c, int code) {
    Log(5, "web: closing client " + c->client_id() + ": " + c->close_reason());
    // Tell it why when it still reads (best effort, not waited for).
    transport->Send(id, ErrorJson(c->close_reason()), false);
    transport->Close(id, code, c->close_reason().substr(0, 120));
  }

  void Pump(ConnectionId id) {
    WebConnection* c = Find(id);
    if (!c) return;
    Apply(id, c, c->Pump(Sender(id)));
  }

  WebConnection::SendFn Sender(ConnectionId id) {
    return [this, id](const HubMessage& m) { return transport->Send(id, *m.data, m.binary); };
  }

  void Apply(ConnectionId id, WebConnection* c, WebConnection::State state) {
    if (state == WebConnection::State::kClose) {
      CloseFor(id, c, 1011);
      return;
    }
    std::lock_guard<std::mutex> lock(connections_mutex);
    Entry& e = connections[id];
    e.idle = state == WebConnection::State::kIdle;
    if (e.idle && !e.tick_armed) {
      e.tick_armed = true;
      transport->Post([this, id] { TickIfIdle(id); }, 100);
    }
  }

  void TickIfIdle(ConnectionId id) {
    WebConnection* c = nullptr;
    {
      std::lock_guard<std::mutex> lock(connections_mutex);
      const auto it = connections.find(id);
      if (it == connections.end()) return;
      it->second.tick_armed = false;
      if (!it->second.idle) return;
      c = it->second.connection.get();
    }
    Apply(id, c, c->Tick(Sender(id)));
  }

  // The hub changed: pump the idle connections (coalesced into one turn).
  void Wake() {
    if (!running || wake_pending.exchange(true)) return;
    transport->Post([this] {
      wake_pending = false;
      std::vector<ConnectionId> idle;
      {
        std::lock_guard<std::mutex> lock(connections_mutex);
        for (const auto& [id, e] : connections) {
          if (e.idle) idle.push_back(id);
        }
      }
      for (ConnectionId id : idle) Pump(id);
    });
  }

  // Every 0.5 s. Acks prove a browser reads: one that has bytes waiting in
  // kerfd and acked nothing for send_timeout_s, or acked nothing at all for
  // kSilentLimit (ticks keep a live page acking), is dropped.
  void Watchdog() {
    if (!running) return;
    static constexpr std::chrono::seconds kSilentLimit{15};
    const auto now = std::chrono::steady_clock::now();
    std::vector<std::pair<ConnectionId, std::string>> drop;
    {
      std::lock_guard<std::mutex> lock(connections_mutex);
      for (auto& [id, e] : connections) {
        const uint64_t acked = e.connection->messages_acked();
        if (acked != e.acked) {
          e.acked = acked;
          e.last_progress = now;
          continue;
        }
        const auto silent = now - e.last_progress;
        if (transport->Buffered(id) > 0 &&
            silent > std::chrono::duration<double>(config.send_timeout_s)) {
          drop.push_back({id, e.connection->client_id() +
                                  ": it stopped reading (nothing acked for " +
                                  std::to_string(config.send_timeout_s) + " s, bytes waiting)"});
        } else if (silent > kSilentLimit) {
          drop.push_back({id, e.connection->client_id() + ": nothing acked for 15 s"});
        }
      }
    }
    for (const auto& [id, why] : drop) {
      Log(5, "web: dropping client " + why);
      transport->Close(id, 1008, "not reading");
    }
    transport->Post([this] { Watchdog(); }, 500);
  }

  void Closed(ConnectionId id, const std::string& why) override {
    std::unique_ptr<WebConnection> c;
    {
      std::lock_guard<std::mutex> lock(connections_mutex);
      const auto it = connections.find(id);
      if (it == connections.end()) return;
      c = std::move(it->second.connection);
      connections.erase(it);
    }
    Log(6, "web: client " + c->client_id() + " disconnected (" +
               std::to_string(c->messages_sent()) + " messages, " +
               std::to_string(c->frames_sent()) + " AR frames sent" +
               (why.empty() ? "" : "; " + why) + ")");
  }
};

Status ResolveAssetsDir(const std::string& configured, std::string* dir) {
  std::vector<std::string> tried;
  if (!configured.empty()) {
    if (fs::exists(fs::path(configured) / "index.html")) {
      *dir = configured;
      return Status::Ok();
    }
    return Status::Error("web.assets: " + configured + " has no index.html");
  }
  // The source tree first: a build-tree kerfd serves the files being edited;
  // an installed kerfd (no source tree there) the installed ones.
  for (const char* candidate : {KERF_WEB_SOURCE_ASSETS, KERF_WEB_INSTALLED_ASSETS}) {
    tried.push_back(candidate);
    if (fs::exists(fs::path(candidate) / "index.html")) {
      *dir = candidate;
      return Status::Ok();
    }
  }
  return Status::Error("web.assets: no index.html in " + tried[0] + " (source tree) or " +
                       tried[1] + " (installed)");
}

WebServer::WebServer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

WebServer::~WebServer() { Stop(); }

Status WebServer::Create(const service::WebConfig& config, WebServerOptions options,
                         WebBackend backend, LogFn log, std::unique_ptr<WebServer>* server) {
  KERF_RETURN_IF_ERROR(config.Check());
  auto impl = std::make_unique<Impl>();
  impl->config = config;
  impl->options = std::move(options);
  impl->backend = std::move(backend);
  impl->log = std::move(log);
  std::string error;
  if (!service::SplitHostPort(config.listen, &impl->bind_host, &impl->bind_port, &error))
    return Status::Error("web.listen: " + error);
  if (impl->bind_host == "localhost") impl->bind_host = "127.0.0.1";
  if (!config.token_file.empty())
    KERF_RETURN_IF_ERROR(LoadAccessToken(config.token_file, &impl->token));
  impl->tls = !config.tls_certificate.empty();
  if (impl->tls) {
    for (const std::string& f : {config.tls_certificate, config.tls_key}) {
      if (!fs::is_regular_file(f)) return Status::Error("web.tls: " + f + " does not exist");
    }
  }
  KERF_RETURN_IF_ERROR(ResolveAssetsDir(config.assets, &impl->assets_dir));
  // Only the files that are there now, by exact name, read once: nothing
  // else is served (no directory listing, no path from the request).
  std::map<std::string, std::string> urls;
  for (const auto& entry : fs::directory_iterator(impl->assets_dir)) {
    const std::string name = entry.path().filename().string();
    if (entry.is_regular_file() && IsPlainFileName(name)) urls["/" + name] = entry.path().string();
  }
  const fs::path three(config.three_js);
  const std::map<std::string, fs::path> three_files{
      {"/three/three.min.js", three / "three.min.js"},
      {"/three/OrbitControls.js", three / "examples/js/controls/OrbitControls.js"}};
  for (const auto& [url, file] : three_files) {
    if (!fs::is_regular_file(file)) {
      return Status::Error("web.three_js: " + file.string() +
                           " not found (Debian package libjs-three)");
    }
    urls[url] = file.string();
  }
  for (const auto& [url, file] : urls) {
    std::string body;
    KERF_RETURN_IF_ERROR(ReadFileToString(file, &body).WithContext("web"));
    impl->files[url] = {ContentType(file), std::move(body)};
  }
  std::random_device rd;
  impl->client_prefix =
      "web-" + std::to_string(getpid()) + "-" + std::to_string(rd() % 100000) + "-";
  server->reset(new WebServer(std::move(impl)));
  return Status::Ok();
}

void WebServer::AddTool(const std::string& tool_id, std::optional<Camera> camera) {
  Impl& d = *impl_;
  if (d.running) return;
  d.tools.push_back(ToolInfo{tool_id, camera});
  if (camera) {
    FrameEncoderOptions fo;
    fo.fps = d.config.ar_fps;
    fo.jpeg_quality = d.config.jpeg_quality;
    fo.max_width = d.config.ar_max_width;
    d.encoders[tool_id] = std::make_unique<FrameEncoder>(
        tool_id, *camera, fo, &d.hub,
        [&d](const std::string& beam, uint32_t version) { return d.Mesh(beam, version); });
  }
}

Status WebServer::Start() {
  Impl& d = *impl_;
  if (d.running) return Status::Ok();
  TransportOptions to;
  to.host = d.bind_host;
  to.port = d.bind_port;
  to.tls = d.tls;
  to.tls_certificate = d.config.tls_certificate;
  to.tls_key = d.config.tls_key;
  to.max_message_bytes = static_cast<size_t>(d.config.max_message_bytes);
  d.transport = Transport::Create(to, &d, d.log);
  d.requests = std::make_unique<RequestWorker>();
  d.hub.SetListener([&d] { d.Wake(); });
  std::string error;
  d.running = true;  // before the I/O thread runs: Post() and Wake() need it
  if (!d.transport->Start(&error)) {
    d.running = false;
    d.requests.reset();
    return Status::Error(error);
  }
  for (auto& [id, e] : d.encoders) e->Start();
  if (d.backend.beams) {
    d.hub.Set("beams",
              HubMessage{std::make_shared<const std::string>(BeamsJson(d.backend.beams())), false});
  }
  d.transport->Post([&d] { d.Watchdog(); }, 500);
  d.Log(6, "web: serving the workshop screen on " + url() +
               (d.token.empty() ? "" : " (access token required)"));
  return Status::Ok();
}

void WebServer::Stop() {
  Impl& d = *impl_;
  if (!d.running.exchange(false)) return;
  d.transport->Stop();  // closes every connection, joins the I/O thread
  d.requests->Stop();
  for (auto& [id, e] : d.encoders) e->Stop();
  std::lock_guard<std::mutex> lock(d.connections_mutex);
  d.connections.clear();
}

std::string WebServer::url() const {
  const Impl& d = *impl_;
  const int port = d.transport ? d.transport->port() : d.bind_port;
  return std::string(d.tls ? "https" : "http") + "://" + d.bind_host + ":" + std::to_string(port) +
         "/";
}

int WebServer::port() const { return impl_->transport ? impl_->transport->port() : 0; }
const std::string& WebServer::assets_dir() const { return impl_->assets_dir; }

void WebServer::OnPose(const service::PoseOut& pose, double publish_time) {
  Impl& d = *impl_;
  d.hub.Set("pose:" + pose.tool_id,
            HubMessage{std::make_shared<const std::string>(PoseJson(pose, publish_time)), false});
  if (pose.image) {
    const auto it = d.encoders.find(pose.tool_id);
    if (it != d.encoders.end()) it->second->Offer(pose);
  }
}

void WebServer::OnMesh(const service::BeamRecord& beam) {
  Impl& d = *impl_;
  {
    std::lock_guard<std::mutex> lock(d.beams_mutex);
    const auto it = d.beams.find(beam.beam_id);
    // get_mesh republishes the same version: nothing new to send.
    if (it != d.beams.end() && it->second.map_version == beam.map_version &&
        it->second.mesh == beam.mesh)
      return;
    d.beams[beam.beam_id] = beam;
  }
  std::vector<TagCorners> tags;
  if (d.backend.tags) {
    const Status s = d.backend.tags(beam.beam_id, beam.map_version, &tags);
    if (!s.ok()) d.Log(5, "web: tags of " + beam.beam_id + ": " + s.message());
  }
  d.hub.Set("mesh:" + beam.beam_id,
            HubMessage{std::make_shared<const std::string>(MeshMessage(beam, tags)), true});
  if (d.backend.beams) {
    d.hub.Set("beams",
              HubMessage{std::make_shared<const std::string>(BeamsJson(d.backend.beams())), false});
  }
}

void WebServer::OnReply(const service::ReplyMsg& reply) {
  Impl& d = *impl_;
  if (reply.client_id.rfind(d.client_prefix, 0) != 0) return;  // a DDS client's
  d.DeliverReply(reply);
}

void WebServer::OnStatus(const service::ServerStatusOut& status) {
  Impl& d = *impl_;
  WebStats web;
  {
    std::lock_guard<std::mutex> lock(d.connections_mutex);
    web.clients = static_cast<int>(d.connections.size());
  }
  for (const auto& [id, e] : d.encoders) {
    const FrameEncoder::Stats s = e->stats();
    web.ar.push_back({id, d.hub.FrameSubscribers(id), s.encoded, s.offered, s.fps, s.encode_ms_p50,
                      s.encode_ms_p99});
  }
  d.hub.Set("status",
            HubMessage{std::make_shared<const std::string>(StatusJson(status, NowSeconds(), web)),
                       false});
}

}  // namespace kerf::web
