// Transport (http_transport.h) over websocketpp 0.8 and standalone asio, from
// Debian (libwebsocketpp-dev, libasio-dev); TLS through asio::ssl (OpenSSL 3).
// Compiled as C++17: websocketpp 0.8's headers are not valid C++20.
#include <websocketpp/config/asio.hpp>
#include <websocketpp/server.hpp>

#include <atomic>
#include <map>
#include <memory>
#include <mutex>
#include <thread>

#include "server/web/http_transport.h"

namespace kerf::web {
namespace {

namespace ws = websocketpp;

template <typename Config>
class WsppTransport : public Transport {
 public:
  using Server = ws::server<Config>;
  using Hdl = ws::connection_hdl;

  WsppTransport(TransportOptions options, TransportCallbacks* callbacks, LogFn log)
      : options_(std::move(options)), callbacks_(callbacks), log_(std::move(log)) {}
  ~WsppTransport() override { Stop(); }

  bool Start(std::string* error) override;
  void Stop() override;
  int port() const override { return port_; }

  bool Send(ConnectionId id, const std::string& data, bool binary) override {
    const auto it = open_.find(id);
    if (it == open_.end()) return false;
    std::error_code ec;
    server_.send(it->second, data, binary ? ws::frame::opcode::binary : ws::frame::opcode::text,
                 ec);
    return !ec;
  }

  void Close(ConnectionId id, int code, const std::string& reason) override {
    const auto it = open_.find(id);
    if (it == open_.end()) return;
    std::error_code ec;
    server_.close(it->second, static_cast<ws::close::status::value>(code), reason, ec);
    if (ec) {
      // The close handshake cannot even be queued (the socket is gone or
      // blocked): drop the connection outright.
      auto con = server_.get_con_from_hdl(it->second, ec);
      if (!ec && con) con->terminate(ec);
    }
  }

  size_t Buffered(ConnectionId id) const override {
    const auto it = open_.find(id);
    if (it == open_.end()) return 0;
    std::error_code ec;
    auto con = const_cast<Server&>(server_).get_con_from_hdl(it->second, ec);
    return ec || !con ? 0 : con->get_buffered_amount();
  }

  void Post(std::function<void()> fn, int delay_ms) override {
    if (!running_) return;
    auto& io = server_.get_io_service();
    if (delay_ms <= 0) {
      ws::lib::asio::post(io, std::move(fn));
      return;
    }
    auto timer =
        std::make_shared<ws::lib::asio::steady_timer>(io, std::chrono::milliseconds(delay_ms));
    timer->async_wait([timer, fn = std::move(fn)](const std::error_code& ec) {
      if (!ec) fn();
    });
  }

 private:
  HttpRequest RequestOf(const typename Server::connection_ptr& con) const {
    HttpRequest r;
    const auto& req = con->get_request();
    r.method = req.get_method();
    const std::string resource = con->get_resource();
    const size_t q = resource.find('?');
    r.path = resource.substr(0, q);
    r.query = q == std::string::npos ? "" : resource.substr(q + 1);
    r.host = req.get_header("Host");
    r.origin = req.get_header("Origin");
    r.authorization = req.get_header("Authorization");
    r.cookie = req.get_header("Cookie");
    return r;
  }

  void OnHttp(Hdl hdl) {
    std::error_code ec;
    auto con = server_.get_con_from_hdl(hdl, ec);
    if (ec || !con) return;
    const HttpResponse resp = callbacks_->Http(RequestOf(con));
    con->set_status(static_cast<ws::http::status_code::value>(resp.status));
    if (!resp.content_type.empty()) con->replace_header("Content-Type", resp.content_type);
    for (const auto& [k, v] : resp.headers) con->replace_header(k, v);
    con->set_body(resp.body);
  }

  bool OnValidate(Hdl hdl) {
    std::error_code ec;
    auto con = server_.get_con_from_hdl(hdl, ec);
    if (ec || !con) return false;
    int status = 403;
    if (callbacks_->AcceptSocket(RequestOf(con), &status)) return true;
    con->set_status(static_cast<ws::http::status_code::value>(status));
    return false;
  }

  void OnOpen(Hdl hdl) {
    const ConnectionId id = next_id_++;
    open_[id] = hdl;
    ids_[hdl] = id;
    callbacks_->Opened(id);
  }

  void OnMessage(Hdl hdl, typename Server::message_ptr message) {
    const auto it = ids_.find(hdl);
    if (it == ids_.end()) return;
    callbacks_->Message(it->second, message->get_opcode() == ws::frame::opcode::binary,
                        message->get_payload());
  }

  void OnGone(Hdl hdl) {
    const auto it = ids_.find(hdl);
    if (it == ids_.end()) return;  // never opened (refused or failed handshake)
    const ConnectionId id = it->second;
    std::string why;
    std::error_code ec;
    auto con = server_.get_con_from_hdl(hdl, ec);
    if (!ec && con) {
      // Who closed and why: kerfd's own closes (1009 too big, 1008 policy)
      // carry a local code, a browser's a remote one.
      const auto local = con->get_local_close_code();
      if (local != ws::close::status::blank && local != ws::close::status::no_status) {
        why = "closed by kerfd: " + ws::close::status::get_string(local);
        if (!con->get_local_close_reason().empty())
          why += " (" + con->get_local_close_reason() + ")";
      } else {
        why =
            "closed by the client: " + ws::close::status::get_string(con->get_remote_close_code());
        if (!con->get_remote_close_reason().empty())
          why += " (" + con->get_remote_close_reason() + ")";
      }
      if (con->get_ec()) why += "; " + con->get_ec().message();
    }
    ids_.erase(it);
    open_.erase(id);
    callbacks_->Closed(id, why);
  }

  void InitTls();  // asio_tls only

  TransportOptions options_;
  TransportCallbacks* callbacks_;
  LogFn log_;
  Server server_;
  std::thread thread_;
  std::atomic<bool> running_{false};
  int port_ = 0;
  ConnectionId next_id_ = 1;
  std::map<ConnectionId, Hdl> open_;                       // I/O thread only
  std::map<Hdl, ConnectionId, std::owner_less<Hdl>> ids_;  // I/O thread only
  std::shared_ptr<ws::lib::asio::ssl::context> tls_;
};

template <typename Config>
void WsppTransport<Config>::InitTls() {}

template <>
void WsppTransport<ws::config::asio_tls>::InitTls() {
  namespace ssl = ws::lib::asio::ssl;
  tls_ = std::make_shared<ssl::context>(ssl::context::tls_server);
  tls_->set_options(ssl::context::default_workarounds | ssl::context::no_sslv2 |
                    ssl::context::no_sslv3 | ssl::context::no_tlsv1 | ssl::context::no_tlsv1_1 |
                    ssl::context::single_dh_use);
  tls_->use_certificate_chain_file(options_.tls_certificate);
  tls_->use_private_key_file(options_.tls_key, ssl::context::pem);
  if (SSL_CTX_check_private_key(tls_->native_handle()) != 1)
    throw std::runtime_error("the key does not belong to the certificate");
  auto ctx = tls_;
  server_.set_tls_init_handler([ctx](Hdl) { return ctx; });
}

template <typename Config>
bool WsppTransport<Config>::Start(std::string* error) {
  if (running_) return true;
  try {
    server_.clear_access_channels(ws::log::alevel::all);
    server_.clear_error_channels(ws::log::elevel::all);
    server_.init_asio();
    server_.set_reuse_addr(true);
    server_.set_max_message_size(options_.max_message_bytes);
    server_.set_max_http_body_size(options_.max_message_bytes);
    server_.set_open_handshake_timeout(5000);
    server_.set_close_handshake_timeout(2000);
    server_.set_http_handler([this](Hdl h) { OnHttp(h); });
    server_.set_validate_handler([this](Hdl h) { return OnValidate(h); });
    server_.set_open_handler([this](Hdl h) { OnOpen(h); });
    server_.set_message_handler(
        [this](Hdl h, typename Server::message_ptr m) { OnMessage(h, std::move(m)); });
    server_.set_close_handler([this](Hdl h) { OnGone(h); });
    server_.set_fail_handler([this](Hdl h) { OnGone(h); });
    if (options_.tls) {
      try {
        InitTls();
      } catch (const std::exception& e) {
        *error = std::string("web.tls: ") + options_.tls_certificate + " / " + options_.tls_key +
                 ": " + e.what();
        return false;
      }
    }
    std::error_code ec;
    const auto address = ws::lib::asio::ip::make_address(options_.host, ec);
    if (ec) {
      *error = "web.listen: '" + options_.host + "' is not an IP address";
      return false;
    }
    server_.listen(ws::lib::asio::ip::tcp::endpoint(address, static_cast<uint16_t>(options_.port)),
                   ec);
    if (ec) {
      *error = "web.listen: cannot listen on " + options_.host + ":" +
               std::to_string(options_.port) + ": " + ec.message();
      return false;
    }
    server_.start_accept(ec);
    if (ec) {
      *error = "web.listen: " + ec.message();
      return false;
    }
    port_ = server_.get_local_endpoint(ec).port();
  } catch (const std::exception& e) {
    *error = std::string("web: ") + e.what();
    return false;
  }
  running_ = true;
  thread_ = std::thread([this] {
    try {
      server_.run();
    } catch (const std::exception& e) {
      if (log_) log_(3, std::string("web: I/O thread: ") + e.what());
    }
  });
  return true;
}

template <typename Config>
void WsppTransport<Config>::Stop() {
  if (!running_.exchange(false)) return;
  auto& io = server_.get_io_service();
  ws::lib::asio::post(io, [this] {
    std::error_code ec;
    server_.stop_listening(ec);
    for (const auto& [id, hdl] : open_) server_.close(hdl, ws::close::status::going_away, "", ec);
  });
  // Browsers answer the close at once; give them a moment, then stop.
  auto timer = std::make_shared<ws::lib::asio::steady_timer>(io, std::chrono::milliseconds(500));
  timer->async_wait([this, timer](const std::error_code&) { server_.stop(); });
  if (thread_.joinable()) thread_.join();
}

}  // namespace

std::unique_ptr<Transport> Transport::Create(TransportOptions options,
                                             TransportCallbacks* callbacks, LogFn log) {
  if (options.tls) {
    return std::make_unique<WsppTransport<ws::config::asio_tls>>(std::move(options), callbacks,
                                                                 std::move(log));
  }
  return std::make_unique<WsppTransport<ws::config::asio>>(std::move(options), callbacks,
                                                           std::move(log));
}

}  // namespace kerf::web
