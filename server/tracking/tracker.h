// Frame-to-frame tracking of one tool camera against a stored, read-only beam
// map: markers only (w_m = 1).
//
// Per frame:
//   1. Predict the pose at the frame's timestamp (constant velocity from the
//      last two good poses; no prediction after `max_prediction_gap_s`).
//   2. Detect: around the predicted tags only (ROI detection) while tracking;
//      over the whole image every `full_search_interval` frames, when there is
//      no prediction, when too few predicted tags are in view, and again in the
//      same frame when the ROI search lost too many of them.
//   3. Estimate with EstimateMultiMarkerPose (multi_marker_pnp.h), the
//      prediction as prior. Markers the pose does not explain (damaged, moved,
//      cut off, from another beam) are rejected and reported.
//   4. Check consistency (reprojection RMS, covariance) and set the state:
//        kTracking    the pose continues the motion (within the prior gates),
//        kRelocalized the pose was found without a usable prediction or far
//                     from it (first frame, after loss, the beam was moved),
//        kLost        no pose passed the checks; T_beam_camera is not valid.
//
// No smoothing: the reported pose is the estimate of this frame. Clients who
// want a smoother (and slightly lagging) pose can run the SDK's
// OneEuroPoseFilter (client-sdk/one_euro_filter.h).
//
// Threading: one Tracker per tool camera, used from one thread at a time. Any
// number of trackers may share one `std::shared_ptr<const BeamMap>`: the map is
// never written.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "mapstore/beam_map.h"
#include "server/core/camera.h"
#include "server/core/geometry.h"
#include "server/core/status.h"
#include "server/markers/marker_detection.h"
#include "server/markers/marker_detector.h"
#include "server/tracking/multi_marker_pnp.h"
#include "server/tracking/pose_covariance.h"

namespace kerf {

enum class TrackingState { kTracking, kRelocalized, kLost };
const char* ToString(TrackingState state);  // "tracking", "relocalized", "lost"
// Parses the names above; false for anything else.
bool TrackingStateFromString(const std::string& name, TrackingState* state);

struct TrackerOptions {
  MultiMarkerPnpOptions pnp;
  // Full-frame detection at least every this many frames while tracking (a
  // new tag entering the view is picked up within this many frames).
  int full_search_interval = 15;
  // ROI: the predicted quad's bounding box grown by this many times its larger
  // side on every side (the constant-velocity prediction is good to a few
  // pixels; larger margins make neighbouring regions merge into big boxes).
  double roi_margin = 0.3;
  // Two regions are searched as their bounding box when it is at most this
  // many times the area they cover (fewer detector calls against fewer
  // pixels; >= 1).
  double roi_merge_max_waste = 1.25;
  // Predicted tags smaller than this (pixels, longest side) are not searched
  // for: the detector would not find them either.
  double predicted_min_side_px = 12.0;
  // At most this many predicted tags are searched for (the largest in the
  // image first; 0 = all). Bounds the ROI work when a long beam fills the view.
  int max_roi_markers = 0;
  // Fewer predicted tags in view than this: search the full frame instead.
  int min_predicted_markers = 2;
  // When the ROI search finds fewer than this fraction of the predicted tags,
  // the frame is searched again in full.
  double min_found_fraction = 0.5;
  // A predicted tag must lie this far inside the image (pixels) and be seen
  // at most this obliquely (degrees) to be searched for.
  double predicted_margin_px = 2.0;
  double predicted_max_view_angle_deg = 80.0;
  // No prediction when the last good pose is older than this (seconds).
  double max_prediction_gap_s = 0.5;
  // A pose farther than this from the prediction is reported as relocalized
  // (the motion model broke: the beam was moved, the tool jerked), not as
  // tracking; the motion history restarts from it.
  double tracking_max_jump_m = 0.015;
  double tracking_max_jump_rad = 0.05;  // ~3°
  // A pose beyond those gates of a live prediction (it would be reported
  // relocalized) needs at least this many inlier markers: a single smeared
  // or misread tag must not override the motion model (measured on the
  // rendered saber saw: one blurred tag gave a pose 55 mm / 17° off that
  // passed the covariance check).
  int min_markers_against_prior = 2;
  // Consistency checks: poses failing them are reported lost.
  double max_rms_px = 2.0;
  double max_position_sigma_m = 0.01;     // sqrt(trace) of the position block
  double max_rotation_sigma_rad = 0.035;  // sqrt(trace) of the rotation block (~2°)

  bool Check(std::string* error) const;
};

struct TrackingResult {
  int64_t frame_index = 0;
  double timestamp = 0.0;
  TrackingState state = TrackingState::kLost;
  Rigid3d T_beam_camera = Rigid3d::Identity();  // valid unless state == kLost
  // Convention of pose_covariance.h: (tx, ty, tz, rx, ry, rz), beam frame.
  Matrix6d covariance = Matrix6d::Zero();
  std::vector<int> inlier_marker_ids;   // markers used
  std::vector<int> outlier_marker_ids;  // detected mapped markers rejected
  int num_detections = 0;               // all detections (any id) this frame
  double rms_px = 0.0;
  bool full_frame_search = false;  // the whole image was searched
  bool used_prior = false;
  std::string message;  // why the frame is lost, or empty
  // Wall time of this frame's stages (milliseconds; 0 for ProcessDetections).
  double detect_ms = 0.0;
  double pose_ms = 0.0;

  int markers_used() const { return static_cast<int>(inlier_marker_ids.size()); }
  bool has_pose() const { return state != TrackingState::kLost; }
};

// Kerf's per-pose extras for a tracked frame, written to the TUM sidecar
// (server/core/tum_trajectory.h) under TrackingTumColumnNames(): markers
// used, reprojection RMS (pixels, 3 decimals), state ("tracking"/"relocalized").
std::vector<std::string> TrackingTumColumns(const TrackingResult& result);
inline std::vector<std::string> TrackingTumColumnNames() {
  return {"markers_used", "rms_px", "state"};
}

class Tracker {
 public:
  // `detector` is needed only for ProcessImage (one per tracker: detectors
  // keep scratch buffers).
  Tracker(std::shared_ptr<const BeamMap> map, Camera camera, TrackerOptions options = {},
          std::unique_ptr<MarkerDetector> detector = nullptr);

  // Detects (ROI or full frame, see above) and estimates.
  TrackingResult ProcessImage(const cv::Mat& image, double timestamp);

  // Estimates from detections made elsewhere (the full set for this frame).
  TrackingResult ProcessDetections(const std::vector<MarkerDetection>& detections,
                                   double timestamp);

  // The predicted pose at `timestamp`, if the motion model has one.
  std::optional<Rigid3d> Predict(double timestamp) const;

  // The search plan for a frame at `timestamp`: false = search the full
  // image; true = only `regions` (the predicted tags' neighbourhoods).
  bool PlanRegions(double timestamp, std::vector<cv::Rect>* regions,
                   std::vector<int>* predicted_ids = nullptr) const;

  // Forgets the motion (next frame relocalizes).
  void Reset();

  TrackingState state() const { return last_state_; }
  const BeamMap& map() const { return *map_; }
  const Camera& camera() const { return camera_; }
  const TrackerOptions& options() const { return options_; }

 private:
  TrackingResult Estimate(const std::vector<MarkerDetection>& detections, double timestamp);
  std::vector<MarkerCorrespondence> Match(const std::vector<MarkerDetection>& detections) const;

  std::shared_ptr<const BeamMap> map_;
  Camera camera_;
  TrackerOptions options_;
  std::unique_ptr<MarkerDetector> detector_;
  std::unordered_map<int, int> marker_index_;  // id -> index into map_->markers
  double max_normalized_radius_ = 1e9;         // tan of the widest angle in view
  std::string options_error_;                  // invalid options/camera: every frame is lost

  // Motion model: the last two good poses (newest last).
  struct Stamped {
    double timestamp;
    Rigid3d T_beam_camera;
  };
  std::vector<Stamped> history_;
  TrackingState last_state_ = TrackingState::kLost;
  int64_t frame_count_ = 0;
  int64_t frames_since_full_ = 0;
};

}  // namespace kerf
