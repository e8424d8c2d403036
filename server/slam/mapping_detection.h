// Marker detection for mapping sweeps: the whole image on every
// `full_search_interval`-th frame, and in between only around the tags the
// previous frame found (ROI detection, as the tracker does against a map).
// A hand-held sweep at 30 fps moves a tag by a fraction of its size per
// frame, so the neighbourhoods re-find it; tags entering the view wait at
// most `full_search_interval - 1` frames, which costs nothing since a new
// tag needs several views before it joins the map anyway.
//
//   MappingDetection detection(detector, MappingDetectionOptions());
//   for (each frame) observations = detection.Detect(frame.image);
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

#include "server/markers/marker_detector.h"

namespace kerf {

struct MappingDetectionOptions {
  bool roi = true;               // false: every frame in full
  int full_search_interval = 3;  // every n-th frame in full (1 = always)
  // Region around each tag of the previous frame, times the tag's larger
  // side on every side: 0.5 re-finds a tag that moved by half its size.
  double roi_margin = 0.5;
  double roi_merge_max_waste = 1.25;  // CompactRegions (marker_detector.h)
  int min_tags_for_roi = 4;           // fewer found last frame: search in full
  // Fewer of the previous frame's tags re-found than this share: the same
  // frame is searched again in full (fast turn, occlusion, a jump).
  double min_found_fraction = 0.7;
};

struct MappingDetectionStats {
  int64_t frames = 0;
  int64_t full_frames = 0;     // searched in full (planned or as a retry)
  int64_t retried_frames = 0;  // ROI search found too few, searched again in full
};

class MappingDetection {
 public:
  // `detector` must outlive this object.
  MappingDetection(MarkerDetector* detector, MappingDetectionOptions options);

  std::vector<MarkerDetection> Detect(const cv::Mat& image);
  const MappingDetectionStats& stats() const { return stats_; }

 private:
  MarkerDetector* detector_;
  MappingDetectionOptions options_;
  std::vector<MarkerDetection> previous_;
  int64_t frames_since_full_ = 0;
  MappingDetectionStats stats_;
};

}  // namespace kerf
