// Writes a ROS 2 bag in rosbag2's sqlite3 storage (docs/formats.md): a folder
// SESSION/ with SESSION_0.db3, SESSION_1.db3 ... (one per rotation) and
// metadata.yaml (rosbag2 metadata version 5, as ROS 2 Humble writes it).
//
// Crash safety: each .db3 is in WAL mode and messages are committed in
// batches (at least every `commit_period_s`); a process killed mid-write
// leaves every committed batch readable (SQLite replays the WAL on open).
// metadata.yaml is rewritten atomically at open, every `metadata_period_s`,
// at each rotation and at close; readers count messages from the .db3
// files, so a stale metadata.yaml after a kill loses nothing.
//
// Not thread-safe: one writer thread (Recorder owns one).
#pragma once

#include <sqlite3.h>

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "server/core/status.h"

namespace kerf::record {

struct BagTopicInfo {
  std::string name;  // "/tf", "/kerf/tool_pose"
  std::string type;  // "tf2_msgs/msg/TFMessage"
  std::string serialization_format = "cdr";
  std::string offered_qos_profiles;  // rosbag2's YAML string (bag_topics.h)
};

// What the recorder adds to metadata.yaml under `kerf_recording:` (rosbag2
// ignores top-level keys it does not know).
struct RecordingCounters {
  uint64_t dropped = 0;         // not recorded: the queue was full
  uint64_t write_failures = 0;  // messages lost to write errors (disk full ...)
  std::string last_error;       // "" when none
  std::map<std::string, uint64_t> dropped_per_topic;
};

struct BagWriterOptions {
  // Start a new .db3 when the current one reaches this size, bytes (0 = never).
  int64_t max_file_bytes = 0;
  // ... or spans this long, seconds of message time (0 = never).
  double max_file_duration_s = 0.0;
  // A batch is committed when it holds this many messages or is this old.
  size_t commit_messages = 200;
  double commit_period_s = 0.2;
  double metadata_period_s = 1.0;
  std::string ros_distro = "humble";  // the `schema` table's distro
  Status Check() const;
};

class BagWriter {
 public:
  // `folder` must not exist or be empty; it is created.
  static Status Create(const std::string& folder, const BagWriterOptions& options,
                       std::unique_ptr<BagWriter>* writer);
  ~BagWriter();  // closes (errors are lost: call Close())
  BagWriter(const BagWriter&) = delete;
  BagWriter& operator=(const BagWriter&) = delete;

  // Registers a topic (idempotent by name); *topic is its handle.
  Status AddTopic(const BagTopicInfo& info, int* topic);
  // `timestamp_ns`: Unix ns (rosbag2 stores receive time). The message is
  // committed with its batch (Write may commit, rotate, rewrite metadata).
  Status Write(int topic, int64_t timestamp_ns, const uint8_t* data, size_t size);
  // Commits the open batch now.
  Status Commit();
  // Commits when the batch is older than commit_period_s (call periodically).
  Status CommitIfDue();
  void SetCounters(const RecordingCounters& counters) { counters_ = counters; }
  // Commits, checkpoints the WAL into the .db3, writes metadata.yaml.
  Status Close();

  const std::string& folder() const { return folder_; }
  uint64_t message_count() const { return total_messages_; }
  // Messages lost because their batch could not be committed (disk full).
  uint64_t lost_messages() const { return lost_messages_; }
  // Batches committed so far (a recovery after a write error shows here).
  uint64_t committed_batches() const { return committed_batches_; }
  int64_t bytes_written() const { return total_bytes_; }

 private:
  struct TopicState {
    BagTopicInfo info;
    uint64_t count = 0;
  };
  struct FileState {
    std::string relative_path;
    int64_t start_ns = 0, end_ns = 0;
    uint64_t count = 0;
    int64_t bytes = 0;
  };
  BagWriter() = default;
  Status OpenFile();
  Status CloseFile();
  Status BeginIfNeeded();
  Status WriteMetadata();
  Status Exec(const char* sql);
  std::string DbError(const std::string& what) const;
  double Now() const;

  BagWriterOptions options_;
  std::string folder_;
  std::string base_name_;
  sqlite3* db_ = nullptr;
  sqlite3_stmt* insert_ = nullptr;
  bool in_transaction_ = false;
  size_t batch_messages_ = 0;
  double batch_start_ = 0.0;
  double last_metadata_ = 0.0;
  std::vector<TopicState> topics_;     // by handle
  std::map<int, int> file_topic_ids_;  // handle -> topics.id in the current file
  std::vector<FileState> files_;
  uint64_t total_messages_ = 0;
  int64_t total_bytes_ = 0;
  int64_t start_ns_ = 0, end_ns_ = 0;
  RecordingCounters counters_;
  bool closed_ = false;
  uint64_t lost_messages_ = 0;
  uint64_t committed_batches_ = 0;
  // The counts as of the open batch's BEGIN, restored when it rolls back.
  struct Committed {
    std::vector<uint64_t> topic_counts;
    FileState file;
    std::map<int, int> file_topic_ids;
    uint64_t total_messages = 0;
    int64_t total_bytes = 0, start_ns = 0, end_ns = 0;
  } committed_;
};

}  // namespace kerf::record
