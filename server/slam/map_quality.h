// Detects warped beam maps before they are saved: the failure TSLAM reports
// when a marker's pose ambiguity was resolved the wrong way is a tag whose
// face is tilted against its neighbours, and reprojection errors that BA
// could not bring down. Two checks per marker:
//  - reprojection: RMS of its corners over all keyframes that observe it;
//  - normals: beams are boxes, so a tag's normal should be parallel or
//    perpendicular to those of the tags next to it (same face or the
//    adjacent one). The deviation is min(angle, |90° - angle|, 180° - angle),
//    taken as the lower median over its neighbours within `neighbour_radius`.
// And one check of the whole map (CheckMapResiduals): a map can be bent with
// every tag consistent on its own. A rolling-shutter sensor, a wrong
// calibration or fast motion leave a residual that the global BA spreads
// evenly over all tags (~1.2 px each on rendered 30 us/row sweeps, under the
// per-marker 2 px), so the map-wide corner RMS and the median of the
// per-keyframe RMS are compared with limits of their own.
#pragma once

#include <string>
#include <vector>

#include "mapstore/beam_map.h"

namespace kerf {

struct MapQualityOptions {
  double max_marker_rms_px = 2.0;  // pixels
  double neighbour_radius = 0.06;  // metres between tag centres
  double max_normal_deviation_deg = 10.0;
  int min_neighbours = 1;  // a normal check needs this many neighbours

  // Map-level residual limits (CheckMapResiduals): the map is warped when the
  // corner RMS over every observation exceeds `max_map_rms_px` AND the median
  // of the per-keyframe corner RMS exceeds `max_median_keyframe_rms_px` (the
  // median keeps a few bad keyframes or outlier tags from condemning a map
  // whose bulk fits). Chosen from rendered 1 m / 3 m sweeps (docs/benchmarks/
  // mapping.md, "Rolling shutter"): global-shutter maps end at 0.1-0.3 px
  // (median 0.1-0.3 px), the same sweeps with a 30 us/row rolling shutter at
  // 1.15-1.22 px (median ~1.1 px) with their tags bent by 13-70 mm.
  // Simulated Gaussian corner noise of sigma 0.3 / 0.4 px per axis ends at
  // ~0.42 / 0.57 px. 0.8 px sits 1.4x above the sigma-0.4 noise (real
  // detections are noisier than renders) and 1.4x below the rolling-shutter
  // maps; raise it for a camera known to be noisier, not for a warped one.
  double max_map_rms_px = 0.8;
  double max_median_keyframe_rms_px = 0.8;
};

// The map-level residual check (keyframes with marker observations only;
// a map without keyframes or calibration, e.g. an imported TSLAM map, passes).
struct MapResidualCheck {
  int keyframes = 0;     // keyframes with at least one observation of a map marker
  int observations = 0;  // marker observations (4 corners each)
  double rms_px = 0.0;   // over every corner of every observation
  double median_keyframe_rms_px = 0.0;
  double max_keyframe_rms_px = 0.0;
  bool warped = false;
  // Why, with the measured values, the limits and the likely causes; empty
  // when not warped.
  std::string message;
};

MapResidualCheck CheckMapResiduals(const MapQualityOptions& options, const BeamMap& map);

struct MarkerQuality {
  int id = -1;
  int observations = 0;
  double rms_px = 0.0;  // NaN if never observed
  int neighbours = 0;
  double normal_deviation_deg = 0.0;  // median over neighbours, 0 without any
  bool flagged = false;
  std::string reason;  // empty when fine
};

struct MapQualityReport {
  std::vector<MarkerQuality> markers;  // one per map marker, same order
  std::vector<int> flagged_ids;
  double rms_px = 0.0;         // over every observation
  MapResidualCheck residuals;  // the map-level check
  // Per-marker check only (flagged markers can be dropped and the map repaired).
  bool ok() const { return flagged_ids.empty(); }
  // The map-level check failed: the whole map is suspect, nothing to drop.
  bool warped() const { return residuals.warped; }
  // "12 markers, RMS 0.31 px (keyframe median 0.3 px), 0 flagged" or the
  // list with reasons, and "WARPED: ..." when the map-level check failed.
  std::string Summary() const;
};

MapQualityReport AssessMapQuality(const MapQualityOptions& options, const BeamMap& map);

}  // namespace kerf
