// The `web:` section of kerfd.yaml: where kerfd serves the workshop screen
// (HTTP + WebSocket, server/web/) and how it is protected. Plain data so the
// configuration parser (kerf_service) does not depend on the web server.
#pragma once

#include <string>

#include "server/core/status.h"

namespace kerf::service {

struct WebConfig {
  bool enabled = false;                   // the section is present
  std::string listen = "127.0.0.1:8080";  // host:port; port 0 = any free port (tests)
  // A file holding the access token (one line, >= 16 characters). Required
  // when `listen` is not a loopback address; optional on loopback (then the
  // token is required there too).
  std::string token_file;
  // TLS: PEM certificate (chain) and private key files; both or neither.
  std::string tls_certificate;
  std::string tls_key;
  // The page's files; "" = the installed share/kerf/web, else the source tree.
  std::string assets;
  // Debian's libjs-three (three.min.js and examples/js/controls/OrbitControls.js).
  std::string three_js = "/usr/share/javascript/three";
  double ar_fps = 15.0;     // AR view: JPEG frames per second per tool (at most)
  int jpeg_quality = 80;    // 1..100
  int ar_max_width = 1280;  // AR frames wider than this are scaled down (pixels)
  int max_clients = 8;      // WebSocket connections served at once; more are refused
  // Largest message a client may send (requests are small): bigger ones
  // close that connection.
  int max_message_bytes = 65536;
  // A send that makes no progress for this long drops the client (a browser
  // that stopped reading); the tools never wait for a browser.
  double send_timeout_s = 2.0;

  // Semantic checks; errors name the key ("web.token_file: ...").
  Status Check() const;
};

// True for 127.0.0.0/8, ::1 and "localhost" (the host part of `listen`).
bool IsLoopbackHost(const std::string& host);
// Splits "host:port" / "[v6]:port"; false (with a message) when malformed.
bool SplitHostPort(const std::string& listen, std::string* host, int* port, std::string* error);

}  // namespace kerf::service
