#include "server/slam/mapping_detection.h"

#include <algorithm>

namespace kerf {

MappingDetection::MappingDetection(MarkerDetector* detector, MappingDetectionOptions options)
    : detector_(detector), options_(options) {}

std::vector<MarkerDetection> MappingDetection::Detect(const cv::Mat& image) {
  ++stats_.frames;
  const bool roi = options_.roi && frames_since_full_ + 1 < options_.full_search_interval &&
                   int(previous_.size()) >= options_.min_tags_for_roi;
  std::vector<MarkerDetection> found;
  bool full = !roi;
  if (roi) {
    std::vector<std::array<Eigen::Vector2d, 4>> quads;
    quads.reserve(previous_.size());
    for (const MarkerDetection& d : previous_) quads.push_back(d.corners);
    found = DetectInEachRegion(
        detector_, image,
        CompactRegions(quads, image.size(), options_.roi_margin, options_.roi_merge_max_waste));
    int refound = 0;
    for (const MarkerDetection& d : found) {
      refound += std::any_of(previous_.begin(), previous_.end(),
                             [&](const MarkerDetection& p) { return p.id == d.id; });
    }
    if (refound < options_.min_found_fraction * double(previous_.size())) {
      ++stats_.retried_frames;
      full = true;
    }
  }
  if (full) {
    found = detector_->Detect(image);
    ++stats_.full_frames;
  }
  frames_since_full_ = full ? 0 : frames_since_full_ + 1;
  previous_ = found;
  return found;
}

}  // namespace kerf
