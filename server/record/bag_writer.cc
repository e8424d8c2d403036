#include "server/record/bag_writer.h"

#include <chrono>
#include <filesystem>
#include <sstream>

#include "server/core/atomic_file.h"
#include "server/record/bag_metadata.h"

namespace kerf::record {
namespace fs = std::filesystem;

Status BagWriterOptions::Check() const {
  if (max_file_bytes < 0) return Status::Error("max_file_bytes must be >= 0");
  if (max_file_duration_s < 0) return Status::Error("max_file_duration_s must be >= 0");
  if (commit_messages == 0) return Status::Error("commit_messages must be > 0");
  if (!(commit_period_s > 0)) return Status::Error("commit_period_s must be > 0");
  if (!(metadata_period_s > 0)) return Status::Error("metadata_period_s must be > 0");
  return Status::Ok();
}

Status BagWriter::Create(const std::string& folder, const BagWriterOptions& options,
                         std::unique_ptr<BagWriter>* writer) {
  KERF_RETURN_IF_ERROR(options.Check().WithContext("bag writer"));
  std::error_code ec;
  if (fs::exists(folder, ec) && !fs::is_empty(folder, ec))
    return Status::Error("bag " + folder + ": exists and is not empty (choose a new name)");
  fs::create_directories(folder, ec);
  if (ec) return Status::Error("bag " + folder + ": cannot create the folder: " + ec.message());
  std::unique_ptr<BagWriter> w(new BagWriter());
  w->options_ = options;
  w->folder_ = folder;
  w->base_name_ = fs::path(folder).lexically_normal().filename().string();
  if (w->base_name_.empty()) w->base_name_ = fs::path(folder).parent_path().filename().string();
  KERF_RETURN_IF_ERROR(w->OpenFile());
  KERF_RETURN_IF_ERROR(w->WriteMetadata());
  *writer = std::move(w);
  return Status::Ok();
}

BagWriter::~BagWriter() { (void)Close(); }

double BagWriter::Now() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

std::string BagWriter::DbError(const std::string& what) const {
  const std::string file =
      files_.empty() ? folder_ : (fs::path(folder_) / files_.back().relative_path).string();
  return "bag " + file + ": " + what + ": " + (db_ ? sqlite3_errmsg(db_) : "not open");
}

Status BagWriter::Exec(const char* sql) {
  char* message = nullptr;
  const int rc = sqlite3_exec(db_, sql, nullptr, nullptr, &message);
  if (rc != SQLITE_OK) {
    const std::string text = message ? message : sqlite3_errstr(rc);
    sqlite3_free(message);
    const std::string file = (fs::path(folder_) / files_.back().relative_path).string();
    return Status::Error("bag " + file + ": " + text + " (in: " + std::string(sql).substr(0, 40) +
                         ")");
  }
  return Status::Ok();
}

Status BagWriter::OpenFile() {
  FileState file;
  file.relative_path = base_name_ + "_" + std::to_string(files_.size()) + ".db3";
  files_.push_back(file);
  const std::string path = (fs::path(folder_) / file.relative_path).string();
  if (sqlite3_open_v2(path.c_str(), &db_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr) !=
      SQLITE_OK) {
    const Status s = Status::Error(DbError("cannot create"));
    sqlite3_close(db_);
    db_ = nullptr;
    return s;
  }
  // rosbag2's "resilient" storage preset: WAL, synchronous NORMAL. The
  // schema is the one ROS 2 Humble's sqlite3 plugin writes (schema version 3).
  KERF_RETURN_IF_ERROR(Exec("PRAGMA journal_mode=WAL;"));
  KERF_RETURN_IF_ERROR(Exec("PRAGMA synchronous=NORMAL;"));
  // One transaction: a file killed while it is being created has all of
  // the schema or none of it (readers skip a file with no tables).
  KERF_RETURN_IF_ERROR(
      Exec("BEGIN;"
           "CREATE TABLE schema(schema_version INTEGER PRIMARY KEY,ros_distro TEXT NOT NULL);"
           "CREATE TABLE metadata(id INTEGER PRIMARY KEY,metadata_version INTEGER NOT NULL,"
           "metadata TEXT NOT NULL);"
           "CREATE TABLE topics(id INTEGER PRIMARY KEY,name TEXT NOT NULL,type TEXT NOT NULL,"
           "serialization_format TEXT NOT NULL,offered_qos_profiles TEXT NOT NULL);"
           "CREATE TABLE messages(id INTEGER PRIMARY KEY,topic_id INTEGER NOT NULL,"
           "timestamp INTEGER NOT NULL, data BLOB NOT NULL);"
           "CREATE INDEX timestamp_idx ON messages (timestamp ASC);"));
  const std::string schema = "INSERT INTO schema VALUES(3,'" + options_.ros_distro + "');COMMIT;";
  KERF_RETURN_IF_ERROR(Exec(schema.c_str()));
  if (sqlite3_prepare_v2(db_, "INSERT INTO messages (timestamp, topic_id, data) VALUES (?, ?, ?);",
                         -1, &insert_, nullptr) != SQLITE_OK)
    return Status::Error(DbError("prepare insert"));
  file_topic_ids_.clear();
  return Status::Ok();
}

Status BagWriter::CloseFile() {
  if (!db_) return Status::Ok();
  Status s = Commit();
  sqlite3_finalize(insert_);
  insert_ = nullptr;
  // One self-contained .db3 (no -wal beside it) for copying and for ROS 2.
  if (s.ok()) s = Exec("PRAGMA wal_checkpoint(TRUNCATE);");
  if (s.ok()) s = Exec("PRAGMA journal_mode=DELETE;");
  sqlite3_close(db_);
  db_ = nullptr;
  return s;
}

Status BagWriter::AddTopic(const BagTopicInfo& info, int* topic) {
  for (size_t i = 0; i < topics_.size(); ++i) {
    if (topics_[i].info.name == info.name) {
      if (topics_[i].info.type != info.type)
        return Status::Error("bag " + folder_ + ": topic " + info.name + " has type " +
                             topics_[i].info.type + ", not " + info.type);
      *topic = static_cast<int>(i);
      return Status::Ok();
    }
  }
  if (info.name.empty() || info.type.empty())
    return Status::Error("bag " + folder_ + ": a topic needs a name and a type");
  topics_.push_back(TopicState{info, 0});
  *topic = static_cast<int>(topics_.size() - 1);
  return Status::Ok();
}

Status BagWriter::BeginIfNeeded() {
  if (in_transaction_) return Status::Ok();
  KERF_RETURN_IF_ERROR(Exec("BEGIN;"));
  in_transaction_ = true;
  committed_.topic_counts.clear();
  for (const TopicState& t : topics_) committed_.topic_counts.push_back(t.count);
  committed_.file = files_.back();
  committed_.file_topic_ids = file_topic_ids_;
  committed_.total_messages = total_messages_;
  committed_.total_bytes = total_bytes_;
  committed_.start_ns = start_ns_;
  committed_.end_ns = end_ns_;
  batch_messages_ = 0;
  batch_start_ = Now();
  return Status::Ok();
}

Status BagWriter::Write(int topic, int64_t timestamp_ns, const uint8_t* data, size_t size) {
  if (closed_) return Status::Error("bag " + folder_ + ": closed");
  if (topic < 0 || topic >= static_cast<int>(topics_.size()))
    return Status::Error("bag " + folder_ + ": unknown topic handle " + std::to_string(topic));
  // Rotation before the message that would pass a limit.
  const FileState& current = files_.back();
  const bool too_big = options_.max_file_bytes > 0 && current.count > 0 &&
                       current.bytes + static_cast<int64_t>(size) > options_.max_file_bytes;
  const bool too_long = options_.max_file_duration_s > 0 && current.count > 0 &&
                        (timestamp_ns - current.start_ns) * 1e-9 >= options_.max_file_duration_s;
  if (too_big || too_long) {
    KERF_RETURN_IF_ERROR(CloseFile());
    KERF_RETURN_IF_ERROR(OpenFile());
    KERF_RETURN_IF_ERROR(WriteMetadata());
  }
  KERF_RETURN_IF_ERROR(BeginIfNeeded());
  auto id = file_topic_ids_.find(topic);
  if (id == file_topic_ids_.end()) {
    const BagTopicInfo& t = topics_[topic].info;
    sqlite3_stmt* st = nullptr;
    sqlite3_prepare_v2(db_,
                       "INSERT INTO topics (name, type, serialization_format, "
                       "offered_qos_profiles) VALUES (?, ?, ?, ?);",
                       -1, &st, nullptr);
    sqlite3_bind_text(st, 1, t.name.c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(st, 2, t.type.c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(st, 3, t.serialization_format.c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(st, 4, t.offered_qos_profiles.c_str(), -1, SQLITE_TRANSIENT);
    const int rc = sqlite3_step(st);
    sqlite3_finalize(st);
    if (rc != SQLITE_DONE) return Status::Error(DbError("insert topic " + t.name));
    id = file_topic_ids_.emplace(topic, static_cast<int>(sqlite3_last_insert_rowid(db_))).first;
  }
  sqlite3_reset(insert_);
  sqlite3_bind_int64(insert_, 1, timestamp_ns);
  sqlite3_bind_int(insert_, 2, id->second);
  sqlite3_bind_blob64(insert_, 3, data, size, SQLITE_STATIC);
  if (sqlite3_step(insert_) != SQLITE_DONE) {
    const Status s = Status::Error(DbError("insert message on " + topics_[topic].info.name));
    sqlite3_reset(insert_);
    return s;
  }
  sqlite3_clear_bindings(insert_);
  ++batch_messages_;
  FileState& file = files_.back();
  if (file.count == 0) file.start_ns = timestamp_ns;
  file.end_ns = std::max(file.end_ns, timestamp_ns);
  ++file.count;
  file.bytes += static_cast<int64_t>(size);
  if (total_messages_ == 0) start_ns_ = timestamp_ns;
  start_ns_ = std::min(start_ns_, timestamp_ns);
  end_ns_ = std::max(end_ns_, timestamp_ns);
  ++total_messages_;
  total_bytes_ += static_cast<int64_t>(size);
  ++topics_[topic].count;
  if (batch_messages_ >= options_.commit_messages) return Commit();
  return CommitIfDue();
}

Status BagWriter::Commit() {
  if (in_transaction_) {
    in_transaction_ = false;
    const Status s = Exec("COMMIT;");
    if (!s.ok()) {
      // Disk full, I/O error: the batch is lost; the file stays as it was.
      (void)Exec("ROLLBACK;");
      lost_messages_ += batch_messages_;
      for (size_t i = 0; i < topics_.size(); ++i)
        topics_[i].count = i < committed_.topic_counts.size() ? committed_.topic_counts[i] : 0;
      files_.back() = committed_.file;
      file_topic_ids_ = committed_.file_topic_ids;
      total_messages_ = committed_.total_messages;
      total_bytes_ = committed_.total_bytes;
      start_ns_ = committed_.start_ns;
      end_ns_ = committed_.end_ns;
      batch_messages_ = 0;
      return s;
    }
    ++committed_batches_;
  }
  if (Now() - last_metadata_ >= options_.metadata_period_s) return WriteMetadata();
  return Status::Ok();
}

Status BagWriter::CommitIfDue() {
  if (in_transaction_ && Now() - batch_start_ >= options_.commit_period_s) return Commit();
  if (!in_transaction_ && Now() - last_metadata_ >= options_.metadata_period_s)
    return WriteMetadata();
  return Status::Ok();
}

Status BagWriter::WriteMetadata() {
  last_metadata_ = Now();
  BagMetadata m;
  m.storage_identifier = "sqlite3";
  m.start_ns = start_ns_;
  m.duration_ns = end_ns_ - start_ns_;
  m.message_count = total_messages_;
  for (const TopicState& t : topics_) {
    BagMetadata::Topic mt;
    mt.info = t.info;
    mt.message_count = t.count;
    m.topics.push_back(mt);
  }
  for (const FileState& f : files_) {
    BagMetadata::File mf;
    mf.path = f.relative_path;
    mf.start_ns = f.start_ns;
    mf.duration_ns = f.end_ns - f.start_ns;
    mf.message_count = f.count;
    m.files.push_back(mf);
  }
  m.counters = counters_;
  return WriteFileAtomically((fs::path(folder_) / "metadata.yaml").string(), FormatBagMetadata(m))
      .WithContext("bag " + folder_);
}

Status BagWriter::Close() {
  if (closed_) return Status::Ok();
  closed_ = true;
  Status s = CloseFile();
  const Status m = WriteMetadata();
  return s.ok() ? m : s;
}

}  // namespace kerf::record
