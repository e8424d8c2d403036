// A recording in progress: producers (DDS listeners, kerfd's pipeline
// threads) Push() messages without ever blocking; one writer thread
// serializes what needs it (images are encoded there, not on the tracking
// threads) and writes batches to the bag. A full queue drops the newest
// message and counts it; a write error (disk full) loses that batch, is
// counted and reported in Stats(), and recording is retried every
// `retry_period_s` while the producers go on.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "server/core/status.h"
#include "server/record/bag_writer.h"

namespace kerf::record {

struct RecorderOptions {
  std::string folder;  // the bag (must not exist or be empty)
  BagWriterOptions writer;
  size_t queue_messages = 2000;            // messages waiting for the writer
  size_t queue_bytes = 64u * 1024 * 1024;  // bytes waiting (encoded size for ready messages)
  double retry_period_s = 1.0;             // after a write error
  double duration_s = 0.0;                 // stop recording after this long (0 = until Stop)
  // Nice value of the writer thread (Linux: per thread): image encoding and
  // SQLite yield to the tool pipelines on a busy machine.
  int writer_nice = 10;
  // Stop() writes what is queued for at most this long, then drops the rest
  // (counted): a queue of frames to encode must not hold up a shutdown.
  double stop_drain_s = 5.0;
  Status Check() const;
};

// A message to record. `encode` (optional) runs on the writer thread and
// fills `data` (image compression); when it fails the message is dropped and
// the error reported.
struct RecordMessage {
  std::shared_ptr<const BagTopicInfo> topic;
  int64_t timestamp_ns = 0;
  std::vector<uint8_t> data;
  std::function<Status(std::vector<uint8_t>*)> encode;
  size_t estimated_bytes = 0;  // queue accounting for `encode` messages
};

struct RecorderStats {
  bool recording = false;  // open and accepting messages
  std::string folder;
  uint64_t written = 0;
  uint64_t dropped = 0;         // queue full
  uint64_t write_failures = 0;  // lost to write/encode errors
  int64_t bytes = 0;            // message bytes written
  std::string error;            // the last write error, "" while fine
};

class Recorder {
 public:
  static Status Start(const RecorderOptions& options, std::unique_ptr<Recorder>* recorder);
  ~Recorder();  // Stop()

  // Never blocks; false when dropped (queue full, stopped, duration over).
  bool Push(RecordMessage message);
  // Drains the queue, closes the bag (metadata.yaml final). Idempotent.
  Status Stop();
  RecorderStats Stats() const;
  const std::string& folder() const { return options_.folder; }
  // True once duration_s has passed (the caller may stop).
  bool DurationOver() const;

 private:
  explicit Recorder(RecorderOptions options) : options_(std::move(options)) {}
  void WriterLoop();
  void WriteOne(RecordMessage& message);
  void Fail(const Status& s, uint64_t lost);

  RecorderOptions options_;
  std::unique_ptr<BagWriter> writer_;
  std::map<std::string, int> topic_handles_;
  double start_time_ = 0.0;
  double next_retry_ = 0.0;
  double stop_deadline_ = 0.0;
  uint64_t batches_at_error_ = 0;

  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<RecordMessage> queue_;
  size_t queued_bytes_ = 0;
  bool stopping_ = false;
  RecorderStats stats_;
  std::map<std::string, uint64_t> dropped_per_topic_;
  Status close_status_;
  std::thread thread_;
  std::atomic<bool> stopped_{false};
};

}  // namespace kerf::record
