#include "server/slam/map_quality.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <unordered_map>

#include "server/slam/bundle_adjustment.h"
#include "server/slam/corner_cost.h"

namespace kerf {
namespace {}  // namespace

std::string MapQualityReport::Summary() const {
  std::ostringstream s;
  s.precision(3);
  s << markers.size() << " markers, RMS " << rms_px << " px";
  if (residuals.keyframes > 0)
    s << " (keyframe median " << residuals.median_keyframe_rms_px << " px)";
  s << ", " << flagged_ids.size() << " flagged";
  for (const MarkerQuality& m : markers) {
    if (m.flagged) s << "; marker " << m.id << ": " << m.reason;
  }
  if (residuals.warped) s << "; WARPED: " << residuals.message;
  return s.str();
}

MapQualityReport AssessMapQuality(const MapQualityOptions& options, const BeamMap& map) {
  MapQualityReport report;
  std::vector<double> rms;
  report.rms_px = MapReprojectionRms(map, &rms);
  report.residuals = CheckMapResiduals(options, map);
  std::vector<int> counts(map.markers.size(), 0);
  for (const Keyframe& kf : map.keyframes) {
    for (const MarkerObservation& obs : kf.observations) {
      for (size_t i = 0; i < map.markers.size(); ++i) {
        if (map.markers[i].id == obs.marker_id) ++counts[i];
      }
    }
  }
  for (size_t i = 0; i < map.markers.size(); ++i) {
    MarkerQuality q;
    q.id = map.markers[i].id;
    q.observations = counts[i];
    q.rms_px = rms[i];
    const Eigen::Vector3d ci = map.markers[i].T_beam_marker.translation();
    const Eigen::Vector3d ni = map.markers[i].T_beam_marker.linear().col(2);
    std::vector<double> deviations;
    for (size_t j = 0; j < map.markers.size(); ++j) {
      if (j == i) continue;
      if ((map.markers[j].T_beam_marker.translation() - ci).norm() > options.neighbour_radius) {
        continue;
      }
      const Eigen::Vector3d nj = map.markers[j].T_beam_marker.linear().col(2);
      const double angle = std::acos(std::clamp(ni.dot(nj), -1.0, 1.0)) * kRadToDeg;
      deviations.push_back(std::min({angle, std::abs(90.0 - angle), 180.0 - angle}));
    }
    q.neighbours = int(deviations.size());
    if (!deviations.empty()) {
      // Lower median: a good tag next to one warped tag (two neighbours)
      // is not blamed for it.
      const size_t mid = (deviations.size() - 1) / 2;
      std::nth_element(deviations.begin(), deviations.begin() + mid, deviations.end());
      q.normal_deviation_deg = deviations[mid];
    }
    std::ostringstream reason;
    reason.precision(3);
    if (std::isfinite(q.rms_px) && q.rms_px > options.max_marker_rms_px) {
      reason << "reprojection RMS " << q.rms_px << " px > " << options.max_marker_rms_px;
    }
    if (q.neighbours >= options.min_neighbours &&
        q.normal_deviation_deg > options.max_normal_deviation_deg) {
      if (reason.tellp() > 0) reason << ", ";
      reason << "normal " << q.normal_deviation_deg << " deg off its " << q.neighbours
             << " neighbours' faces";
    }
    q.reason = reason.str();
    q.flagged = !q.reason.empty();
    if (q.flagged) report.flagged_ids.push_back(q.id);
    report.markers.push_back(q);
  }
  return report;
}

}  // namespace kerf
