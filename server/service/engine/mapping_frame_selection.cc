#include "server/service/engine/mapping_frame_selection.h"

#include <limits>
#include <opencv2/imgproc.hpp>

namespace kerf::service {

MappingFrameSelection::MappingFrameSelection(size_t capacity)
    : capacity_(capacity < 3 ? 3 : capacity) {}

cv::Mat MappingFrameSelection::Thumbnail(const Frame& frame) {
  const auto image = std::static_pointer_cast<const cv::Mat>(frame.payload);
  if (!image || image->empty()) return cv::Mat();
  cv::Mat small;
  cv::resize(*image, small, cv::Size(32, 18), 0, 0, cv::INTER_AREA);
  if (small.channels() == 3) cv::cvtColor(small, small, cv::COLOR_BGR2GRAY);
  if (small.channels() == 4) cv::cvtColor(small, small, cv::COLOR_BGRA2GRAY);
  if (small.depth() != CV_8U) small.convertTo(small, CV_8U);
  return small;
}

double MappingFrameSelection::ViewChange(const cv::Mat& a, const cv::Mat& b) {
  // Unknown content (no image): treat as a large change, so such frames are
  // kept rather than thinned.
  if (a.empty() || b.empty() || a.size() != b.size() || a.type() != b.type()) return 255.0;
  cv::Mat diff;
  cv::absdiff(a, b, diff);
  return cv::mean(diff)[0];
}

bool MappingFrameSelection::Push(Frame frame) {
  Entry entry;
  entry.thumbnail = Thumbnail(frame);  // outside the lock: the worker keeps popping
  entry.frame = std::move(frame);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (closed_) return false;
    ++received_;
    items_.push_back(std::move(entry));
    if (items_.size() > capacity_) LeaveOneOut();
  }
  cv_.notify_one();
  return true;
}

void MappingFrameSelection::LeaveOneOut() {
  // The interior frame whose neighbours differ least: leaving it out loses
  // the least view. Ties go to the older frame (the newest is still moving).
  size_t best = 1;
  double best_change = std::numeric_limits<double>::infinity();
  for (size_t i = 1; i + 1 < items_.size(); ++i) {
    const double change = ViewChange(items_[i - 1].thumbnail, items_[i + 1].thumbnail);
    if (change < best_change) {
      best_change = change;
      best = i;
    }
  }
  items_.erase(items_.begin() + static_cast<std::ptrdiff_t>(best));
  ++left_out_;
}

std::optional<Frame> MappingFrameSelection::Pop(std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> lock(mutex_);
  cv_.wait_for(lock, timeout, [&] { return closed_ || !items_.empty(); });
  if (items_.empty()) return std::nullopt;
  Frame frame = std::move(items_.front().frame);
  items_.pop_front();
  return frame;
}

void MappingFrameSelection::Close() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    closed_ = true;
  }
  cv_.notify_all();
}

uint64_t MappingFrameSelection::received() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return received_;
}
uint64_t MappingFrameSelection::left_out() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return left_out_;
}
size_t MappingFrameSelection::size() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return items_.size();
}

}  // namespace kerf::service
