// Mapping from an image source: detect the markers of every frame, feed the
// SegmentedMapBuilder, finish with the global bundle adjustment. What `kerf map
// --input ...` and the service's mapping sessions run.
#pragma once

#include <cstdint>
#include <functional>

#include "mapstore/beam_map.h"
#include "server/core/camera.h"
#include "server/core/image_source.h"
#include "server/core/status.h"
#include "server/markers/marker_detector.h"
#include "server/slam/segmented_map_builder.h"

namespace kerf {

struct MapFromImagesOptions {
  SegmentedMapBuilderOptions mapping;
  int64_t max_frames = 0;  // 0 = the whole source
  int64_t frame_step = 1;  // use every n-th frame (fast sweeps of long videos)
  // Frames that do not decode, or whose detection fails, are skipped, counted
  // (MapFromImagesTimings::bad_frames) and handed to this (if set).
  BadFrameFn on_bad_frame;
};

struct MapFromImagesTimings {
  int64_t frames = 0;
  double detect_seconds = 0.0;  // marker detection, all frames
  double track_seconds = 0.0;   // MapBuilder::AddFrame, all frames (local BA, keypoints)
  double finish_seconds = 0.0;  // global BA, quality check, trajectory
  int64_t bad_frames = 0;       // skipped: unreadable images, failed detections
};

// Called after each frame: index, frames known in advance (-1 if not), the
// frame's result.
using MappingProgress =
    std::function<void(int64_t frame_index, int64_t total, const MappingFrameResult& result)>;

// Images must match `camera`'s size; detections of other families are
// ignored. Errors name the source and frame.
Status MapFromImages(const MapFromImagesOptions& options, const Camera& camera, ImageSource* source,
                     MarkerDetector* detector, const MappingProgress& progress, BeamMap* map,
                     SegmentedMappingReport* report, MapFromImagesTimings* timings = nullptr);

}  // namespace kerf
