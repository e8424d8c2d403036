// The frames in front of a live mapping session's worker. While the worker
// keeps up, every frame is mapped in order. When it falls behind (a busy
// machine: the mapper runs below the tools' pipelines), the buffer fills and
// a frame has to go; dropping the oldest (as the tools' queues do) cuts whole
// stretches out of the sweep, so the map falls apart into segments that
// cannot be merged (#13: 126 of 204 frames dropped, 96 of 206 tags mapped).
// Instead the buffer leaves out the frame that adds the least view: the
// interior frame whose two neighbours look most alike (mean absolute
// difference of 32x18 grey thumbnails, taken when the frame arrives), so the
// frames kept stay spread over the sweep by how much the view changed. A
// camera held still is thinned first; a fast pan keeps its frames. The
// newest and oldest frames are never left out (the sweep's ends).
//
// Threads: Push() from the tool's pipeline thread (costs one thumbnail,
// ~0.1 ms for 1280x720), Pop() from the mapping worker.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <mutex>
#include <opencv2/core.hpp>
#include <optional>

#include "server/service/frame_source.h"

namespace kerf::service {

class MappingFrameSelection {
 public:
  explicit MappingFrameSelection(size_t capacity);

  // Adds a frame (its payload a cv::Mat, shared not copied). When full, one
  // frame is left out as described above. False after Close().
  bool Push(Frame frame);
  // The oldest kept frame; empty after `timeout` or when closed and drained.
  std::optional<Frame> Pop(std::chrono::milliseconds timeout);
  void Close();

  uint64_t received() const;
  uint64_t left_out() const;
  size_t size() const;
  size_t capacity() const { return capacity_; }

  // Mean absolute difference (0-255) of two thumbnails: the view change.
  static double ViewChange(const cv::Mat& a, const cv::Mat& b);
  static cv::Mat Thumbnail(const Frame& frame);

 private:
  struct Entry {
    Frame frame;
    cv::Mat thumbnail;  // CV_8U, 32x18 (empty for non-image payloads)
  };
  void LeaveOneOut();  // under mutex_, items_.size() >= 3

  const size_t capacity_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<Entry> items_;
  uint64_t received_ = 0;
  uint64_t left_out_ = 0;
  bool closed_ = false;
};

}  // namespace kerf::service
