#include "server/service/web_config.h"

#include <cstdlib>

namespace kerf::service {

bool SplitHostPort(const std::string& listen, std::string* host, int* port, std::string* error) {
  std::string h, p;
  if (!listen.empty() && listen[0] == '[') {
    const size_t close = listen.find(']');
    if (close == std::string::npos || close + 1 >= listen.size() || listen[close + 1] != ':') {
      *error = "'" + listen + "' (expected [ipv6]:port)";
      return false;
    }
    h = listen.substr(1, close - 1);
    p = listen.substr(close + 2);
  } else {
    const size_t colon = listen.rfind(':');
    if (colon == std::string::npos || colon == 0) {
      *error = "'" + listen + "' (expected host:port, e.g. 127.0.0.1:8080)";
      return false;
    }
    h = listen.substr(0, colon);
    p = listen.substr(colon + 1);
  }
  char* end = nullptr;
  const long n = std::strtol(p.c_str(), &end, 10);
  if (p.empty() || *end != '\0' || n < 0 || n > 65535) {
    *error = "'" + listen + "': port must be 0..65535";
    return false;
  }
  *host = h;
  *port = static_cast<int>(n);
  return true;
}

bool IsLoopbackHost(const std::string& host) {
  return host == "localhost" || host == "::1" || host.rfind("127.", 0) == 0;
}

Status WebConfig::Check() const {
  std::string host, error;
  int port = 0;
  if (!SplitHostPort(listen, &host, &port, &error)) return Status::Error("web.listen: " + error);
  if (!IsLoopbackHost(host) && token_file.empty()) {
    return Status::Error("web.token_file: required when web.listen (" + listen +
                         ") is not a loopback address");
  }
  if (tls_certificate.empty() != tls_key.empty()) {
    return Status::Error("web.tls: give both certificate and key (or neither)");
  }
  if (!(ar_fps > 0.0 && ar_fps <= 60.0)) return Status::Error("web.ar_fps: must be in (0, 60]");
  if (jpeg_quality < 1 || jpeg_quality > 100)
    return Status::Error("web.jpeg_quality: must be 1..100");
  if (ar_max_width < 64 || ar_max_width > 8192)
    return Status::Error("web.ar_max_width: must be 64..8192");
  if (max_clients < 1 || max_clients > 256) return Status::Error("web.max_clients: must be 1..256");
  if (max_message_bytes < 1024 || max_message_bytes > (16 << 20))
    return Status::Error("web.max_message_bytes: must be 1024..16777216");
  if (!(send_timeout_s >= 0.1 && send_timeout_s <= 60.0))
    return Status::Error("web.send_timeout_s: must be 0.1..60");
  return Status::Ok();
}

}  // namespace kerf::service
