// The poses of a recording, for evaluation and comparison: the OK samples of
// one tool's /kerf/tool_pose (T_beam_camera at the exposure time, with the
// markers used), straight from the bag — no export step.
#pragma once

#include <string>
#include <vector>

#include "server/core/geometry.h"
#include "server/core/status.h"

namespace kerf::record {

struct BagPose {
  double exposure_time = 0.0;  // Unix s
  double publish_time = 0.0;
  uint64_t frame_seq = 0;
  std::string beam_id;
  Rigid3d T_beam_camera = Rigid3d::Identity();
  int markers_used = 0;
  double reprojection_rms_px = 0.0;
};

// "SESSION:TOOL" or "SESSION" (a bag with one tool). Only TRACKING_OK poses,
// in recording order. Errors name the bag and list its tools.
Status ReadBagPoses(const std::string& session_and_tool, std::vector<BagPose>* poses);

}  // namespace kerf::record
