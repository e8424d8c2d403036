#include "server/service/tool_session.h"

#include <chrono>

#include "idl/wire.h"
#include "server/service/contained_pipeline.h"

namespace kerf::service {

ToolSession::ToolSession(ToolSessionOptions options, std::unique_ptr<FrameSource> source,
                         std::unique_ptr<FrameTracker> tracker, PublishFn publish,
                         IdentifyFn identify, LogFn log)
    : options_(std::move(options)),
      source_(std::move(source)),
      tracker_(std::move(tracker)),
      publish_(std::move(publish)),
      identify_(std::move(identify)),
      log_(std::move(log)),
      queue_(options_.queue_capacity) {
  if (!log_) log_ = [](int, const std::string&) {};
  source_ = ContainFrameSource(std::move(source_), options_.tool_id, log_);
  tracker_ = ContainFrameTracker(std::move(tracker_), options_.tool_id, log_);
  if (!options_.initial_beam.empty()) {
    target_beam_ = options_.initial_beam;
    target_version_ = options_.initial_version;
    target_changed_ = true;
  }
}

ToolSession::~ToolSession() { Stop(); }

void ToolSession::Start() {
  stop_ = false;
  capture_thread_ = std::thread([this] { CaptureLoop(); });
  process_thread_ = std::thread([this] { ProcessLoop(); });
}

void ToolSession::Stop() {
  {
    std::lock_guard<std::mutex> lock(stop_mutex_);
    stop_ = true;
  }
  stop_cv_.notify_all();
  queue_.Close();
  if (capture_thread_.joinable()) capture_thread_.join();
  if (process_thread_.joinable()) process_thread_.join();
}

bool ToolSession::SleepFor(double seconds) {
  std::unique_lock<std::mutex> lock(stop_mutex_);
  stop_cv_.wait_for(lock, std::chrono::duration<double>(seconds), [&] { return stop_.load(); });
  return !stop_;
}

void ToolSession::SetCamera(int state, const std::string& message) {
  std::lock_guard<std::mutex> lock(mutex_);
  camera_state_ = state;
  camera_message_ = message;
}

void ToolSession::ApplyPriority(const char* thread) {
  if (options_.priority.nice == 0 && !options_.priority.batch && options_.priority.realtime == 0) {
    return;
  }
  const Status s = SetCurrentThreadPriority(options_.priority);
  if (!s.ok()) log_(4, "tool " + options_.tool_id + ": " + thread + " thread: " + s.message());
}

void ToolSession::RecordCost(double published_at, double wall_start, double cpu_start) {
  process_wall_.Add(published_at, wire::NowUnixSeconds() - wall_start);
  process_cpu_.Add(published_at, CurrentThreadCpuSeconds() - cpu_start);
}

void ToolSession::CaptureLoop() {
  ApplyPriority("capture");
  bool open = false;
  while (!stop_) {
    if (!open) {
      SetCamera(kCameraOpening, "");
      Status s = source_->Open();
      if (!s.ok()) {
        SetCamera(kCameraFault, s.message());
        log_(3, "tool " + options_.tool_id + ": cannot open " + source_->uri() + ": " +
                    s.message() + " (retrying)");
        if (!SleepFor(options_.retry_delay_s)) break;
        continue;
      }
      open = true;
      SetCamera(kCameraOk, "");
    }
    Frame frame;
    std::string message;
    const ReadResult r = source_->Read(&frame, &message);
    if (stop_) break;
    if (r == ReadResult::kFrame) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        ++captured_;
      }
      queue_.Push(std::move(frame));
      continue;
    }
    if (r == ReadResult::kBadFrame) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        ++bad_frames_;
        camera_message_ =
            "skipped " + std::to_string(bad_frames_) + " bad frames, the last: " + message;
      }
      log_(4, "tool " + options_.tool_id + ": skipped a bad frame: " + message);
      continue;
    }
    open = false;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      camera_state_ = r == ReadResult::kEnd ? kCameraEnded : kCameraFault;
      camera_message_ = message;
      ++reopens_;
    }
    log_(r == ReadResult::kEnd ? 5 : 3,
         "tool " + options_.tool_id + ": " + message + " (reopening " + source_->uri() + ")");
    if (!SleepFor(r == ReadResult::kEnd ? options_.reopen_delay_s : options_.retry_delay_s)) break;
  }
}

void ToolSession::ProcessLoop() {
  ApplyPriority("processing");
  while (!stop_) {
    std::optional<Frame> frame = queue_.Pop(std::chrono::milliseconds(100));
    if (!frame) continue;
    const double wall_start = wire::NowUnixSeconds();
    const double cpu_start = CurrentThreadCpuSeconds();

    // Apply a pending relocalisation on this thread: the tracker is only ever
    // touched here.
    std::string target;
    uint32_t target_version = 0;
    bool changed = false;
    bool mapping_now = false;
    std::string mapping_beam;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      target = target_beam_;
      target_version = target_version_;
      changed = target_changed_;
      target_changed_ = false;
      if (mapping_) {
        mapping_->AddFrame(*frame);
        state_ = kTrackingMapping;
        mapping_now = true;
        mapping_beam = mapping_beam_;
      }
    }
    if (mapping_now) {
      // While mapping, clients still hear from the tool: state MAPPING, no
      // pose (the map's frame is not fixed until the map is finished).
      PoseOut out;
      out.tool_id = options_.tool_id;
      out.beam_id = mapping_beam;
      out.frame_seq = frame->seq;
      out.exposure_time = frame->exposure_time;
      out.image = frame->payload;
      out.result.state = kTrackingMapping;
      const double published_at = publish_ ? publish_(out) : wire::NowUnixSeconds();
      latency_.Add(published_at, published_at - frame->exposure_time);
      RecordCost(published_at, wall_start, cpu_start);
      std::lock_guard<std::mutex> lock(mutex_);
      ++published_;
      continue;
    }
    if (target == "auto") {
      tracker_->DetectTags(&*frame);
      std::optional<std::pair<std::string, uint32_t>> found;
      if (identify_) found = identify_(frame->marker_ids);
      if (found) {
        Status s = tracker_->SetBeam(found->first, found->second);
        std::lock_guard<std::mutex> lock(mutex_);
        if (s.ok()) {
          // Only if no newer request arrived meanwhile.
          if (target_beam_ == "auto" && !target_changed_) {
            target_beam_ = found->first;
            target_version_ = found->second;
          }
          beam_id_ = found->first;
          map_version_ = found->second;
        } else {
          log_(4, "tool " + options_.tool_id + ": " + s.message());
        }
      } else {
        // Clients still hear from the tool: state RELOCALIZING, no pose.
        {
          std::lock_guard<std::mutex> lock(mutex_);
          beam_id_.clear();
          map_version_ = 0;
          state_ = kTrackingRelocalizing;
        }
        PoseOut out;
        out.tool_id = options_.tool_id;
        out.frame_seq = frame->seq;
        out.exposure_time = frame->exposure_time;
        out.image = frame->payload;
        out.result.state = kTrackingRelocalizing;
        out.result.markers_used = 0;
        const double published_at = publish_ ? publish_(out) : wire::NowUnixSeconds();
        latency_.Add(published_at, published_at - frame->exposure_time);
        RecordCost(published_at, wall_start, cpu_start);
        RecordCost(published_at, wall_start, cpu_start);
        std::lock_guard<std::mutex> lock(mutex_);
        ++published_;
        continue;
      }
    } else if (changed) {
      Status s = tracker_->SetBeam(target, target_version);
      std::lock_guard<std::mutex> lock(mutex_);
      if (s.ok()) {
        beam_id_ = target;
        map_version_ = target_version;
      } else {
        log_(4, "tool " + options_.tool_id + ": " + s.message());
        beam_id_.clear();
      }
    }

    PoseOut out;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      out.beam_id = beam_id_;
      out.map_version = map_version_;
    }
    out.result = tracker_->Track(*frame);
    out.tool_id = options_.tool_id;
    out.frame_seq = frame->seq;
    out.exposure_time = frame->exposure_time;
    out.image = frame->payload;
    const double published_at = publish_ ? publish_(out) : wire::NowUnixSeconds();
    latency_.Add(published_at, published_at - frame->exposure_time);
    RecordCost(published_at, wall_start, cpu_start);
    std::lock_guard<std::mutex> lock(mutex_);
    state_ = out.result.state;
    ++published_;
  }
}

Status ToolSession::Relocalize(const std::string& beam_id, uint32_t map_version) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (mapping_) {
    return Status::Error("tool '" + options_.tool_id + "' is busy mapping beam '" + mapping_beam_ +
                         "'");
  }
  target_beam_ = beam_id;
  target_version_ = map_version;
  target_changed_ = true;
  state_ = kTrackingRelocalizing;
  return Status::Ok();
}

Status ToolSession::BeginMapping(std::unique_ptr<MappingSession> session,
                                 const std::string& beam_id) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (mapping_) {
    return Status::Error("tool '" + options_.tool_id + "' is busy mapping beam '" + mapping_beam_ +
                         "'");
  }
  mapping_ = std::move(session);
  mapping_beam_ = beam_id;
  state_ = kTrackingMapping;
  return Status::Ok();
}

std::unique_ptr<MappingSession> ToolSession::TakeMapping(std::string* beam_id) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (beam_id) *beam_id = mapping_beam_;
  mapping_beam_.clear();
  if (mapping_) state_ = beam_id_.empty() ? kTrackingIdle : kTrackingRelocalizing;
  return std::move(mapping_);
}

bool ToolSession::mapping() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return mapping_ != nullptr;
}

ToolSnapshot ToolSession::Snapshot() const {
  ToolSnapshot s;
  s.latency = latency_.Summarize();
  s.process_wall = process_wall_.Summarize();
  s.process_cpu = process_cpu_.Summarize();
  s.fps_target = options_.fps;
  s.frames_dropped = queue_.dropped();
  s.tool_id = options_.tool_id;
  s.camera_uri = source_->uri();
  std::lock_guard<std::mutex> lock(mutex_);
  s.camera_state = camera_state_;
  s.camera_message = camera_message_;
  s.state = state_;
  s.beam_id = target_beam_ == "auto" && beam_id_.empty() ? "auto" : beam_id_;
  s.map_version = map_version_;
  s.frames_captured = captured_;
  s.frames_published = published_;
  s.camera_reopens = reopens_;
  s.frames_bad = bad_frames_;
  s.mapping = mapping_ != nullptr;
  return s;
}

}  // namespace kerf::service
