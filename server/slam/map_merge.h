// Merges two maps of the same beam (e.g. the two sides of a beam flipped
// during scanning) into one, in A's frame:
//  1. common markers: ids in both maps;
//  2. RANSAC over them: each marker's four corners give a rigid T_a_b
//     (Umeyama); the hypothesis with most markers agreeing within
//     `inlier_threshold` wins, refit on all inlier corners;
//  3. refusal when fewer than `min_common_markers` agree or the inlier
//     fraction is below `min_inlier_fraction` (the message gives the counts);
//  4. union: B's markers, keyframes and keypoints mapped into A's frame
//     (common markers keep A's pose as the start), then a global bundle
//     adjustment of the union when both maps carry keyframes, with the
//     keypoints where the maps kept their observations
//     (map_keypoint_bundle.h).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "mapstore/beam_map.h"
#include "server/core/geometry.h"
#include "server/core/status.h"
#include "server/slam/bundle_adjustment.h"
#include "server/slam/keypoint_map.h"

namespace kerf {

struct MapMergeOptions {
  int min_common_markers = 3;
  double inlier_threshold = 0.002;   // metres, RMS corner distance after the fit
  double min_inlier_fraction = 0.6;  // of the common markers
  int ransac_iterations = 200;       // capped at the number of common markers (exhaustive)
  bool bundle_adjust = true;         // global BA of the union (needs keyframes)
  BundleAdjustmentOptions ba;
  // Keypoints (format 1.1 observations) join the union's BA with these
  // weights (tau_m) and loss settings, as in mapping.
  KeypointOptions keypoints;
  uint32_t seed = 1;
};

struct MapMergeReport {
  int common_markers = 0;
  int inlier_markers = 0;
  std::vector<int> outlier_ids;  // common markers that disagree
  double fit_rms = 0.0;          // metres, corner RMS of the inliers
  Rigid3d T_a_b = Rigid3d::Identity();
  bool adjusted = false;
  BundleAdjustmentSummary ba;
  std::string Summary() const;
};

// `merged` may alias neither input. Cameras: B's keyframes are kept only when
// both maps were observed with the same calibration (else markers only).
Status MergeMaps(const MapMergeOptions& options, const BeamMap& a, const BeamMap& b,
                 BeamMap* merged, MapMergeReport* report);

// Applies T_a_b to every pose and corner of `map` (markers, keyframes,
// keypoints).
void TransformMap(const Rigid3d& T_a_b, BeamMap* map);

}  // namespace kerf
