// The workshop screen served by kerfd: HTTP for the page (server/web/assets,
// three.js from Debian's libjs-three) and a WebSocket carrying poses, meshes,
// status, AR frames and requests (docs/protocol.md, "Web view"). The HTTP
// library (websocketpp + asio) stays behind http_transport.h. The server observes the pose
// service (service_observer.h): the service's threads only replace newest
// values, so a slow or hostile browser never slows a tool.
//
//   std::unique_ptr<WebServer> web;
//   KERF_RETURN_IF_ERROR(WebServer::Create(config.web, options, backend, log, &web));
//   web->AddTool("drill", camera);
//   service.AddObserver(web.get());
//   KERF_RETURN_IF_ERROR(web->Start());   // then service.Start()
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "server/core/camera.h"
#include "server/core/status.h"
#include "server/service/service_observer.h"
#include "server/service/web_config.h"
#include "server/web/web_messages.h"

namespace kerf::web {

struct WebServerOptions {
  std::string server_id = "kerfd";
  std::string version;
};

// What the web server asks of the rest of kerfd.
struct WebBackend {
  // Answers a request as DDS requests are answered (PoseService::Handle);
  // nullopt when the reply comes later (finish mapping: through OnReply).
  std::function<std::optional<service::ReplyMsg>(const service::RequestMsg&)> handle;
  // The beam catalogue (the beams message).
  std::function<std::vector<service::BeamRecord>()> beams;
  // Optional: a beam version's tags for the 3D view (from the map store).
  std::function<Status(const std::string& beam_id, uint32_t version, std::vector<TagCorners>*)>
      tags;
};

class WebServer : public service::ServiceObserver {
 public:
  using LogFn = std::function<void(int level, const std::string& message)>;

  // Checks the configuration, reads the token file and finds the assets.
  static Status Create(const service::WebConfig& config, WebServerOptions options,
                       WebBackend backend, LogFn log, std::unique_ptr<WebServer>* server);
  ~WebServer() override;

  // Before Start(): a tool; with a camera it gets an AR view.
  void AddTool(const std::string& tool_id, std::optional<Camera> camera);
  // Binds and serves; errors name web.listen / web.tls.
  Status Start();
  // Closes every connection, joins the encoders. Idempotent.
  void Stop();

  // "http://127.0.0.1:PORT/" (https with TLS); the bound port after Start().
  std::string url() const;
  int port() const;
  // Where the page's files are served from (resolved by Create()).
  const std::string& assets_dir() const;

  void OnPose(const service::PoseOut& pose, double publish_time) override;
  void OnMesh(const service::BeamRecord& beam) override;
  void OnReply(const service::ReplyMsg& reply) override;
  void OnStatus(const service::ServerStatusOut& status) override;

  struct Impl;

 private:
  explicit WebServer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// The assets folder: `configured` if set, else the installed share/kerf/web,
// else the source tree's server/web/assets; an error names what was tried.
Status ResolveAssetsDir(const std::string& configured, std::string* dir);

}  // namespace kerf::web
