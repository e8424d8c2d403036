#include "server/web/web_hub.h"

namespace kerf::web {

std::string FrameTool(const std::string& key) {
  return key.rfind("frame:", 0) == 0 ? key.substr(6) : std::string();
}

void WebHub::Set(const std::string& key, HubMessage message) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    Item& item = items_[key];
    item.seq = next_seq_++;
    item.message = std::move(message);
  }
  Notify();
}

void WebHub::Notify() {
  if (listener_) listener_();
}

void WebHub::SetListener(std::function<void()> listener) { listener_ = std::move(listener); }

std::optional<WebHub::Pending> WebHub::Next(const Cursor& cursor,
                                            const std::set<std::string>& frame_tools,
                                            const std::set<std::string>& frames_blocked) const {
  std::lock_guard<std::mutex> lock(mutex_);
  const std::pair<const std::string, Item>* best = nullptr;
  uint64_t best_turn = 0;
  for (const auto& entry : items_) {
    const auto sent = cursor.sent.find(entry.first);
    if (sent != cursor.sent.end() && sent->second >= entry.second.seq) continue;
    const std::string tool = FrameTool(entry.first);
    if (!tool.empty() && (!frame_tools.count(tool) || frames_blocked.count(tool))) continue;
    const auto t = cursor.turn.find(entry.first);
    const uint64_t turn = t == cursor.turn.end() ? 0 : t->second;
    if (!best || turn < best_turn || (turn == best_turn && entry.second.seq < best->second.seq)) {
      best = &entry;
      best_turn = turn;
    }
  }
  if (!best) return std::nullopt;
  return Pending{best->first, best->second.seq, best->second.message};
}

void WebHub::AddFrameSubscriber(const std::string& tool_id, int delta) {
  std::lock_guard<std::mutex> lock(mutex_);
  frame_subscribers_[tool_id] += delta;
}

int WebHub::FrameSubscribers(const std::string& tool_id) const {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = frame_subscribers_.find(tool_id);
  return it == frame_subscribers_.end() ? 0 : it->second;
}

}  // namespace kerf::web
