// The HTTP + WebSocket library behind the web server, as a narrow interface
// of standard types only: the implementation (websocketpp + asio,
// wspp/wspp_transport.cc) is compiled as C++17, which websocketpp 0.8 needs,
// and nothing else of Kerf sees its headers.
//
// Every callback and every Send/Close runs on the transport's one I/O thread,
// so a connection's socket (and its TLS session) is only ever used from one
// thread; Post() hands work to that thread from any other.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace kerf::web {

struct HttpRequest {
  std::string method;  // "GET", ...
  std::string path;    // "/ar/drill" (no query)
  std::string query;   // "token=..." ("" when none)
  std::string host;    // Host header
  std::string origin;  // Origin header ("" when absent)
  std::string authorization;
  std::string cookie;
};

struct HttpResponse {
  int status = 200;
  std::string content_type = "text/plain";
  std::string body;
  std::vector<std::pair<std::string, std::string>> headers;
};

using ConnectionId = uint64_t;

class TransportCallbacks {
 public:
  virtual ~TransportCallbacks() = default;
  virtual HttpResponse Http(const HttpRequest& request) = 0;
  // A WebSocket upgrade: false refuses it with *status (401, 403, 503...).
  virtual bool AcceptSocket(const HttpRequest& request, int* status) = 0;
  virtual void Opened(ConnectionId id) = 0;
  // A complete message (fragments are joined; oversized ones never arrive:
  // the transport closes those connections with 1009).
  virtual void Message(ConnectionId id, bool binary, const std::string& data) = 0;
  virtual void Closed(ConnectionId id, const std::string& why) = 0;
};

struct TransportOptions {
  std::string host = "127.0.0.1";
  int port = 0;  // 0 = any free port
  bool tls = false;
  std::string tls_certificate;  // PEM (chain)
  std::string tls_key;          // PEM
  size_t max_message_bytes = 65536;
};

class Transport {
 public:
  using LogFn = std::function<void(int level, const std::string& message)>;
  static std::unique_ptr<Transport> Create(TransportOptions options, TransportCallbacks* callbacks,
                                           LogFn log);
  virtual ~Transport() = default;

  // Binds and starts the I/O thread; false with *error naming what failed.
  virtual bool Start(std::string* error) = 0;
  // Closes every connection (going away), stops the thread. Idempotent.
  virtual void Stop() = 0;
  virtual int port() const = 0;

  // I/O thread only.
  virtual bool Send(ConnectionId id, const std::string& data, bool binary) = 0;
  virtual void Close(ConnectionId id, int code, const std::string& reason) = 0;
  // Bytes queued for a connection and not yet written to its socket.
  virtual size_t Buffered(ConnectionId id) const = 0;

  // Any thread: runs `fn` on the I/O thread, after `delay_ms`.
  virtual void Post(std::function<void()> fn, int delay_ms = 0) = 0;
};

}  // namespace kerf::web
