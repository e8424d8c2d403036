// Reads a bag written by BagWriter (or by `ros2 bag record` with the sqlite3
// storage): every .db3 of the folder in order, messages in timestamp order.
// Counts come from the .db3 files themselves, so a recording that was killed
// (metadata.yaml older than the data) reads in full up to its last commit.
#pragma once

#include <sqlite3.h>

#include <cstdint>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "server/core/status.h"
#include "server/record/bag_metadata.h"

namespace kerf::record {

struct BagMessage {
  int topic = -1;             // index into BagReader::topics()
  int64_t timestamp_ns = 0;   // the bag's timestamp (receive/record time)
  std::vector<uint8_t> data;  // serialized (CDR with its 4-byte header)
};

struct BagTopicSummary {
  BagTopicInfo info;
  uint64_t message_count = 0;
  int64_t first_ns = 0, last_ns = 0;
  uint64_t dropped = 0;  // kerf_recording.dropped_per_topic
};

class BagReader {
 public:
  // `path`: the bag folder, its metadata.yaml or one of its .db3 files.
  static Status Open(const std::string& path, std::unique_ptr<BagReader>* reader);
  ~BagReader();
  BagReader(const BagReader&) = delete;
  BagReader& operator=(const BagReader&) = delete;

  const std::string& folder() const { return folder_; }
  const std::vector<BagTopicSummary>& topics() const { return topics_; }
  // Index of a topic by bag name, -1 if absent.
  int FindTopic(const std::string& name) const;
  const BagMetadata& metadata() const { return metadata_; }
  const std::vector<std::string>& files() const { return files_; }
  uint64_t message_count() const;
  int64_t start_ns() const { return start_ns_; }
  int64_t end_ns() const { return end_ns_; }

  // Only these topics (indexes) from Next(); empty = all.
  void SetFilter(std::set<int> topics);
  // The next message in timestamp order; *end at the end of the last file.
  Status Next(BagMessage* message, bool* end);
  // Back to the first message.
  Status Rewind();

 private:
  BagReader() = default;
  Status Scan();  // topics and counts of every file
  Status OpenFile(size_t index);
  void CloseFile();

  std::string folder_;
  BagMetadata metadata_;
  std::vector<std::string> files_;  // absolute paths, in order
  std::vector<BagTopicSummary> topics_;
  int64_t start_ns_ = 0, end_ns_ = 0;
  std::set<int> filter_;
  size_t file_index_ = 0;
  sqlite3* db_ = nullptr;
  sqlite3_stmt* select_ = nullptr;
  std::map<int64_t, int> file_topics_;
  std::set<std::string>
      empty_files_;  // created, no schema yet (a kill)  // topics.id in the open file -> index
};

}  // namespace kerf::record
