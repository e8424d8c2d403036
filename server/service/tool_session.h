// One tool's pipeline: a capture thread (the source paces it) feeds a bounded
// drop-oldest queue; a processing thread tracks each frame and publishes the
// pose. A slow tool never delays another (each has its own threads), and a
// tool that falls behind works on the newest frame and counts the drops.
// Camera faults and file ends are reported in the status and the source is
// reopened; Stop() is prompt (every wait is bounded).
#pragma once

#include <atomic>
#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <utility>

#include "server/service/bounded_queue.h"
#include "server/service/frame_source.h"
#include "server/service/latency_stats.h"
#include "server/service/mapping_backend.h"
#include "server/service/thread_priority.h"

namespace kerf::service {

struct ToolSessionOptions {
  std::string tool_id;
  size_t queue_capacity = 2;    // frames between capture and tracking
  double retry_delay_s = 1.0;   // after a camera fault or failed open
  double reopen_delay_s = 0.2;  // after a file/sequence ended
  // The beam to track when the session starts ("" = idle until a relocalize
  // request, "auto" = identify from the tags seen).
  std::string initial_beam;
  // Its version (the catalogue's current one), so the first poses name it.
  uint32_t initial_version = 0;
  // The source's configured rate (0: unknown): the per-frame budget the
  // status compares the measured costs with.
  double fps = 0.0;
  // The capture and processing threads' priority (thread_priority.h).
  ThreadPriority priority;
};

// What the session hands to the publisher for each tracked frame.
struct PoseOut {
  std::string tool_id;
  std::string beam_id;
  uint32_t map_version = 0;
  uint64_t frame_seq = 0;
  double exposure_time = 0.0;
  TrackResult result;
  // The frame's image (image sources; null for pose-only ones): shared, not
  // copied, for in-process observers such as the web view's AR stream.
  std::shared_ptr<const void> image;
};

// Camera states, as kerf CAMERA_* (idl/kerf.idl).
inline constexpr int kCameraOk = 0;
inline constexpr int kCameraOpening = 1;
inline constexpr int kCameraFault = 2;
inline constexpr int kCameraEnded = 3;

struct ToolSnapshot {
  std::string tool_id;
  std::string camera_uri;
  int camera_state = kCameraOpening;
  std::string camera_message;
  int state = kTrackingIdle;
  std::string beam_id;  // "auto" while identifying
  uint32_t map_version = 0;
  LatencyStats::Summary latency;  // exposure -> publish
  uint64_t frames_captured = 0;
  uint64_t frames_published = 0;
  uint64_t frames_dropped = 0;
  uint32_t camera_reopens = 0;
  bool mapping = false;
  uint64_t frames_bad = 0;  // frames that did not decode, skipped (ReadResult::kBadFrame)
  // Per-frame costs of the processing thread (pop -> published): wall time
  // and the thread's CPU time, over the latency window.
  double fps_target = 0.0;
  LatencyStats::Summary process_wall;
  LatencyStats::Summary process_cpu;
};

class ToolSession {
 public:
  // Publishes one pose; returns the publish time (Unix s) for the latency.
  using PublishFn = std::function<double(const PoseOut&)>;
  // "auto": the beam (id, version) owning the tags seen, if any.
  using IdentifyFn =
      std::function<std::optional<std::pair<std::string, uint32_t>>(const std::vector<int>&)>;
  // Logs events (camera faults, reopen) with a level (syslog numbers).
  using LogFn = std::function<void(int level, const std::string& message)>;

  ToolSession(ToolSessionOptions options, std::unique_ptr<FrameSource> source,
              std::unique_ptr<FrameTracker> tracker, PublishFn publish, IdentifyFn identify,
              LogFn log);
  ~ToolSession();  // stops

  void Start();
  void Stop();

  const std::string& tool_id() const { return options_.tool_id; }

  // Relocalize against `beam_id` at `map_version`, or "auto". Fails (busy)
  // while the tool is mapping.
  Status Relocalize(const std::string& beam_id, uint32_t map_version);
  // Routes the tool's frames to `session` until TakeMapping(). Busy when
  // already mapping.
  Status BeginMapping(std::unique_ptr<MappingSession> session, const std::string& beam_id);
  // Detaches the mapping session (null if the tool was not mapping).
  std::unique_ptr<MappingSession> TakeMapping(std::string* beam_id);
  bool mapping() const;

  ToolSnapshot Snapshot() const;

 private:
  void CaptureLoop();
  void ProcessLoop();
  void SetCamera(int state, const std::string& message);
  void ApplyPriority(const char* thread);
  // Per-frame cost of the frame popped at `wall_start` / `cpu_start`.
  void RecordCost(double published_at, double wall_start, double cpu_start);
  bool SleepFor(double seconds);  // false when stopping

  ToolSessionOptions options_;
  std::unique_ptr<FrameSource> source_;
  std::unique_ptr<FrameTracker> tracker_;
  PublishFn publish_;
  IdentifyFn identify_;
  LogFn log_;
  BoundedQueue<Frame> queue_;
  LatencyStats latency_;
  LatencyStats process_wall_;  // seconds per frame, pop -> published
  LatencyStats process_cpu_;   // the processing thread's CPU seconds per frame

  std::atomic<bool> stop_{false};
  std::thread capture_thread_;
  std::thread process_thread_;
  std::mutex stop_mutex_;
  std::condition_variable stop_cv_;

  mutable std::mutex mutex_;  // guards everything below
  std::string target_beam_;   // requested: "", "auto" or a beam id
  uint32_t target_version_ = 0;
  bool target_changed_ = false;
  std::string beam_id_;  // tracked now
  uint32_t map_version_ = 0;
  int state_ = kTrackingIdle;
  int camera_state_ = kCameraOpening;
  std::string camera_message_;
  uint64_t captured_ = 0;
  uint64_t published_ = 0;
  uint32_t reopens_ = 0;
  uint64_t bad_frames_ = 0;
  std::unique_ptr<MappingSession> mapping_;
  std::string mapping_beam_;
};

}  // namespace kerf::service
