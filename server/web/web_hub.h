// The newest value of everything the workshop screen shows, shared by every
// connection: the service's threads replace values (never wait for a
// browser), each connection sends what its cursor has not had yet, oldest
// first. A value replaced before a slow browser got it is simply skipped -
// poses and AR frames are dropped, never queued.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>

namespace kerf::web {

struct HubMessage {
  std::shared_ptr<const std::string> data;
  bool binary = false;
};

class WebHub {
 public:
  // Keys: "beams", "status", "mesh:<beam>", "pose:<tool>", "guidance:<tool>",
  // "frame:<tool>" (frames go only to connections that subscribe the tool).
  void Set(const std::string& key, HubMessage message);
  // Tells the listener something changed (a reply was queued for a
  // connection) without a new value.
  void Notify();
  // Called after every Set() and Notify(), outside the hub's lock, on the
  // caller's thread: it must only schedule work (the server wakes its idle
  // connections). Set before the service starts.
  void SetListener(std::function<void()> listener);

  // What one connection has sent: the sequence number per key, and when (in
  // its own send turns) each key last went.
  struct Cursor {
    std::map<std::string, uint64_t> sent;
    std::map<std::string, uint64_t> turn;
    uint64_t turns = 0;
    void Sent(const std::string& key, uint64_t seq) {
      sent[key] = seq;
      turn[key] = ++turns;
    }
  };
  struct Pending {
    std::string key;
    uint64_t seq = 0;
    HubMessage message;
  };
  // A value `cursor` has not had: of the key that went to this connection
  // least recently (every key gets its turn, however often the others
  // change), then the oldest. Frame keys only for tools in `frame_tools` and
  // not in `frames_blocked` (one frame in flight per tool).
  std::optional<Pending> Next(const Cursor& cursor, const std::set<std::string>& frame_tools,
                              const std::set<std::string>& frames_blocked) const;

  // AR subscribers per tool: the frame encoders work only when someone looks.
  void AddFrameSubscriber(const std::string& tool_id, int delta);
  int FrameSubscribers(const std::string& tool_id) const;

 private:
  struct Item {
    uint64_t seq = 0;
    HubMessage message;
  };
  mutable std::mutex mutex_;
  std::function<void()> listener_;
  uint64_t next_seq_ = 1;
  std::map<std::string, Item> items_;
  std::map<std::string, int> frame_subscribers_;
};

// "frame:drill" -> "drill"; "" for other keys.
std::string FrameTool(const std::string& key);

}  // namespace kerf::web
