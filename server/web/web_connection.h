// One browser's WebSocket session, independent of the HTTP library: what to
// send next and what the browser's messages mean. Flow control is by
// acknowledgement: the browser acks every message it has handled ({"type":
// "ack","count":N}, N = messages received so far) and at most `window`
// messages (and one AR frame per tool) are unacknowledged - and only one
// while the browser's acks take longer than `pipeline_age`, so a browser
// that falls behind holds one message, not a window of stale ones.
// So a slow browser
// gets fewer, newer values, never a backlog, and every read and write of the
// socket happens on the connection's own thread (TLS sessions are not
// thread-safe). Nothing here blocks: Pump() says whether the connection is
// waiting for an ack, idle (the server pumps it again when the hub changes,
// and sends a tick after `idle_wait`: the browser's ack is also a liveness
// sign) or must close.
#pragma once

#include <atomic>
#include <chrono>
#include <deque>
#include <functional>
#include <map>
#include <mutex>
#include <set>
#include <string>

#include "server/service/requests.h"
#include "server/web/web_hub.h"

namespace kerf::web {

struct ConnectionOptions {
  int window = 8;  // unacknowledged messages at most
  std::chrono::milliseconds pipeline_age{
      250};  // more than one in flight only while acks are this quick
  std::chrono::milliseconds idle_wait{100};  // then a tick
  int max_errors = 16;                       // malformed messages before closing
  size_t max_replies = 256;                  // queued replies/errors before closing
};

class WebConnection {
 public:
  // Writes one message; false when the socket failed (the connection closes).
  using SendFn = std::function<bool(const HubMessage&)>;
  // Takes a request (client_id filled in); its reply comes back through
  // PostReply(), from whichever thread answers it.
  using RequestFn = std::function<void(const service::RequestMsg&)>;
  enum class State { kInFlight, kIdle, kClose };

  WebConnection(WebHub* hub, ConnectionOptions options, std::string client_id,
                std::string hello_json, std::set<std::string> ar_tools, RequestFn handle);
  ~WebConnection();  // drops its AR subscriptions

  // The connection's thread only. OnMessage() returns false when the
  // connection must close (too many errors); close_reason() says why.
  bool OnMessage(bool binary, const std::string& data);
  // Sends what may be sent now (the hello first).
  State Pump(const SendFn& send);
  // Idle for idle_wait: a tick (an ack comes back, the connection goes on).
  State Tick(const SendFn& send);

  // Any thread: queues the reply when it is addressed to this connection.
  void PostReply(const service::ReplyMsg& reply);

  const std::string& client_id() const { return client_id_; }
  uint64_t messages_sent() const { return sent_; }
  uint64_t messages_acked() const { return acked_; }  // the connection's thread
  uint64_t frames_sent() const { return frames_sent_; }
  // Why the connection closed itself ("" while open or when the peer closed).
  const std::string& close_reason() const { return close_reason_; }

 private:
  bool Fail(const std::string& what);  // queues an error; false after too many
  void Queue(std::string json);
  std::optional<HubMessage> NextMessage(std::string* hub_key, uint64_t* seq);
  bool MaySend() const;
  bool SendOne(const SendFn& send, const HubMessage& m, const std::string& key, uint64_t seq);
  void Subscribe(const std::vector<std::string>& tools);

  WebHub* hub_;
  const ConnectionOptions options_;
  const std::string client_id_;
  const std::set<std::string> ar_tools_;
  RequestFn handle_;

  std::mutex queue_mutex_;
  std::deque<HubMessage> queue_;  // hello, replies, errors: before hub values
  bool queue_overflow_ = false;

  WebHub::Cursor cursor_;
  std::set<std::string> frame_tools_;              // subscribed
  std::map<std::string, uint64_t> frame_sent_at_;  // tool -> message count when sent
  std::atomic<uint64_t> sent_{0};
  std::atomic<uint64_t> frames_sent_{0};
  uint64_t acked_ = 0;
  std::deque<std::chrono::steady_clock::time_point> unacked_sent_at_;
  // send -> ack of the newest acked message; "slow" until the first ack says
  // otherwise (the first messages go one at a time, like a TCP slow start).
  std::chrono::steady_clock::duration last_ack_delay_ = std::chrono::hours(1);
  int errors_ = 0;
  std::string close_reason_;
};

}  // namespace kerf::web
