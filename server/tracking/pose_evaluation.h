// The TSLAM paper's fabrication metrics, per operation or for a whole
// sequence:
//   * association: every ground-truth frame is paired with the estimate
//     nearest in time (within `max_time_difference_s`);
//   * alignment: a rigid Umeyama fit of the estimate onto the ground truth,
//     on the frames where more than 3 tags were seen. The paper fits the
//     camera centres only; on a short, nearly straight tool path that fit is
//     ill-conditioned (0.1 mm of noise turns into tenths of a degree), so by
//     default each frame also contributes two points 5 cm along its camera x
//     and y axes and the fit uses the orientations too
//     (`alignment_uses_orientation`; off = the paper's centres-only fit, which
//     still falls back to the axis points when the centres are degenerate);
//   * position error (mm): mean, std, median, IQR, max, RMSE; rotation error
//     (deg) the same; tags per frame;
//   * coverage per fifth of the operation (CFV %): the share of ground-truth
//     frames in each fifth of the operation's time span that have a pose.
// Plots (PNG, OpenCV drawing): error over time and CFV per fifth.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "server/core/geometry.h"
#include "server/core/status.h"

namespace kerf {

// One estimated or ground-truth pose (T_beam_camera).
struct EvalPose {
  double timestamp = 0.0;
  Rigid3d T = Rigid3d::Identity();
  int tags = -1;  // markers used (estimate) / seen; -1 = unknown
};

// An operation (one drilling, one cut) of a sequence: a named time span.
struct Operation {
  std::string name;
  double start = 0.0;  // seconds, inclusive
  double end = 0.0;    // seconds, inclusive
};

// Reads a TUM trajectory (server/core/tum_trajectory.h) as evaluation poses.
// Kerf's extras are understood from its sidecar (`poses.frames.csv`: the
// `markers_used` column is the tag count, rows whose `state` is "lost" are
// skipped) or, in 11-column files written before the sidecar, from columns
// 9 and 11 (`markers_used rms_px state`). Plain TUM files (evo, other SLAM
// systems) read with tags = -1.
Status ReadEvalPoses(const std::string& path, std::vector<EvalPose>* poses);

// ops.csv: a header row naming the columns (any order; `name`/`op`/`operation`,
// `start`/`t_start`/`start_time`, `end`/`t_end`/`end_time`; extra columns are
// ignored) then one operation per row. Errors name file:line.
Status ReadOperationsCsv(const std::string& path, std::vector<Operation>* operations);

struct PoseEvaluationOptions {
  // Estimate and ground truth are paired when their timestamps differ by at
  // most this (seconds; half a frame at 30 fps is 0.0167).
  double max_time_difference_s = 0.005;
  // Frames with more than this many tags take part in the alignment (the
  // paper: > 3). Estimates without a tag count are always used.
  int alignment_min_tags_exclusive = 3;
  // Rigid alignment of estimate onto ground truth (off: compare in the map
  // frame as given, e.g. when the map was built in the ground truth's frame).
  bool align = true;
  bool alignment_uses_orientation = true;

  bool Check(std::string* error) const;
};

struct ErrorStats {
  int count = 0;
  double mean = 0, std = 0, median = 0, q1 = 0, q3 = 0, iqr = 0, max = 0, rmse = 0;
};
ErrorStats ComputeErrorStats(std::vector<double> values);

struct FrameError {
  double timestamp = 0.0;
  bool tracked = false;
  double position_mm = 0.0;  // valid when tracked
  double rotation_deg = 0.0;
  int tags = -1;
};

struct OperationEvaluation {
  std::string name;
  double start = 0.0, end = 0.0;
  int gt_frames = 0;         // ground-truth frames in the span
  int tracked_frames = 0;    // of those, with an estimate
  int alignment_frames = 0;  // of those, used for the alignment
  bool aligned = false;      // the rigid fit was computed (else identity)
  Rigid3d T_gt_est = Rigid3d::Identity();
  ErrorStats position_mm, rotation_deg, tags;
  double coverage_percent = 0.0;
  std::array<double, 5> cfv_percent = {0, 0, 0, 0, 0};  // per fifth of [start, end]
  std::vector<FrameError> frames;                       // one per ground-truth frame
};

struct PoseEvaluation {
  OperationEvaluation sequence;                 // the whole ground-truth span
  std::vector<OperationEvaluation> operations;  // one per operation, if any
};

// `estimate` and `ground_truth` need not be sorted; `operations` may be empty.
Status EvaluatePoses(const PoseEvaluationOptions& options, const std::vector<EvalPose>& estimate,
                     const std::vector<EvalPose>& ground_truth,
                     const std::vector<Operation>& operations, PoseEvaluation* evaluation);

// Two PNGs per evaluated span: `<prefix><name>_error.png` (position and
// rotation error over time, untracked frames marked) and `<prefix><name>_cfv.png`
// (CFV per fifth). Names are sanitised for file names. Returns the paths
// written in `paths` (optional).
Status WriteEvaluationPlots(const PoseEvaluation& evaluation, const std::string& prefix,
                            std::vector<std::string>* paths = nullptr);

}  // namespace kerf
