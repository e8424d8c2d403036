// `kerf track`: track a camera against a stored beam map, frame by frame
// (server/tracking/tracker.h), writing T_beam_camera per tracked frame as TUM
// with Kerf's extra columns, latency statistics and an optional AR overlay
// video. Parsing only; the run is RunTrackImpl (cmd_track.h).
#include "tools/kerf/cmd_track.h"

#include <CLI/CLI.hpp>
#include <cstdio>

#include "mapstore/map_file.h"
#include "server/core/calibration_io.h"
#include "server/core/sample_stats.h"
#include "server/core/triangle_mesh.h"
#include "server/core/tum_trajectory.h"
#include "server/tracking/track_sequence.h"
#include "tools/kerf/cli_checks.h"
#include "tools/kerf/cmd_track_outputs.h"
#include "tools/kerf/commands.h"

namespace kerf::cli {

Status TrackCommandOptions::Check() const {
  if (map_path.empty()) return Status::Error("--map is required");
  if (input.empty()) return Status::Error("--input is required");
  if (calib_path.empty()) return Status::Error("--calib is required");
  if (out_path.empty()) return Status::Error("-o/--output is required");
  if (max_frames < -1) return Status::Error("--max-frames must be >= 0");
  KERF_RETURN_IF_ERROR(source.Check());
  std::string error;
  if (!tracker.Check(&error)) return Status::Error(error);
  return Status::Ok();
}

Status LoadTrackInputs(const TrackCommandOptions& options, TrackInputs* inputs) {
  auto map = std::make_shared<BeamMap>();
  KERF_RETURN_IF_ERROR(ReadMapFile(options.map_path, map.get()));
  if (map->markers.empty()) return Status::Error(options.map_path + ": the map has no markers");
  inputs->map = map;
  CalibrationSource calibration;
  KERF_RETURN_IF_ERROR(ReadCalibration(options.calib_path, &inputs->camera, &calibration));
  std::fprintf(stderr, "%s\n", DescribeCalibration(inputs->camera, calibration).c_str());
  if (!options.timestamps_path.empty()) {
    std::vector<TumPose> stamps;
    KERF_RETURN_IF_ERROR(ReadTumTrajectory(options.timestamps_path, &stamps));
    for (const TumPose& p : stamps) inputs->timestamps.push_back(p.timestamp);
  }
  if (!options.mesh_path.empty()) {
    TriangleMesh mesh;
    KERF_RETURN_IF_ERROR(ReadPly(options.mesh_path, &mesh));
    inputs->contours = ComputeMeshContours(mesh);
    inputs->has_mesh = true;
  }
  MarkerDetectorOptions detector_options;
  detector_options.family = map->family;
  detector_options.stag_codebook_path = options.codebook;
  if (options.detector_lens) detector_options.camera = inputs->camera;
  KERF_RETURN_IF_ERROR(
      CreateMarkerDetector(detector_options, &inputs->detector)
          .WithContext("marker family '" + map->family + "' of " + options.map_path));
  ImageSourceOptions source_options = options.source;
  source_options.grayscale = options.overlay_path.empty();  // the overlay draws in colour
  return OpenImageSource(options.input, source_options, &inputs->source);
}

int RunTrackImpl(const TrackCommandOptions& options) {
  auto fail = [](const Status& s) {
    std::fprintf(stderr, "kerf track: %s\n", s.message().c_str());
    return 1;
  };
  if (Status s = options.Check(); !s.ok()) return fail(s);
  TrackInputs inputs;
  if (Status s = LoadTrackInputs(options, &inputs); !s.ok()) return fail(s);

  const std::vector<std::unique_ptr<TrackOutput>> outputs = MakeTrackOutputs(options, inputs);
  Tracker tracker(inputs.map, inputs.camera, options.tracker, std::move(inputs.detector));
  TrackSequenceOptions sequence;
  sequence.max_frames = options.max_frames;
  sequence.timestamps = inputs.timestamps;
  sequence.input_name = options.input;
  sequence.calibration_name = options.calib_path;
  sequence.timestamps_name = options.timestamps_path;
  // Bad frames (unreadable files, another size) are named and skipped; an
  // error that ends the input early still writes what was tracked before it.
  sequence.on_bad_frame = [](const Status& why) {
    std::fprintf(stderr, "kerf track: skipped a bad frame: %s\n", why.message().c_str());
  };
  TrackSequenceSummary summary;
  const Status tracked = TrackSequence(
      sequence, &tracker, inputs.source.get(),
      [&](const Frame& frame, const TrackingResult& result) {
        for (const auto& output : outputs) KERF_RETURN_IF_ERROR(output->Add(frame, result));
        return Status::Ok();
      },
      &summary);
  if (summary.frames == 0) {
    return fail(!tracked.ok() ? tracked
                : summary.bad_frames > 0
                    ? Status::Error(options.input + ": no readable frames (" +
                                    std::to_string(summary.bad_frames) + " bad)")
                    : Status::Error(options.input + ": no frames"));
  }
  for (const auto& output : outputs) {
    if (Status s = output->Finish(summary); !s.ok()) return fail(s);
  }
  std::printf(
      "kerf track: %lld frames, %lld tracking, %lld relocalized, %lld lost; median %.2f ms "
      "(p99 %.2f) detection+pose; wrote %s\n",
      static_cast<long long>(summary.frames), static_cast<long long>(summary.tracking),
      static_cast<long long>(summary.relocalized), static_cast<long long>(summary.lost),
      Percentile(summary.detect_and_pose_ms, 0.5), Percentile(summary.detect_and_pose_ms, 0.99),
      options.out_path.c_str());
  if (!tracked.ok()) {
    std::fprintf(stderr, "kerf track: the input ended early: %s (wrote the %lld frames before)\n",
                 tracked.message().c_str(), static_cast<long long>(summary.frames));
    return 1;
  }
  if (summary.tracked() == 0) {
    std::fprintf(stderr, "kerf track: no frame could be tracked against %s\n",
                 options.map_path.c_str());
    return 1;
  }
  return 0;
}

int RunTrack(int argc, char** argv) {
  CLI::App app{
      "Track a camera against a stored beam map (markers only). Writes one TUM line per tracked "
      "frame: timestamp tx ty tz qx qy qz qw (T_beam_camera; lost frames have no line), and "
      "beside it OUTPUT.frames.csv: timestamp,markers_used,rms_px,state (tracking or "
      "relocalized).",
      "kerf track"};
  TrackCommandOptions o;
  bool no_roi = false;
  app.add_option("--map", o.map_path, "beam map (.kmap)")->required();
  app.add_option("--input", o.input,
                 "frames: an image folder (or DIR/*.png), a video file, or v4l2:/dev/videoN")
      ->required();
  app.add_option("--calib", o.calib_path,
                 "camera calibration (OpenCV/TSLAM YAML, ROS camera_info, Kalibr camchain)")
      ->required();
  app.add_option("-o,--output", o.out_path, "poses (TUM, 8 columns; extras in the .frames.csv)")
      ->required();
  app.add_option("--stats", o.stats_path, "write latency percentiles and state counts (JSON)");
  app.add_option("--overlay", o.overlay_path,
                 "AR overlay: a video file (.mp4, .avi) or a folder (no extension) of PNGs");
  app.add_option("--mesh", o.mesh_path, "beam mesh (PLY) whose contours the overlay draws");
  app.add_option("--stag-codebook", o.codebook,
                 "STag codebook file or folder (default search path)");
  app.add_option("--fps", o.source.fps, "frame rate of folders / videos that do not say")
      ->capture_default_str();
  app.add_option("--start-time", o.source.start_time,
                 "Unix time of frame 0 for folders and videos (seconds)")
      ->capture_default_str();
  app.add_option("--timestamps", o.timestamps_path,
                 "take frame i's timestamp from line i of this TUM file (e.g. gt_poses.tum)");
  app.add_option("--max-frames", o.max_frames, "stop after this many frames")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--full-search-interval", o.tracker.full_search_interval,
                 "full-frame detection at least every N frames while tracking")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_flag("--no-roi", no_roi, "always detect over the full frame");
  app.add_option("--max-roi-tags", o.tracker.max_roi_markers,
                 "ROI tracking searches at most this many predicted tags, largest first (0 = all)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app.add_option("--inlier-px", o.tracker.pnp.inlier_threshold_px,
                 "a tag is an inlier when its corner RMS is below this (pixels)")
      ->capture_default_str()
      ->check(FinitePositive());
  app.add_option("--max-rms-px", o.tracker.max_rms_px,
                 "poses with a larger corner RMS are reported lost (pixels)")
      ->capture_default_str()
      ->check(FinitePositive());
  app.add_flag("--detector-lens", o.detector_lens,
               "give the marker detector the calibration (edges fitted in undistorted "
               "coordinates, as kerfd does)");
  app.add_option("--frame-log", o.frame_log_path,
                 "write one JSON line per frame (state, why lost, detections, inlier and outlier "
                 "tag ids, RMS, full-frame search, latency)");
  app.add_flag("-q,--quiet", o.quiet, "no progress output");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  if (no_roi) o.tracker.full_search_interval = 1;
  return RunTrackImpl(o);
}

}  // namespace kerf::cli
