// CheckMapResiduals (map_quality.h) on its own, without Ceres: `kerf maps
// add` (the light CLI, tools/kerf/CMakeLists.txt) records a map's residual
// RMS for the store's current-version policy.
#include <algorithm>
#include <cmath>
#include <sstream>
#include <unordered_map>
#include <vector>

#include "server/slam/map_quality.h"
#include "server/slam/residuals/corner_error.h"

namespace kerf {

MapResidualCheck CheckMapResiduals(const MapQualityOptions& options, const BeamMap& map) {
  MapResidualCheck check;
  if (map.keyframes.empty() || map.camera.params.empty()) return check;
  std::unordered_map<int, const MapMarker*> markers;
  for (const MapMarker& m : map.markers) markers[m.id] = &m;
  std::vector<double> keyframe_rms;
  double total = 0.0;
  int corners = 0;
  for (const Keyframe& kf : map.keyframes) {
    const Rigid3d T_camera_beam = kf.T_beam_camera.inverse();
    double sum = 0.0;
    int n = 0;
    for (const MarkerObservation& obs : kf.observations) {
      auto it = markers.find(obs.marker_id);
      if (it == markers.end()) continue;
      ++check.observations;
      for (int c = 0; c < 4; ++c) {
        double e = 0.0;
        // Behind the camera: a gross error, as in MapReprojectionRms.
        if (!slam_internal::CornerError(map.camera, T_camera_beam, it->second->corners[c],
                                        obs.corners[c], &e)) {
          e = 1e3;
        }
        sum += e * e;
        ++n;
      }
    }
    if (n == 0) continue;
    total += sum;
    corners += n;
    keyframe_rms.push_back(std::sqrt(sum / n));
  }
  check.keyframes = int(keyframe_rms.size());
  if (keyframe_rms.empty()) return check;
  check.rms_px = std::sqrt(total / corners);
  check.max_keyframe_rms_px = *std::max_element(keyframe_rms.begin(), keyframe_rms.end());
  const size_t mid = keyframe_rms.size() / 2;
  std::nth_element(keyframe_rms.begin(), keyframe_rms.begin() + mid, keyframe_rms.end());
  check.median_keyframe_rms_px = keyframe_rms[mid];
  check.warped = check.rms_px > options.max_map_rms_px &&
                 check.median_keyframe_rms_px > options.max_median_keyframe_rms_px;
  if (check.warped) {
    std::ostringstream s;
    s.precision(3);
    s << "the map is warped: after the global bundle adjustment its corner reprojection RMS is "
      << check.rms_px << " px over " << check.observations << " observations (limit "
      << options.max_map_rms_px << " px) and the median keyframe RMS "
      << check.median_keyframe_rms_px << " px over " << check.keyframes << " keyframes (limit "
      << options.max_median_keyframe_rms_px
      << " px), spread over the whole map, which a calibrated global-shutter camera does not "
         "leave (0.1-0.4 px); likely causes: a rolling-shutter camera (sweep slower or use a "
         "global-shutter camera), a wrong calibration (re-calibrate at this resolution), or fast "
         "motion / motion blur (sweep slower)";
    check.message = s.str();
  }
  return check;
}

}  // namespace kerf
