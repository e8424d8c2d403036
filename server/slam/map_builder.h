// Incremental object-centred marker mapping (SPM-SLAM style, as in TSLAM):
// feed the marker observations of each frame of a hand-held sweep, then
// Finish() runs the global bundle adjustment, checks the map for warping and
// hands back the BeamMap.
//
//   MapBuilderOptions options;            // tag size, id ranges, policies
//   MapBuilder builder(camera, options);
//   for (const auto& frame : frames)
//     builder.AddFrame(frame.index, frame.timestamp, frame.observations);
//   BeamMap map;
//   MappingReport report;
//   KERF_RETURN_IF_ERROR(builder.Finish(&map, &report));
//
// Stages (docs/mapping.md has the reasoning):
//  - Initialization: the first frame in which some marker's IPPE ambiguity
//    ratio is high; that marker's frame becomes the beam frame, and the tag
//    size makes the map metric.
//  - Tracking: LocalizeFrame() over all visible mapped markers, with a
//    constant-velocity prior to settle ambiguous views.
//  - Marker insertion: an unmapped marker collects views (tracked frames);
//    once it has `marker_min_views` of them, enough baseline and one pose
//    (among all views' IPPE hypotheses) that explains all of them, it joins
//    the map. Markers on moving things or other beams never agree with
//    themselves and are never inserted; `id_ranges` filters known ids.
//  - Keyframes: a frame becomes a keyframe when it inserts a marker or sees
//    a mapped marker from a direction more than `keyframe_min_angle_deg` away
//    from every keyframe that already holds it (at most
//    `max_keyframes_per_marker` per marker), so keyframes grow with coverage,
//    not with time. Each keyframe triggers a local bundle adjustment of its
//    covisible neighbourhood.
//  - Hybrid keypoints (keypoint_map.h), when frames come with their images:
//    ORB landmarks triangulated between keyframes track the camera where
//    fewer than tau_m markers are visible (a stretch of beam without tags),
//    and join the bundle adjustments with weight w_p = 1 - w_m,
//    w_m = min(1, n_markers / tau_m).
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "mapstore/beam_map.h"
#include "server/core/camera.h"
#include "server/core/status.h"
#include "server/slam/bundle_adjustment.h"
#include "server/slam/frame_localizer.h"
#include "server/slam/keypoint_map.h"
#include "server/slam/map_quality.h"

namespace kerf {

struct MapBuilderOptions {
  std::string beam_id = "beam";
  std::string family = "stag-hd11";
  double tag_size = 0.020;  // metres, side of the detected square
  // Inclusive id ranges that belong to this beam; empty = every id.
  std::vector<std::pair<int, int>> id_ranges;

  // Initialization: IPPE ratio of the first marker (see marker_pose_ambiguity.h).
  // 2.5: a wrong start only mis-places the first camera, and later views and
  // the BA correct it; 4 left near-frontal sweeps waiting for 90 frames.
  double init_min_ambiguity_ratio = 2.5;
  double ambiguity_noise_floor_px = 0.3;
  // SPM-SLAM's start from two views when no single view is unambiguous: a
  // frame with >= 2 markers is kept; a later frame sharing >= 2 of them,
  // seen from directions at least `init_two_view_min_angle_deg` apart,
  // tries the four IPPE hypothesis pairs (first view x second view) of one
  // marker; each pair places both cameras, the other common markers start
  // from their better hypothesis, a two-view bundle adjustment refines all,
  // and the pair whose adjusted cost (squared corner RMS) is
  // `init_two_view_margin` times below the runner-up's wins. 2: the right
  // pair reaches the noise floor (0.3 px RMS in the test), wrong ones stay
  // >= 0.45 px once the views are ~10 degrees apart.
  bool init_two_view = true;
  double init_two_view_min_angle_deg = 4.0;
  double init_two_view_margin = 2.0;
  int init_two_view_max_gap_frames = 90;  // the kept frame is replaced when older
  double max_marker_rms_px = 2.0;         // corner RMS of a marker view to count as consistent

  // Marker insertion.
  int marker_min_views = 3;               // tracked frames that saw the marker
  double marker_min_baseline_deg = 8.0;   // spread of their viewing directions...
  double marker_unambiguous_ratio = 6.0;  // ...unless one view is this unambiguous
  int marker_max_views = 30;              // candidate views kept (oldest dropped)

  // Keyframes (docs/mapping.md "Keyframe policy"). A tracked frame is one
  // when it inserts a marker, or when at least `keyframe_min_frame_gap`
  // frames have passed and some inlier marker is seen from a direction more
  // than `keyframe_min_angle_deg` away from every keyframe that holds it
  // (markers with `max_keyframes_per_marker` keyframes do not count).
  // Tag-rich frames - tracking >= `tag_rich_markers` markers (and >= tau_m)
  // - are cheaper: the gap is `keyframe_min_frame_gap_tag_rich`, at least
  // `keyframe_new_view_fraction` of the inliers must be seen from a new
  // direction, no ORB keypoints are extracted (their weight is 0 there and
  // landmarks only matter near tag-poor stretches), and the local BA runs on
  // every `local_ba_every_keyframes_tag_rich`-th keyframe only (over the
  // keyframes since the last one; a tag-poor keyframe runs it at once). The
  // global BA still sees every keyframe. Tag-poor frames keep the full
  // policy, which the keypoint bridge over untagged stretches needs (each
  // of the tag-rich levers alone broke it: 6-45 mm length error over 3 m).
  // 15 = 5 tau_m: the high-density 1 m stripes show ~45 tags a frame.
  double keyframe_min_angle_deg = 6.0;
  int max_keyframes_per_marker = 20;
  int keyframe_min_frame_gap = 2;  // frames between keyframes (insertions excepted)
  int tag_rich_markers = 15;
  int keyframe_min_frame_gap_tag_rich = 3;
  double keyframe_new_view_fraction = 0.3;
  int local_ba_every_keyframes_tag_rich = 4;

  // Tracking.
  FrameLocalizerOptions localizer;
  int max_prior_gap_frames = 5;  // no motion prior after a longer loss

  // Local BA on each keyframe: this many covisible keyframes vary.
  int local_ba_window = 8;
  BundleAdjustmentOptions local_ba = [] {
    BundleAdjustmentOptions o;
    o.max_iterations = 8;
    o.outlier_rounds = 1;
    o.outlier_threshold_px = 4.0;
    return o;
  }();
  // Global BA when mapping ends (refine_intrinsics off by default).
  BundleAdjustmentOptions global_ba;
  // After the hybrid global BA (keypoints in), a markers-only global BA:
  // keypoint-tracked poses connect the map, the tags' corners refine it.
  // Measured on the jointed low-density beam (docs/benchmarks/mapping.md).
  bool final_markers_only_ba = true;

  // Warped-map handling after the global BA: markers flagged by
  // AssessMapQuality are dropped and the BA re-run; Finish fails if more than
  // this fraction of the markers were flagged (the map is not trustworthy).
  MapQualityOptions quality;
  double max_warped_fraction = 0.1;
  // Then the map-level residual check (CheckMapResiduals, map_quality.h): a
  // map bent as a whole (rolling shutter, wrong calibration, fast motion)
  // makes Finish fail, unless this is set: then the map is handed back and
  // MappingReport::warped says so (`kerf map --allow-warped`).
  bool keep_warped_map = false;

  // Re-localize every tracked frame against the final map (for the reported
  // trajectory); costs one PnP per frame.
  bool relocalize_trajectory = true;
  // Hybrid keypoints; used only by AddFrame calls that pass the image.
  KeypointOptions keypoints;
  std::string software_version = "kerf";

  bool Check(std::string* error) const;
};

// What happened to one frame.
struct MappingFrameResult {
  bool tracked = false;
  bool keyframe = false;
  bool initialized_here = false;
  int markers_used = 0;    // mapped markers that were inliers of the pose
  int markers_added = 0;   // inserted into the map by this frame
  int keypoints_used = 0;  // landmark inliers when tracked from keypoints
  Rigid3d T_beam_camera = Rigid3d::Identity();
  std::string note;  // why not tracked, etc.
};

struct TrajectoryPose {
  int64_t frame_index = 0;
  double timestamp = 0.0;
  Rigid3d T_beam_camera = Rigid3d::Identity();
  int markers_used = 0;
};

struct MappingReport {
  int frames = 0;
  int frames_tracked = 0;
  int keyframes = 0;
  int markers = 0;
  int markers_rejected = 0;  // candidates that never became consistent
  int local_ba_runs = 0;
  double local_ba_seconds = 0.0;
  int frames_tracked_by_keypoints = 0;  // fewer than tau_m markers, pose from keypoints
  int keypoints = 0;                    // landmarks in the saved map
  double keypoint_seconds = 0.0;        // ORB extraction, matching, triangulation, PnP
  BundleAdjustmentSummary global_ba;
  MapQualityReport quality;  // after repair
  // The map-level residual check failed and keep_warped_map kept the map;
  // quality.residuals.message says why.
  bool warped = false;
  std::vector<int> dropped_markers;  // flagged as warped and removed
  std::vector<TrajectoryPose> trajectory;
  std::string Summary() const;
};

class MapBuilder {
 public:
  MapBuilder(const Camera& camera, const MapBuilderOptions& options);

  // Observations are raw pixels (marker_detection.h order); ids outside
  // `id_ranges` and ids seen twice in one frame are ignored.
  MappingFrameResult AddFrame(int64_t frame_index, double timestamp,
                              const std::vector<MarkerObservation>& observations);
  // The same with the frame's image (8-bit grey or BGR, the calibration's
  // size): enables the hybrid keypoints when options.keypoints.enabled.
  MappingFrameResult AddFrame(int64_t frame_index, double timestamp,
                              const std::vector<MarkerObservation>& observations,
                              const cv::Mat& image);

  // Global BA, quality check and repair; `map` gets the result. Fails with a
  // message when mapping never initialized, the map is warped beyond repair,
  // or its residuals say it is bent as a whole (unless keep_warped_map).
  Status Finish(BeamMap* map, MappingReport* report);

  bool initialized() const { return initialized_; }
  ~MapBuilder();
  const BeamMap& map() const { return map_; }

 private:
  struct View {
    Rigid3d T_beam_camera;
    std::array<Eigen::Vector2d, 4> corners;
  };
  struct StoredFrame {
    int64_t frame_index;
    double timestamp;
    std::vector<MarkerObservation> observations;
    bool tracked;
    bool by_keypoints = false;
    // Tracked pose and the keyframe it was relative to (and that keyframe's
    // pose then): frames tracked from keypoints are re-expressed in the
    // final map through their keyframe.
    Rigid3d T_beam_camera = Rigid3d::Identity();
    int reference_keyframe = -1;
    Rigid3d T_reference = Rigid3d::Identity();
  };

  bool Allowed(int id) const;
  bool TryInitialize(const std::vector<MarkerObservation>& obs, Rigid3d* T_beam_camera);
  bool TryInitializeFromTwoViews(int64_t frame_index, const std::vector<MarkerObservation>& obs,
                                 Rigid3d* T_beam_camera);
  bool TryInsertMarker(int id);
  bool TagRich(int markers_tracked) const;
  bool WantsKeyframe(const Rigid3d& T_beam_camera, const std::vector<int>& inlier_ids,
                     bool tag_rich) const;
  bool KeypointWantsKeyframe(const Rigid3d& T_beam_camera, int keypoints_used) const;
  void InsertKeyframe(int64_t frame_index, double timestamp, const Rigid3d& T_beam_camera,
                      const std::vector<MarkerObservation>& obs,
                      const std::vector<int>& outlier_ids, KeypointFeatures* features,
                      const std::vector<int>& tracked_landmarks, bool tag_rich);
  // Mapped markers observed by each keyframe of `map` (the keypoint weights).
  std::vector<int> MarkersPerKeyframe(const BeamMap& map) const;
  void AddMarker(int id, const Rigid3d& T_beam_marker);
  std::unordered_map<int, Rigid3d> MarkerPoses() const;

  Camera camera_;
  MapBuilderOptions options_;
  BeamMap map_;
  bool initialized_ = false;
  std::unordered_map<int, int> marker_index_;
  std::unordered_map<int, std::vector<int>> keyframes_of_marker_;
  std::map<int, std::vector<View>> candidates_;
  std::vector<StoredFrame> frames_;
  struct InitView {
    int64_t frame_index = -1;
    std::map<int, std::array<Eigen::Vector2d, 4>> corners;
  };
  InitView init_view_;  // the first view kept for the two-view start
  std::vector<TrajectoryPose> trajectory_;
  int64_t last_keyframe_frame_ = -1000000;
  int frames_tracked_ = 0;
  int local_ba_runs_ = 0;
  double local_ba_seconds_ = 0.0;
  int markers_rejected_ = 0;
  std::unique_ptr<KeypointMap> keypoints_;  // null when keypoints are off
  int frames_by_keypoints_ = 0;
  double keypoint_seconds_ = 0.0;
  std::vector<int> pending_local_ba_;  // keyframes not yet in a local BA
};

}  // namespace kerf
