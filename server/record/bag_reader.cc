#include "server/record/bag_reader.h"

#include <algorithm>
#include <filesystem>

#include "server/core/atomic_file.h"
#include "server/core/image_source.h"

namespace kerf::record {
namespace fs = std::filesystem;
namespace {

// Read-only, but a WAL left by a killed writer is still applied (SQLite
// needs to create the -shm beside it, so the folder must be writable then).
Status OpenDb(const std::string& path, sqlite3** db) {
  if (sqlite3_open_v2(path.c_str(), db, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) {
    const std::string message = *db ? sqlite3_errmsg(*db) : "out of memory";
    sqlite3_close(*db);
    *db = nullptr;
    return Status::Error("bag file " + path + ": " + message);
  }
  sqlite3_busy_timeout(*db, 2000);
  return Status::Ok();
}

std::string Text(sqlite3_stmt* st, int column) {
  const unsigned char* t = sqlite3_column_text(st, column);
  return t ? reinterpret_cast<const char*>(t) : "";
}

}  // namespace

Status BagReader::Open(const std::string& path, std::unique_ptr<BagReader>* reader) {
  std::unique_ptr<BagReader> r(new BagReader());
  std::error_code ec;
  fs::path folder = path;
  if (!fs::is_directory(folder, ec)) folder = folder.parent_path();
  if (folder.empty()) folder = ".";
  if (!fs::is_directory(folder, ec)) return Status::Error("bag " + path + ": no such folder");
  r->folder_ = folder.string();
  const fs::path metadata = folder / "metadata.yaml";
  std::vector<std::string> listed;
  if (fs::exists(metadata, ec)) {
    std::string text;
    KERF_RETURN_IF_ERROR(ReadFileToString(metadata.string(), &text));
    KERF_RETURN_IF_ERROR(ParseBagMetadata(text, metadata.string(), &r->metadata_));
    for (const BagMetadata::File& f : r->metadata_.files) listed.push_back(f.path);
  }
  // Files metadata.yaml lists, then any other .db3 of the folder (a rotation
  // just before a kill), in natural order.
  std::vector<std::string> others;
  for (const auto& entry : fs::directory_iterator(folder, ec)) {
    const std::string name = entry.path().filename().string();
    if (entry.path().extension() == ".db3" &&
        std::find(listed.begin(), listed.end(), name) == listed.end())
      others.push_back(name);
  }
  std::sort(others.begin(), others.end(), NaturalLess);
  for (const std::string& f : listed) {
    if (!fs::exists(folder / f, ec))
      return Status::Error("bag " + r->folder_ + ": metadata.yaml lists " + f +
                           ", which does not exist");
    r->files_.push_back((folder / f).string());
  }
  for (const std::string& f : others) r->files_.push_back((folder / f).string());
  if (r->files_.empty())
    return Status::Error("bag " + path + ": no .db3 file (not a rosbag2 sqlite3 bag)");
  KERF_RETURN_IF_ERROR(r->Scan());
  KERF_RETURN_IF_ERROR(r->OpenFile(0));
  *reader = std::move(r);
  return Status::Ok();
}

BagReader::~BagReader() { CloseFile(); }

int BagReader::FindTopic(const std::string& name) const {
  for (size_t i = 0; i < topics_.size(); ++i)
    if (topics_[i].info.name == name) return static_cast<int>(i);
  return -1;
}

uint64_t BagReader::message_count() const {
  uint64_t n = 0;
  for (const BagTopicSummary& t : topics_) n += t.message_count;
  return n;
}

Status BagReader::Scan() {
  bool any = false;
  for (const std::string& file : files_) {
    sqlite3* db = nullptr;
    KERF_RETURN_IF_ERROR(OpenDb(file, &db));
    sqlite3_stmt* st = nullptr;
    // A file with no table at all is one a killed writer had just created.
    sqlite3_prepare_v2(db, "SELECT COUNT(*) FROM sqlite_master;", -1, &st, nullptr);
    const bool empty = st && sqlite3_step(st) == SQLITE_ROW && sqlite3_column_int(st, 0) == 0;
    sqlite3_finalize(st);
    st = nullptr;
    if (empty) {
      sqlite3_close(db);
      empty_files_.insert(file);
      continue;
    }
    const char* sql =
        "SELECT t.id, t.name, t.type, t.serialization_format, t.offered_qos_profiles, "
        "COUNT(m.id), MIN(m.timestamp), MAX(m.timestamp) FROM topics t LEFT JOIN messages m "
        "ON m.topic_id = t.id GROUP BY t.id ORDER BY t.id;";
    if (sqlite3_prepare_v2(db, sql, -1, &st, nullptr) != SQLITE_OK) {
      const Status s = Status::Error("bag file " + file + ": " + sqlite3_errmsg(db) +
                                     " (not a rosbag2 sqlite3 file?)");
      sqlite3_close(db);
      return s;
    }
    int rc;
    while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
      BagTopicInfo info;
      info.name = Text(st, 1);
      info.type = Text(st, 2);
      info.serialization_format = Text(st, 3);
      info.offered_qos_profiles = Text(st, 4);
      int index = FindTopic(info.name);
      if (index < 0) {
        topics_.push_back(BagTopicSummary{info, 0, 0, 0, 0});
        index = static_cast<int>(topics_.size() - 1);
      }
      BagTopicSummary& t = topics_[index];
      const uint64_t count = static_cast<uint64_t>(sqlite3_column_int64(st, 5));
      if (count > 0) {
        const int64_t first = sqlite3_column_int64(st, 6), last = sqlite3_column_int64(st, 7);
        t.first_ns = t.message_count == 0 ? first : std::min(t.first_ns, first);
        t.last_ns = std::max(t.last_ns, last);
        start_ns_ = any ? std::min(start_ns_, first) : first;
        end_ns_ = any ? std::max(end_ns_, last) : last;
        any = true;
      }
      t.message_count += count;
    }
    sqlite3_finalize(st);
    const std::string error = sqlite3_errmsg(db);
    sqlite3_close(db);
    if (rc != SQLITE_DONE) return Status::Error("bag file " + file + ": " + error);
  }
  for (BagTopicSummary& t : topics_) {
    const auto d = metadata_.counters.dropped_per_topic.find(t.info.name);
    if (d != metadata_.counters.dropped_per_topic.end()) t.dropped = d->second;
  }
  return Status::Ok();
}

void BagReader::CloseFile() {
  sqlite3_finalize(select_);
  select_ = nullptr;
  sqlite3_close(db_);
  db_ = nullptr;
  file_topics_.clear();
}

Status BagReader::OpenFile(size_t index) {
  CloseFile();
  file_index_ = index;
  if (index >= files_.size()) return Status::Ok();
  if (empty_files_.count(files_[index])) return OpenFile(index + 1);
  KERF_RETURN_IF_ERROR(OpenDb(files_[index], &db_));
  sqlite3_stmt* st = nullptr;
  sqlite3_prepare_v2(db_, "SELECT id, name FROM topics;", -1, &st, nullptr);
  while (st && sqlite3_step(st) == SQLITE_ROW)
    file_topics_[sqlite3_column_int64(st, 0)] = FindTopic(Text(st, 1));
  sqlite3_finalize(st);
  if (sqlite3_prepare_v2(db_,
                         "SELECT topic_id, timestamp, data FROM messages ORDER BY timestamp, id;",
                         -1, &select_, nullptr) != SQLITE_OK)
    return Status::Error("bag file " + files_[index] + ": " + sqlite3_errmsg(db_));
  return Status::Ok();
}

void BagReader::SetFilter(std::set<int> topics) { filter_ = std::move(topics); }

Status BagReader::Next(BagMessage* message, bool* end) {
  *end = false;
  while (file_index_ < files_.size()) {
    const int rc = sqlite3_step(select_);
    if (rc == SQLITE_ROW) {
      const auto t = file_topics_.find(sqlite3_column_int64(select_, 0));
      if (t == file_topics_.end())
        return Status::Error("bag file " + files_[file_index_] + ": message with topic_id " +
                             std::to_string(sqlite3_column_int64(select_, 0)) +
                             " not in the topics table");
      if (!filter_.empty() && !filter_.count(t->second)) continue;
      message->topic = t->second;
      message->timestamp_ns = sqlite3_column_int64(select_, 1);
      const auto* blob = static_cast<const uint8_t*>(sqlite3_column_blob(select_, 2));
      const int size = sqlite3_column_bytes(select_, 2);
      message->data.assign(blob, blob + size);
      return Status::Ok();
    }
    if (rc != SQLITE_DONE)
      return Status::Error("bag file " + files_[file_index_] + ": " + sqlite3_errmsg(db_));
    KERF_RETURN_IF_ERROR(OpenFile(file_index_ + 1));
  }
  *end = true;
  return Status::Ok();
}

Status BagReader::Rewind() { return OpenFile(0); }

}  // namespace kerf::record
