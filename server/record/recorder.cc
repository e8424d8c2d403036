#include "server/record/recorder.h"

#include <pthread.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <chrono>

namespace kerf::record {
namespace {

double SteadyNow() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

size_t QueuedSize(const RecordMessage& m) { return m.encode ? m.estimated_bytes : m.data.size(); }

}  // namespace

Status RecorderOptions::Check() const {
  if (folder.empty()) return Status::Error("recording: no output folder");
  if (queue_messages == 0) return Status::Error("recording: queue_messages must be > 0");
  if (queue_bytes == 0) return Status::Error("recording: queue_bytes must be > 0");
  if (!(retry_period_s > 0)) return Status::Error("recording: retry_period_s must be > 0");
  if (stop_drain_s < 0) return Status::Error("recording: stop_drain_s must be >= 0");
  if (duration_s < 0) return Status::Error("recording: duration must be >= 0");
  return writer.Check().WithContext("recording");
}

Status Recorder::Start(const RecorderOptions& options, std::unique_ptr<Recorder>* recorder) {
  KERF_RETURN_IF_ERROR(options.Check());
  std::unique_ptr<Recorder> r(new Recorder(options));
  KERF_RETURN_IF_ERROR(BagWriter::Create(options.folder, options.writer, &r->writer_));
  r->start_time_ = SteadyNow();
  r->stats_.recording = true;
  r->stats_.folder = options.folder;
  r->thread_ = std::thread([p = r.get()] { p->WriterLoop(); });
  *recorder = std::move(r);
  return Status::Ok();
}

Recorder::~Recorder() { (void)Stop(); }

bool Recorder::DurationOver() const {
  return options_.duration_s > 0 && SteadyNow() - start_time_ >= options_.duration_s;
}

bool Recorder::Push(RecordMessage message) {
  const size_t size = QueuedSize(message);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (stopping_ || DurationOver()) return false;
    if (queue_.size() >= options_.queue_messages ||
        (queued_bytes_ + size > options_.queue_bytes && !queue_.empty())) {
      ++stats_.dropped;
      ++dropped_per_topic_[message.topic->name];
      return false;
    }
    queued_bytes_ += size;
    queue_.push_back(std::move(message));
  }
  cv_.notify_one();
  return true;
}

void Recorder::Fail(const Status& s, uint64_t lost) {
  std::lock_guard<std::mutex> lock(mutex_);
  stats_.write_failures += lost;
  stats_.error = s.message();
}

void Recorder::WriteOne(RecordMessage& m) {
  if (SteadyNow() < next_retry_) {  // after a write error: drop until the retry time
    std::lock_guard<std::mutex> lock(mutex_);
    ++stats_.write_failures;
    return;
  }
  if (m.encode) {
    const Status s = m.encode(&m.data);
    if (!s.ok()) {
      Fail(s.WithContext("encoding a message for " + m.topic->name), 1);
      return;
    }
  }
  auto handle = topic_handles_.find(m.topic->name);
  if (handle == topic_handles_.end()) {
    int h = -1;
    const Status s = writer_->AddTopic(*m.topic, &h);
    if (!s.ok()) {
      Fail(s, 1);
      return;
    }
    handle = topic_handles_.emplace(m.topic->name, h).first;
  }
  const uint64_t lost_before = writer_->lost_messages();
  const Status s = writer_->Write(handle->second, m.timestamp_ns, m.data.data(), m.data.size());
  const uint64_t lost = writer_->lost_messages() - lost_before;
  if (!s.ok()) {
    Fail(s, std::max<uint64_t>(lost, 1));
    next_retry_ = SteadyNow() + options_.retry_period_s;
    batches_at_error_ = writer_->committed_batches();
    return;
  }
  std::lock_guard<std::mutex> lock(mutex_);
  stats_.written = writer_->message_count();
  stats_.bytes = writer_->bytes_written();
  // Recovered once a batch commits after the error (an insert alone says
  // nothing: a full disk fails at COMMIT).
  if (next_retry_ > 0 && writer_->committed_batches() > batches_at_error_) {
    stats_.error.clear();
    next_retry_ = 0.0;
  }
}

void Recorder::WriterLoop() {
  pthread_setname_np(pthread_self(), "kerf-record");  // per-thread CPU in benchmarks
  if (options_.writer_nice != 0)
    setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), options_.writer_nice);
  while (true) {
    RecordMessage m;
    bool have = false;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      cv_.wait_for(lock, std::chrono::milliseconds(50),
                   [this] { return stopping_ || !queue_.empty(); });
      if (stopping_ && !queue_.empty() && SteadyNow() > stop_deadline_) {
        for (const RecordMessage& dropped : queue_) ++dropped_per_topic_[dropped.topic->name];
        stats_.dropped += queue_.size();
        queue_.clear();
        queued_bytes_ = 0;
      }
      RecordingCounters counters;  // for metadata.yaml, the final one included
      counters.dropped = stats_.dropped;
      counters.write_failures = stats_.write_failures;
      counters.last_error = stats_.error;
      counters.dropped_per_topic = dropped_per_topic_;
      writer_->SetCounters(counters);
      if (!queue_.empty()) {
        m = std::move(queue_.front());
        queue_.pop_front();
        queued_bytes_ -= QueuedSize(m);
        have = true;
      } else if (stopping_) {
        break;
      }
    }
    if (have) {
      WriteOne(m);
    } else {
      const uint64_t lost_before = writer_->lost_messages();
      const Status s = writer_->CommitIfDue();
      if (!s.ok()) {
        Fail(s, writer_->lost_messages() - lost_before);
        next_retry_ = SteadyNow() + options_.retry_period_s;
        batches_at_error_ = writer_->committed_batches();
      }
    }
  }
  const uint64_t lost_before = writer_->lost_messages();
  const Status s = writer_->Close();
  std::lock_guard<std::mutex> lock(mutex_);
  if (!s.ok()) {
    stats_.write_failures += writer_->lost_messages() - lost_before;
    stats_.error = s.message();
  }
  stats_.written = writer_->message_count();
  stats_.bytes = writer_->bytes_written();
  stats_.recording = false;
  close_status_ = s;
}

Status Recorder::Stop() {
  if (stopped_.exchange(true)) return close_status_;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
    stop_deadline_ = SteadyNow() + options_.stop_drain_s;
  }
  cv_.notify_one();
  if (thread_.joinable()) thread_.join();
  return close_status_;
}

RecorderStats Recorder::Stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

}  // namespace kerf::record
