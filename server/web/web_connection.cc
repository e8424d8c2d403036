#include "server/web/web_connection.h"

#include "server/web/web_messages.h"

namespace kerf::web {
namespace {

HubMessage Text(std::string json) {
  return HubMessage{std::make_shared<const std::string>(std::move(json)), false};
}

}  // namespace

WebConnection::WebConnection(WebHub* hub, ConnectionOptions options, std::string client_id,
                             std::string hello_json, std::set<std::string> ar_tools,
                             RequestFn handle)
    : hub_(hub),
      options_(options),
      client_id_(std::move(client_id)),
      ar_tools_(std::move(ar_tools)),
      handle_(std::move(handle)) {
  queue_.push_back(Text(std::move(hello_json)));
}

WebConnection::~WebConnection() {
  for (const std::string& tool : frame_tools_) hub_->AddFrameSubscriber(tool, -1);
}

void WebConnection::Queue(std::string json) {
  {
    std::lock_guard<std::mutex> lock(queue_mutex_);
    if (queue_.size() >= options_.max_replies) {
      queue_overflow_ = true;
      return;
    }
    queue_.push_back(Text(std::move(json)));
  }
  hub_->Notify();
}

void WebConnection::PostReply(const service::ReplyMsg& reply) {
  if (reply.client_id == client_id_) Queue(ReplyJson(reply));
}

bool WebConnection::Fail(const std::string& what) {
  Queue(ErrorJson(what));
  if (++errors_ > options_.max_errors) {
    close_reason_ = "too many malformed messages (last: " + what + ")";
    return false;
  }
  return true;
}

void WebConnection::Subscribe(const std::vector<std::string>& tools) {
  std::set<std::string> wanted(tools.begin(), tools.end());
  for (const std::string& t : frame_tools_) {
    if (!wanted.count(t)) hub_->AddFrameSubscriber(t, -1);
  }
  for (const std::string& t : wanted) {
    if (!frame_tools_.count(t)) hub_->AddFrameSubscriber(t, +1);
  }
  frame_tools_ = std::move(wanted);
}

bool WebConnection::OnMessage(bool binary, const std::string& text) {
  if (binary) return Fail("binary messages are not accepted");
  ClientMessage m;
  const Status parsed = ParseClientMessage(text, &m);
  if (!parsed.ok()) return Fail(parsed.message());
  switch (m.type) {
    case ClientMessage::Type::kAck:
      if (m.ack_count > sent_) {
        return Fail("ack.count: " + std::to_string(m.ack_count) + " is more than the " +
                    std::to_string(sent_.load()) + " messages sent");
      }
      if (m.ack_count > acked_) {
        std::chrono::steady_clock::time_point last_sent{};
        for (uint64_t i = acked_; i < m.ack_count && !unacked_sent_at_.empty(); ++i) {
          last_sent = unacked_sent_at_.front();
          unacked_sent_at_.pop_front();
        }
        if (last_sent != std::chrono::steady_clock::time_point{})
          last_ack_delay_ = std::chrono::steady_clock::now() - last_sent;
        acked_ = m.ack_count;
      }
      return true;
    case ClientMessage::Type::kSubscribe: {
      std::vector<std::string> ok;
      bool fine = true;
      for (const std::string& tool : m.frame_tools) {
        if (ar_tools_.count(tool)) {
          ok.push_back(tool);
          continue;
        }
        std::string known;
        for (const std::string& t : ar_tools_) known += (known.empty() ? "" : ", ") + t;
        fine = Fail("subscribe.frames: '" + tool + "' is not a tool with a camera (" +
                    (known.empty() ? "none" : known) + ")") &&
               fine;
      }
      Subscribe(ok);
      return fine;
    }
    case ClientMessage::Type::kRequest:
      m.request.client_id = client_id_;
      handle_(m.request);  // the reply comes through PostReply()
      return true;
  }
  return true;
}

std::optional<HubMessage> WebConnection::NextMessage(std::string* hub_key, uint64_t* seq) {
  {
    std::lock_guard<std::mutex> lock(queue_mutex_);
    if (!queue_.empty()) {
      HubMessage m = std::move(queue_.front());
      queue_.pop_front();
      hub_key->clear();
      return m;
    }
  }
  std::set<std::string> blocked;
  for (const auto& [tool, at] : frame_sent_at_) {
    if (at > acked_) blocked.insert(tool);
  }
  std::optional<WebHub::Pending> p = hub_->Next(cursor_, frame_tools_, blocked);
  if (!p) return std::nullopt;
  *hub_key = p->key;
  *seq = p->seq;
  return p->message;
}

bool WebConnection::SendOne(const SendFn& send, const HubMessage& m, const std::string& key,
                            uint64_t seq) {
  if (!send(m)) {
    close_reason_ = "send failed (the browser stopped reading?)";
    return false;
  }
  ++sent_;
  unacked_sent_at_.push_back(std::chrono::steady_clock::now());
  if (!key.empty()) {
    cursor_.Sent(key, seq);
    const std::string tool = FrameTool(key);
    if (!tool.empty()) {
      frame_sent_at_[tool] = sent_;
      ++frames_sent_;
    }
  }
  return true;
}

WebConnection::State WebConnection::Pump(const SendFn& send) {
  {
    std::lock_guard<std::mutex> lock(queue_mutex_);
    if (queue_overflow_) {
      close_reason_ = "more than " + std::to_string(options_.max_replies) + " replies queued";
      return State::kClose;
    }
  }
  if (errors_ > options_.max_errors) return State::kClose;
  while (MaySend()) {
    std::string key;
    uint64_t seq = 0;
    std::optional<HubMessage> m = NextMessage(&key, &seq);
    if (!m) break;
    if (!SendOne(send, *m, key, seq)) return State::kClose;
  }
  return sent_ > acked_ ? State::kInFlight : State::kIdle;
}

WebConnection::State WebConnection::Tick(const SendFn& send) {
  const State s = Pump(send);
  if (s != State::kIdle) return s;
  const double now =
      std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  return SendOne(send, Text(TickJson(now)), "", 0) ? State::kInFlight : State::kClose;
}

bool WebConnection::MaySend() const {
  const uint64_t in_flight = sent_ - acked_;
  if (in_flight == 0) return true;
  return in_flight < static_cast<uint64_t>(options_.window) &&
         last_ack_delay_ < options_.pipeline_age;
}

}  // namespace kerf::web
