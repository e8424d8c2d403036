// Robust camera pose from every visible marker whose corners are known in a
// reference frame (the beam): the relocalization core of fabrication tracking,
// also used by mapping to place new keyframes.
//
//   1. Every marker gives two planar-PnP (IPPE) hypotheses of the camera pose.
//      When many markers are visible, hypotheses come from a random sample of
//      them (RANSAC over markers); the motion prior, if any, is one more
//      hypothesis.
//   2. Each hypothesis is scored by the reprojection error of ALL markers'
//      corners (MSAC: per-marker RMS, truncated at the inlier threshold). A
//      marker is an inlier when its corner RMS is below the threshold.
//   3. The best hypothesis is refined over all inlier corners (Gauss–Newton /
//      Levenberg–Marquardt with a Huber loss, analytic Jacobians through the
//      camera model), inliers are re-classified and the solve repeated once.
//   4. With a single inlier marker the two IPPE solutions are compared: the
//      pose is reported only when the better one explains the corners clearly
//      better (`ambiguity_ratio`) or the prior picks one of them.
//
// Example:
//   std::vector<MarkerCorrespondence> corr = ...;   // detected ∩ mapped
//   MultiMarkerPnpResult result;
//   Status s = EstimateMultiMarkerPose({}, camera, corr, /*prior=*/nullptr, &result);
//   if (s.ok()) use(result.T_beam_camera, result.covariance);
//
// Thread-safe: free functions without shared state (the RNG is seeded per
// call from the options).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "mapstore/beam_map.h"
#include "server/core/camera.h"
#include "server/core/geometry.h"
#include "server/core/status.h"
#include "server/markers/marker_detection.h"
#include "server/tracking/pose_covariance.h"

namespace kerf {

// One detected marker matched with its corners in the reference frame.
struct MarkerCorrespondence {
  int marker_id = -1;
  std::array<Eigen::Vector3d, 4> corners_beam;   // 0 TL, 1 TR, 2 BR, 3 BL (metres)
  std::array<Eigen::Vector2d, 4> corners_pixel;  // raw (distorted) image pixels
};

struct MultiMarkerPnpOptions {
  // A marker is an inlier of a pose when the RMS reprojection error of its 4
  // corners is below this (pixels). Also the MSAC truncation.
  double inlier_threshold_px = 3.0;
  // Huber loss threshold of the refinement (pixels).
  double huber_delta_px = 1.0;
  // Up to this many markers every marker contributes its two hypotheses; above
  // it, `ransac_markers` randomly chosen ones do (RANSAC over markers).
  int max_exhaustive_markers = 12;
  int ransac_markers = 12;
  uint64_t seed = 20261212;
  // Single-marker disambiguation: the alternative IPPE solution must have an
  // RMS at least this many times the best one's (and above `ambiguity_floor_px`
  // times the ratio) for the marker alone to decide the pose.
  double ambiguity_ratio = 4.0;
  double ambiguity_floor_px = 0.25;
  // The prior may pick a hypothesis only when it lies within these bounds of it
  // (a camera on a tool moves little between frames).
  double prior_max_rotation_rad = 0.35;   // ~20°
  double prior_max_translation_m = 0.05;  // 5 cm
  // Refinement stops after this many iterations or when the update is tiny.
  int max_iterations = 12;
  // Floor of the corner noise used in the covariance (pixels).
  double min_pixel_sigma = 0.15;
  // Minimum number of inlier markers for a pose without a prior (1 allows an
  // unambiguous single marker).
  int min_inlier_markers = 1;
  // A pose that only one marker agrees with is refused when more than this
  // many other mapped markers were detected and disagree: one tag "explaining"
  // itself against many others is how motion blur (corners off by a few
  // pixels on every tag) produces confident, wrong poses.
  int max_outliers_for_single_marker = 1;

  // Names the first field out of range.
  bool Check(std::string* error) const;
};

struct MultiMarkerPnpResult {
  Rigid3d T_beam_camera = Rigid3d::Identity();
  std::vector<int> inlier_marker_ids;   // markers used by the final solve
  std::vector<int> outlier_marker_ids;  // markers the pose does not explain
  int num_inlier_corners = 0;
  double rms_px = 0.0;  // RMS corner reprojection error over the inliers
  // Covariance of T_beam_camera, convention of server/tracking/pose_covariance.h:
  // (tx, ty, tz, rx, ry, rz) in the beam frame.
  Matrix6d covariance = Matrix6d::Zero();
  double pixel_sigma = 0.0;  // noise used for the covariance
  bool used_prior = false;   // the motion prior resolved a single-marker ambiguity
  int num_hypotheses = 0;
  int iterations = 0;
};

// Camera pose from the correspondences; `T_beam_camera_prior` (optional) is the
// predicted pose. Fails with a message (and leaves `result` with whatever was
// learned, e.g. outliers) when no pose explains the markers, when a single
// marker stays ambiguous, or on malformed input (non-finite values).
Status EstimateMultiMarkerPose(const MultiMarkerPnpOptions& options, const Camera& camera,
                               const std::vector<MarkerCorrespondence>& correspondences,
                               const Rigid3d* T_beam_camera_prior, MultiMarkerPnpResult* result);

// The two IPPE solutions of one marker (T_beam_camera) and the RMS
// reprojection error of the marker's corners under each, best first.
Status CameraPoseHypothesesFromMarker(const Camera& camera,
                                      const MarkerCorrespondence& correspondence,
                                      std::array<Rigid3d, 2>* T_beam_camera,
                                      std::array<double, 2>* rms_px);

// Refines a pose over the given correspondences (all treated as inliers) with
// the Huber loss; fills pose, rms, corners, covariance and iterations.
Status RefineMultiMarkerPose(const MultiMarkerPnpOptions& options, const Camera& camera,
                             const std::vector<MarkerCorrespondence>& correspondences,
                             const Rigid3d& T_beam_camera_initial, MultiMarkerPnpResult* result);

// RMS reprojection error (pixels) of one marker's corners under a pose;
// +infinity when a corner does not project.
double CorrespondenceReprojectionRms(const Camera& camera, const Rigid3d& T_camera_beam,
                                     const MarkerCorrespondence& correspondence);

// Pairs detections with map markers by id (detections of other families or of
// unmapped ids are skipped; a repeated id keeps the first detection and
// appends the id to `duplicate_ids` if given).
std::vector<MarkerCorrespondence> MatchDetectionsToMap(
    const BeamMap& map, const std::vector<MarkerDetection>& detections,
    std::vector<int>* duplicate_ids = nullptr);

}  // namespace kerf
