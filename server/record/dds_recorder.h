// `kerf record`'s engine: subscribes to what any kerfd on the domain
// publishes and hands each sample, still serialized as it came off the wire
// (dds_takecdr: no decode, no re-encode), to a Recorder. The per-tool ROS 2
// topics (rt/kerf/<tool>/pose, and with `image_tools` the camera's
// image/compressed and camera_info) are subscribed as tools appear in
// kerf/status (and for every tool named in image_tools at once).
#pragma once

#include <atomic>
#include <memory>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "server/core/status.h"
#include "server/record/recorder.h"

namespace kerf::record {

struct DdsRecordOptions {
  int32_t domain_id = -1;  // -1: CYCLONEDDS_URI's domain
  // Bag topic names to keep ("/tf", "/kerf/tool_pose", "/kerf/drill/pose");
  // empty = every Kerf topic and the ROS 2 pose topics.
  std::vector<std::string> topics;
  // Tools whose camera images (rt/kerf/<tool>/image/compressed + camera_info)
  // are recorded too (published by `kerf replay` or a kerfd tool with
  // `publish_images`).
  std::vector<std::string> image_tools;
  Status Check() const;
};

class DdsRecorder {
 public:
  // `recorder` must outlive Stop().
  static Status Start(const DdsRecordOptions& options, Recorder* recorder,
                      std::unique_ptr<DdsRecorder>* out);
  ~DdsRecorder();
  void Stop();
  // Samples taken from DDS so far.
  uint64_t received() const { return received_; }

 private:
  struct Impl;
  DdsRecorder() = default;
  void Loop();
  std::unique_ptr<Impl> impl_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<uint64_t> received_{0};
};

}  // namespace kerf::record
