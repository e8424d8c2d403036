#include "server/slam/map_keypoint_bundle.h"

#include <cmath>
#include <unordered_set>

namespace kerf {

KeypointBundle KeypointBundleOfMap(const BeamMap& map, const KeypointOptions& options) {
  KeypointBundle bundle;
  bundle.huber_px = options.huber_px;
  bundle.outlier_threshold_px = options.outlier_threshold_px;
  bundle.min_observations = options.min_observations;
  bundle.points.reserve(map.keypoints.size());
  bundle.point_ids.reserve(map.keypoints.size());
  for (size_t i = 0; i < map.keypoints.size(); ++i) {
    bundle.points.push_back(map.keypoints[i].position_beam);
    bundle.point_ids.push_back(int(i));
  }
  std::unordered_set<int> mapped;
  for (const MapMarker& m : map.markers) mapped.insert(m.id);
  bundle.keypoint_weight.reserve(map.keyframes.size());
  for (size_t k = 0; k < map.keyframes.size(); ++k) {
    const Keyframe& kf = map.keyframes[k];
    int n_markers = 0;
    for (const MarkerObservation& o : kf.observations) n_markers += mapped.count(o.marker_id);
    bundle.keypoint_weight.push_back(1.0 - MarkerWeight(n_markers, options.tau_m));
    for (const KeypointObservation& o : kf.keypoint_observations) {
      KeypointBundle::Observation b;
      b.keyframe = int(k);
      b.point = o.keypoint;
      b.pixel = o.pixel;
      b.sigma_px = std::pow(double(options.orb_scale_factor), o.octave);
      bundle.observations.push_back(b);
    }
  }
  return bundle;
}

void ApplyKeypointBundle(const KeypointBundle& bundle, BeamMap* map) {
  for (size_t p = 0; p < bundle.points.size(); ++p) {
    map->keypoints[bundle.point_ids[p]].position_beam = bundle.points[p];
  }
  size_t i = 0;
  for (Keyframe& kf : map->keyframes) {
    std::vector<KeypointObservation> kept;
    kept.reserve(kf.keypoint_observations.size());
    for (const KeypointObservation& o : kf.keypoint_observations) {
      if (!bundle.observations[i++].outlier) kept.push_back(o);
    }
    kf.keypoint_observations = std::move(kept);
  }
}

Status BundleAdjustMap(const BundleAdjustmentOptions& options, const KeypointOptions& keypoints,
                       BeamMap* map, BundleAdjustmentSummary* summary) {
  bool observed = false;
  for (const Keyframe& kf : map->keyframes) observed |= !kf.keypoint_observations.empty();
  if (!observed) return BundleAdjust(options, map, summary);
  KeypointBundle bundle = KeypointBundleOfMap(*map, keypoints);
  KERF_RETURN_IF_ERROR(BundleAdjust(options, map, &bundle, summary));
  ApplyKeypointBundle(bundle, map);
  return Status::Ok();
}

}  // namespace kerf
