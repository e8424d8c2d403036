// `kerf replay`'s engine: republishes a recording on DDS with its timing
// (scaled by `rate`), each topic on its DDS name and type with the QoS Kerf's
// own writers use (bag_topics.h), so clients and the web view cannot tell a
// replay from a live kerfd. Messages are decoded (validated) before they are
// written: a corrupt message is skipped and counted, never sent.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "server/core/status.h"

namespace kerf::record {

struct BagPlayerOptions {
  int32_t domain_id = -1;           // -1: CYCLONEDDS_URI's domain
  double rate = 1.0;                // 2 = twice as fast
  bool loop = false;                // start again at the end (until stopped)
  std::vector<std::string> topics;  // bag topic names; empty = all known types
  // Before the first message: wait this long for a subscriber to match
  // (any topic), so the start of a replay is not lost to discovery.
  double wait_for_subscriber_s = 2.0;
  Status Check() const;
};

struct BagPlayStats {
  uint64_t published = 0;
  uint64_t skipped = 0;  // undecodable, or a type Kerf cannot publish
  uint64_t loops = 0;
  std::vector<std::string> warnings;  // topics not replayed and why
};

// Plays `bag` until its end (or, with `loop`, until *stop). `stop` may be null.
Status PlayBag(const std::string& bag, const BagPlayerOptions& options,
               const std::atomic<bool>* stop, BagPlayStats* stats,
               const std::function<void(const std::string&)>& log = nullptr);

}  // namespace kerf::record
