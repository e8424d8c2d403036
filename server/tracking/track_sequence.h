// Tracks a sequence of frames with one Tracker, frame by frame, and sums it
// up: the loop of `kerf track`, `kerf bench track` and the tracking
// benchmarks, so their counts, timings and states mean the same thing.
//
//   Tracker tracker(map, camera, {}, std::move(detector));
//   TrackSequenceSummary summary;
//   KERF_RETURN_IF_ERROR(TrackSequence({}, &tracker, source.get(), on_frame, &summary));
//
// Each frame is converted to 8-bit grey (a view when it already is), given
// to Tracker::ProcessImage at its timestamp and handed with its result to
// `on_frame` (writers, logs, progress), in order.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "server/core/image_source.h"
#include "server/core/status.h"
#include "server/tracking/tracker.h"

namespace kerf {

struct TrackSequenceOptions {
  // Stop after this many frames (-1: at the end of the source).
  int64_t max_frames = -1;
  // Frame i's timestamp, seconds, instead of the source's (e.g. the lines of
  // a ground-truth TUM file). Empty: the source's stamps. A source with more
  // frames than stamps is an error.
  std::vector<double> timestamps;
  // Names used in error messages (e.g. the paths given on the command line).
  std::string input_name = "the input";
  std::string calibration_name = "the calibration";
  std::string timestamps_name = "the timestamps";
  // Set: bad frames (ImageSource::SkippedBadFrame, and frames of another size
  // than the tracker's camera) are handed to it, counted and skipped. Unset:
  // the first one is an error.
  BadFrameFn on_bad_frame;

  Status Check() const;
};

// Counts and per-frame timings of a tracked sequence.
struct TrackSequenceSummary {
  int64_t frames = 0;  // frames tracked
  int64_t tracking = 0, relocalized = 0, lost = 0;
  int64_t full_frame_searches = 0;
  int64_t markers_used = 0;     // summed over frames with a pose
  int64_t outlier_reports = 0;  // rejected mapped markers, summed over frames
  int64_t bad_frames = 0;       // skipped (TrackSequenceOptions::on_bad_frame)
  // Per frame, milliseconds: the tracker's detection and pose stages (wall),
  // their sum, and the thread CPU and wall time of the whole ProcessImage call.
  std::vector<double> detect_ms, pose_ms, detect_and_pose_ms, cpu_ms, wall_ms;
  double wall_s = 0.0;  // the whole loop, frame reading and `on_frame` included

  int64_t tracked() const { return tracking + relocalized; }
  double coverage_percent() const { return frames > 0 ? 100.0 * tracked() / frames : 0.0; }
  double mean_markers_used() const {
    return tracked() > 0 ? static_cast<double>(markers_used) / tracked() : 0.0;
  }
  void Add(const TrackingResult& result, double cpu_ms, double wall_ms);
};

// Called after each frame is tracked; `frame.timestamp` is the one tracked
// at. An error stops the sequence and is returned.
using TrackedFrameFn = std::function<Status(const Frame& frame, const TrackingResult& result)>;

// Reads `source` to its end (or options.max_frames) and tracks every frame.
// A frame whose size is not the tracker camera's is an error (the
// calibration would be wrong for it) unless options.on_bad_frame skips it.
// An exception from the tracker loses that frame (kLost, its message), not
// the sequence. On an error (an unreadable frame, a
// wrong size, `on_frame`'s) the frames tracked before it are already in
// `summary` and were given to `on_frame`.
Status TrackSequence(const TrackSequenceOptions& options, Tracker* tracker, ImageSource* source,
                     const TrackedFrameFn& on_frame, TrackSequenceSummary* summary);

}  // namespace kerf
