// `kerf track` as a function: its options (what the command line sets) and
// RunTrackImpl, which tests and other commands call directly. RunTrack
// (commands.h) only parses argv into TrackCommandOptions.
//
// The run has three stages: LoadTrackInputs (map, calibration, mesh,
// detector, frame source), TrackSequence (server/tracking/track_sequence.h)
// feeding every tracked frame to the outputs (cmd_track_outputs.h: poses,
// frame log, overlay, statistics, progress), and finishing the outputs. A
// new output is a TrackOutput plus an option here.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "mapstore/beam_map.h"
#include "server/core/camera.h"
#include "server/core/image_source.h"
#include "server/core/mesh_contours.h"
#include "server/core/status.h"
#include "server/markers/marker_detector.h"
#include "server/tracking/tracker.h"

namespace kerf::cli {

struct TrackCommandOptions {
  std::string map_path;         // --map: beam map (.kmap), required
  std::string input;            // --input: image folder, video, v4l2:..., synthetic:..., required
  std::string calib_path;       // --calib: camera calibration (OpenCV YAML), required
  std::string out_path;         // -o: poses (TUM; extras in OUTPUT.frames.csv), required
  std::string stats_path;       // --stats: latency percentiles and state counts (JSON)
  std::string overlay_path;     // --overlay: video file or PNG folder of the AR view
  std::string mesh_path;        // --mesh: PLY whose contours the overlay draws
  std::string timestamps_path;  // --timestamps: frame i's timestamp from line i (TUM)
  std::string codebook;         // --stag-codebook: file or folder ("" = search path)
  std::string frame_log_path;   // --frame-log: one JSON line per frame
  ImageSourceOptions source;    // --fps, --start-time (grayscale is set by the run)
  TrackerOptions tracker;       // --full-search-interval, --max-roi-tags, ...
  int64_t max_frames = -1;      // --max-frames (-1: all)
  bool detector_lens = false;   // --detector-lens: the detector gets the calibration
  bool quiet = false;           // -q: no progress on stderr

  // Required paths given, tracker and source options valid.
  Status Check() const;
};

// What the run reads before the first frame.
struct TrackInputs {
  std::shared_ptr<const BeamMap> map;
  Camera camera;
  std::vector<double> timestamps;  // from --timestamps (empty: the source's)
  MeshContours contours;           // from --mesh (empty without)
  bool has_mesh = false;
  std::unique_ptr<MarkerDetector> detector;
  std::unique_ptr<ImageSource> source;
};
// Errors name the file or option that was wrong.
Status LoadTrackInputs(const TrackCommandOptions& options, TrackInputs* inputs);

// Runs `kerf track`; returns the exit code (0: at least one frame tracked and
// every output written). Errors go to stderr prefixed "kerf track: ".
int RunTrackImpl(const TrackCommandOptions& options);

}  // namespace kerf::cli
