// What `kerf track` writes: one TrackOutput per output, each shown every
// tracked frame in order and then the sequence's summary. Files are written
// in Finish() (atomically: temporary name, then rename), so a failed run
// leaves no half-written output.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "server/core/image_source.h"
#include "server/core/status.h"
#include "server/tracking/track_sequence.h"
#include "server/tracking/tracker.h"
#include "tools/kerf/cmd_track.h"

namespace kerf::cli {

class TrackOutput {
 public:
  virtual ~TrackOutput() = default;
  virtual Status Add(const Frame& frame, const TrackingResult& result) = 0;
  // After the last frame.
  virtual Status Finish(const TrackSequenceSummary& summary) = 0;
};

// The outputs `options` asks for, in the order they are finished: the
// progress line (unless --quiet), the overlay (--overlay), the poses (-o), the
// frame log (--frame-log) and the statistics (--stats). `inputs` must outlive
// them.
std::vector<std::unique_ptr<TrackOutput>> MakeTrackOutputs(const TrackCommandOptions& options,
                                                           const TrackInputs& inputs);

}  // namespace kerf::cli
