#include "server/slam/map_from_images.h"

#include <chrono>
#include <string>

namespace kerf {
namespace {
double Since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

Status MapFromImages(const MapFromImagesOptions& options, const Camera& camera, ImageSource* source,
                     MarkerDetector* detector, const MappingProgress& progress, BeamMap* map,
                     SegmentedMappingReport* report, MapFromImagesTimings* timings) {
  if (options.frame_step < 1) return Status::Error("mapping: frame_step must be >= 1");
  MapFromImagesTimings t;
  SegmentedMapBuilder builder(camera, options.mapping);
  const int64_t total = source->FrameCount();
  auto skip_bad_frame = [&](const Status& why) {
    ++t.bad_frames;
    if (options.on_bad_frame) options.on_bad_frame(why);
  };
  for (int64_t n = 0;; ++n) {
    if (options.max_frames > 0 && t.frames >= options.max_frames) break;
    Frame frame;
    bool end = false;
    KERF_RETURN_IF_ERROR(
        NextGoodFrame(source, &frame, &end, skip_bad_frame).WithContext(source->Description()));
    if (end) break;
    if (n % options.frame_step != 0) continue;
    if (frame.image.cols != camera.width || frame.image.rows != camera.height) {
      return Status::Error(source->Description() + ": frame " + std::to_string(frame.index) +
                           " is " + std::to_string(frame.image.cols) + "x" +
                           std::to_string(frame.image.rows) + " but the calibration is for " +
                           std::to_string(camera.width) + "x" + std::to_string(camera.height));
    }
    auto t0 = std::chrono::steady_clock::now();
    std::vector<MarkerDetection> detections;
    try {
      detections = detector->Detect(frame.image);
    } catch (const std::exception& e) {
      skip_bad_frame(Status::Error(source->Description() + ": frame " +
                                   std::to_string(frame.index) + ": detection threw: " + e.what()));
      continue;
    }
    t.detect_seconds += Since(t0);
    std::vector<MarkerObservation> observations;
    for (const MarkerDetection& d : detections) {
      if (!d.family.empty() && d.family != options.mapping.builder.family) continue;
      observations.push_back({d.id, d.corners});
    }
    t0 = std::chrono::steady_clock::now();
    const MappingFrameResult result =
        builder.AddFrame(frame.index, frame.timestamp, observations, frame.image);
    t.track_seconds += Since(t0);
    ++t.frames;
    if (progress) progress(frame.index, total, result);
  }
  if (t.frames == 0) {
    return Status::Error(source->Description() + ": no frames" +
                         (t.bad_frames > 0
                              ? " that decode (" + std::to_string(t.bad_frames) + " bad)"
                              : std::string()));
  }
  const auto t0 = std::chrono::steady_clock::now();
  const Status status = builder.Finish(map, report);
  t.finish_seconds = Since(t0);
  if (timings) *timings = t;
  return status;
}

}  // namespace kerf
