// TUM trajectories: one pose a line, `timestamp tx ty tz qx qy qz qw`, what
// evo and most SLAM benchmarks read. Kerf writes exactly these 8 columns
// (evo refuses rows with more); per-pose extras (markers used, reprojection
// RMS, tracking state, ...) go to a sidecar CSV next to the file,
// `poses.tum` -> `poses.frames.csv`:
//
//   timestamp,markers_used,rms_px,state
//   1765530000.000000000,7,0.210,tracking
//
// Reading tolerates '#' comment lines, blank lines and extra columns (files
// Kerf wrote before the sidecar carried them as columns 9..: they are kept
// in TumPose::extra); errors name file:line and the column. Writing is
// atomic (temporary name, fsync, rename), the TUM file after its sidecar.
//
// Convention: the pose of a line is T_reference_body, e.g. T_beam_camera for
// Kerf's ground truth and tracking output.
#pragma once

#include <string>
#include <vector>

#include "server/core/geometry.h"
#include "server/core/status.h"

namespace kerf {

struct TumPose {
  double timestamp = 0.0;  // seconds
  Rigid3d T = Rigid3d::Identity();
  // Per-pose extras: from the sidecar, or columns after qw in old files.
  std::vector<std::string> extra;
};

// One line (no newline), exactly 8 columns: timestamp with 9 decimals,
// translation with 9 (nanometres), quaternion x y z w with 9 and w >= 0.
std::string FormatTumLine(const TumPose& pose);
// Parses one data line; `where` ("file:line") prefixes errors.
Status ParseTumLine(const std::string& line, const std::string& where, TumPose* pose);

// Reads the TUM file only (extra columns of old files into `extra`).
Status ReadTumTrajectory(const std::string& path, std::vector<TumPose>* poses);

// `header` lines (without '#') are written first as comments. When
// `extra_columns` names the extras, every pose's `extra` (as many values)
// goes to the sidecar TumSidecarPath(path) with those column names; without
// it no sidecar is written and `extra` is not written anywhere.
Status WriteTumTrajectory(const std::string& path, const std::vector<TumPose>& poses,
                          const std::vector<std::string>& header = {},
                          const std::vector<std::string>& extra_columns = {});

// `DIR/poses.tum` -> `DIR/poses.frames.csv` (other names: PATH.frames.csv).
std::string TumSidecarPath(const std::string& tum_path);

// The sidecar's column names (after `timestamp`) and, per pose, its values
// into `extra`, matched row by row and checked by timestamp. `found` says
// whether a sidecar exists; without one nothing changes.
Status ReadTumSidecar(const std::string& tum_path, std::vector<TumPose>* poses,
                      std::vector<std::string>* columns, bool* found);

}  // namespace kerf
