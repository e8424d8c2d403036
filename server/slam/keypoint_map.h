// Hybrid keypoints for marker mapping (TSLAM's answer to stretches of beam
// without tags): ORB features (OpenCV) of the keyframes, matched between
// neighbouring keyframes under the epipolar constraint of their known poses,
// triangulated into landmarks in the beam frame, and used to track frames
// (PnP against the landmarks, plus the corners of any mapped marker in view)
// when fewer than tau_m markers are visible. MapBuilder owns one KeypointMap;
// bundle adjustment gets the landmarks and their observations as a
// KeypointBundle (bundle_adjustment.h) with the weights w_p = 1 - w_m,
// w_m = min(1, n_markers / tau_m).
//
// Background: a landmark must be consistent with the beam. Points far behind
// the beam (the workshop floor, walls) are refused at triangulation: their
// depth in the keyframe must be at most `max_depth_factor` times the
// keyframe's reference depth (the median depth of its mapped markers, or of
// the landmarks it re-observed, which were themselves accepted that way),
// and the walls (at infinity) never reach `min_parallax_deg`. Points that
// move with respect to the beam never keep a consistent reprojection and are
// dropped as outliers by the bundle adjustment.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "mapstore/beam_map.h"
#include "server/core/camera.h"
#include "server/core/geometry.h"

namespace kerf {

struct KeypointOptions {
  // On in `kerf map` (see docs/mapping.md "Measured"); only used when the
  // builder is given images.
  bool enabled = true;
  // Marker count at which keypoints stop mattering: w_m = min(1, n / tau_m),
  // w_p = 1 - w_m. Frames with >= tau_m tracked markers never use keypoints.
  double tau_m = 3.0;

  // ORB (cv::ORB) on each keyframe and on frames tracked from keypoints.
  int orb_features = 2000;
  float orb_scale_factor = 1.2f;
  int orb_levels = 8;
  int orb_fast_threshold = 12;  // wood grain is low-contrast: below OpenCV's 20

  // Matching: Hamming distance and Lowe ratio.
  int max_hamming = 60;
  double ratio = 0.8;
  // Guided search around the predicted projection (pixels at octave 0).
  double search_radius_px = 12.0;
  double wide_search_radius_px = 40.0;  // retried when the narrow one finds too few

  // Triangulation between a new keyframe and its `triangulation_neighbours`
  // previous keyframes.
  int triangulation_neighbours = 4;
  double epipolar_px = 2.0;       // distance to the epipolar line, pixels
  double min_parallax_deg = 3.0;  // rays must meet at least at this angle
  double max_reprojection_px = 2.0;
  double max_depth_factor = 2.0;  // background test (see above)

  // Tracking: PnP RANSAC over landmark matches (+ mapped marker corners).
  int min_tracking_inliers = 20;
  double pnp_threshold_px = 2.5;
  // Precision of a mapped marker's corner in the pose refinement, pixels
  // (ORB keypoints count as 1 px x 1.2^octave). The frames leaving the last
  // tags set the scale of a whole untagged stretch, and it is sensitive to
  // this (3 m bridge, docs/benchmarks/mapping.md): 0.5 gave the smallest
  // length error under two keyframe policies; 0.2 and 0.7 gave 20-50 mm.
  double marker_corner_sigma_px = 0.5;

  // Keyframes while tracking from keypoints: the camera moved this far or
  // turned this much since the last keyframe, or re-finds fewer than this
  // share of the landmarks the last keyframe saw.
  double keyframe_translation_m = 0.03;
  double keyframe_angle_deg = 5.0;
  double keyframe_min_tracked_fraction = 0.5;

  // Bundle adjustment: keypoint residuals are divided by 1.2^octave and get
  // this Huber scale and outlier threshold (pixels).
  double huber_px = 1.5;
  double outlier_threshold_px = 4.0;
  int min_observations = 2;  // landmarks with fewer valid observations are not adjusted

  bool Check(std::string* error) const;
};

// ORB features of one image, with their undistorted normalised coordinates.
struct KeypointFeatures {
  std::vector<Eigen::Vector2d> pixels;
  std::vector<Eigen::Vector2d> normalized;  // (x/z, y/z); NaN where undistortion failed
  std::vector<int> octaves;
  std::vector<std::array<uint64_t, 4>> descriptors;  // 256-bit ORB
  size_t size() const { return pixels.size(); }
};

// Landmarks and their keyframe observations, in the beam frame. What the
// bundle adjustment refines (bundle_adjustment.h), laid out so it can be
// passed as is.
struct KeypointBundle {
  struct Observation {
    int keyframe = -1;  // index into BeamMap::keyframes
    int point = -1;     // index into `points`
    Eigen::Vector2d pixel = Eigen::Vector2d::Zero();
    double sigma_px = 1.0;  // 1.2^octave
    bool outlier = false;   // set by the bundle adjustment
  };
  std::vector<Eigen::Vector3d> points;
  std::vector<int> point_ids;  // the owner's landmark index of each point
  std::vector<Observation> observations;
  // Per keyframe (indexed like BeamMap::keyframes): the weight of its
  // keypoint residuals, w_p = 1 - min(1, n_markers / tau_m). Residuals of
  // keyframes with w_p = 0 are not added, and a point observed by such a
  // keyframe is held constant: it was triangulated from marker-tracked
  // poses and anchors the keypoint-only keyframes to the marker map without
  // letting keypoints move that map.
  std::vector<double> keypoint_weight;
  double huber_px = 1.5;
  double outlier_threshold_px = 4.0;
  int min_observations = 2;
};

// w_m of the paper.
inline double MarkerWeight(int n_markers, double tau_m) {
  return tau_m <= 0 ? 1.0 : std::min(1.0, double(n_markers) / tau_m);
}

// One 3D-2D correspondence for tracking: a beam-frame point and its pixel.
struct PointMatch {
  Eigen::Vector3d point_beam;
  Eigen::Vector2d pixel;
};

struct KeypointTrackResult {
  Rigid3d T_beam_camera = Rigid3d::Identity();
  int matches = 0;
  int inliers = 0;  // landmark inliers (marker corners not counted)
  // Landmark index per feature of the frame (-1: none), inliers only.
  std::vector<int> landmark_of_feature;
};

class KeypointMap {
 public:
  KeypointMap(const Camera& camera, const KeypointOptions& options);
  ~KeypointMap();

  KeypointFeatures Extract(const cv::Mat& image) const;

  // Camera pose of a frame from its features: guided matching around the
  // projections of the landmarks at `prior` (required), PnP RANSAC over the
  // matches and `extra` (mapped marker corners), refined on the inliers.
  // False (with a reason) when too few inliers.
  bool Track(const KeypointFeatures& features, const Rigid3d& prior,
             const std::vector<PointMatch>& extra, KeypointTrackResult* result,
             std::string* why) const;

  // Registers keyframe `keyframe` (its index in BeamMap::keyframes, in
  // increasing order) at `T_beam_camera`: re-observed landmarks (from
  // `tracked`, or by guided matching when empty), then new landmarks
  // triangulated with the previous keyframes. `marker_depths`: depths of the
  // mapped markers it sees (the background test's reference).
  void AddKeyframe(int keyframe, const Rigid3d& T_beam_camera, KeypointFeatures features,
                   const std::vector<int>& tracked, const std::vector<double>& marker_depths);

  // Keyframe poses changed (bundle adjustment): later triangulations use them.
  void UpdateKeyframePose(int keyframe, const Rigid3d& T_beam_camera);

  // The bundle-adjustment view. `markers_in_keyframe[k]`: mapped markers
  // observed by keyframe k (for the weights). Only observations of keyframes
  // in `keyframes` (all when empty) and landmarks with >= 2 of them.
  KeypointBundle MakeBundle(const std::vector<int>& markers_in_keyframe,
                            const std::vector<int>& keyframes = {}) const;
  // Writes back refined points and drops observations flagged as outliers.
  void ApplyBundle(const KeypointBundle& bundle);

  // The map file's view: landmarks seen in at least `min_observations`
  // keyframes become `map->keypoints`, and each keyframe of `map` gets its
  // observations of them (replacing any it had), so a saved map can be
  // bundle-adjusted again with its keypoints.
  void ExportTo(BeamMap* map) const;

  // Keyframes (BeamMap indices) sharing a landmark with `keyframe`.
  std::vector<int> CovisibleKeyframes(int keyframe) const;

  int num_landmarks() const { return int(landmarks_.size()); }
  int num_keyframes() const { return int(keyframes_.size()); }
  // Landmarks the most recent keyframe observes.
  int last_keyframe_observed() const;
  // Pose the last registered keyframe has now; false if there is none.
  bool last_keyframe_pose(Rigid3d* T_beam_camera) const;

 private:
  struct Landmark {
    Eigen::Vector3d position = Eigen::Vector3d::Zero();
    std::array<uint64_t, 4> descriptor{};
    // (keyframe slot, feature index) pairs.
    std::vector<std::pair<int, int>> observations;
    bool bad = false;
  };
  struct KeyframeSlot {
    int keyframe = -1;
    Rigid3d T_beam_camera = Rigid3d::Identity();
    KeypointFeatures features;
    std::vector<int> landmark;  // per feature, -1 = none
  };
  // Guided matching of the landmarks against `features` at pose T_beam_camera.
  std::vector<std::pair<int, int>> MatchByProjection(const KeypointFeatures& features,
                                                     const Rigid3d& T_beam_camera, double radius_px,
                                                     const std::vector<int>* skip_features) const;
  void Triangulate(int slot_new, int slot_old, double min_depth, double max_depth);
  // Re-triangulates landmark `l` from all its observations (keyframe poses
  // fixed); false, leaving it unchanged, when they do not agree within
  // max_reprojection_px.
  bool RefineLandmark(int l);

  Camera camera_;
  KeypointOptions options_;
  std::vector<Landmark> landmarks_;
  std::vector<KeyframeSlot> keyframes_;
  std::vector<int> slot_of_keyframe_;  // BeamMap keyframe index -> slot (-1)
};

}  // namespace kerf
