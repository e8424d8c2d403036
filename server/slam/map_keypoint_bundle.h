// The hybrid bundle adjustment of a saved map: the keypoints of a BeamMap
// and the keyframes' observations of them (map format 1.1) as the
// KeypointBundle that BundleAdjust takes, so a reloaded or merged map is
// refined with the same residuals and weights (w_p = 1 - min(1, n/tau_m))
// as during mapping.
//
//   BundleAdjustmentSummary summary;
//   KERF_RETURN_IF_ERROR(BundleAdjustMap(options, /*tau_m=*/3.0, &map, &summary));
//
// Maps without keypoint observations (markers only, or written before 1.1)
// get the markers-only adjustment.
#pragma once

#include "mapstore/beam_map.h"
#include "server/core/status.h"
#include "server/slam/bundle_adjustment.h"
#include "server/slam/keypoint_map.h"

namespace kerf {

// Bundle observations follow the map's order (keyframe by keyframe, each
// keyframe's keypoint_observations in turn); `point_ids` index map.keypoints.
KeypointBundle KeypointBundleOfMap(const BeamMap& map, const KeypointOptions& options);

// Writes refined keypoints back and removes the observations the bundle
// adjustment flagged as outliers. `bundle` must come from
// KeypointBundleOfMap(map) with the map's observations unchanged since.
void ApplyKeypointBundle(const KeypointBundle& bundle, BeamMap* map);

// BundleAdjust with the map's keypoints when it has observations of them.
Status BundleAdjustMap(const BundleAdjustmentOptions& options, const KeypointOptions& keypoints,
                       BeamMap* map, BundleAdjustmentSummary* summary);

}  // namespace kerf
