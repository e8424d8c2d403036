#include "server/tracking/tracker.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <utility>

namespace kerf {
namespace {

constexpr double kPi = 3.14159265358979323846;

double MillisecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

bool NearPrior(const TrackerOptions& o, const Rigid3d& T, const Rigid3d& prior) {
  const double angle = Eigen::AngleAxisd(T.linear().transpose() * prior.linear()).angle();
  return std::abs(angle) <= o.tracking_max_jump_rad &&
         (T.translation() - prior.translation()).norm() <= o.tracking_max_jump_m;
}

}  // namespace

const char* ToString(TrackingState state) {
  switch (state) {
    case TrackingState::kTracking:
      return "tracking";
    case TrackingState::kRelocalized:
      return "relocalized";
    case TrackingState::kLost:
      return "lost";
  }
  return "lost";
}

bool TrackingStateFromString(const std::string& name, TrackingState* state) {
  for (TrackingState s :
       {TrackingState::kTracking, TrackingState::kRelocalized, TrackingState::kLost}) {
    if (name == ToString(s)) {
      *state = s;
      return true;
    }
  }
  return false;
}

std::vector<std::string> TrackingTumColumns(const TrackingResult& result) {
  char rms[32];
  std::snprintf(rms, sizeof(rms), "%.3f", result.rms_px);
  return {std::to_string(result.markers_used()), rms, ToString(result.state)};
}

bool TrackerOptions::Check(std::string* error) const {
  auto fail = [&](const std::string& what) {
    if (error) *error = "tracker options: " + what;
    return false;
  };
  if (!pnp.Check(error)) return false;
  if (full_search_interval < 1) return fail("full_search_interval must be >= 1");
  if (!(roi_margin >= 0.0)) return fail("roi_margin must be >= 0");
  if (!(roi_merge_max_waste >= 1.0)) return fail("roi_merge_max_waste must be >= 1");
  if (!(predicted_min_side_px >= 0.0)) return fail("predicted_min_side_px must be >= 0");
  if (max_roi_markers < 0) return fail("max_roi_markers must be >= 0");
  if (min_predicted_markers < 1) return fail("min_predicted_markers must be >= 1");
  if (!(min_found_fraction >= 0.0 && min_found_fraction <= 1.0)) {
    return fail("min_found_fraction must be in [0, 1]");
  }
  if (!(predicted_max_view_angle_deg > 0.0 && predicted_max_view_angle_deg <= 90.0)) {
    return fail("predicted_max_view_angle_deg must be in (0, 90]");
  }
  if (!(max_prediction_gap_s >= 0.0)) return fail("max_prediction_gap_s must be >= 0");
  if (!(tracking_max_jump_m >= 0.0)) return fail("tracking_max_jump_m must be >= 0");
  if (!(tracking_max_jump_rad >= 0.0)) return fail("tracking_max_jump_rad must be >= 0");
  if (min_markers_against_prior < 1) return fail("min_markers_against_prior must be >= 1");
  if (!(max_rms_px > 0.0)) return fail("max_rms_px must be > 0");
  if (!(max_position_sigma_m > 0.0)) return fail("max_position_sigma_m must be > 0");
  if (!(max_rotation_sigma_rad > 0.0)) return fail("max_rotation_sigma_rad must be > 0");
  return true;
}

Tracker::Tracker(std::shared_ptr<const BeamMap> map, Camera camera, TrackerOptions options,
                 std::unique_ptr<MarkerDetector> detector)
    : map_(std::move(map)),
      camera_(std::move(camera)),
      options_(std::move(options)),
      detector_(std::move(detector)) {
  if (!map_) map_ = std::make_shared<const BeamMap>();
  for (size_t i = 0; i < map_->markers.size(); ++i) {
    marker_index_.emplace(map_->markers[i].id, static_cast<int>(i));
  }
  // Where the lens polynomial stops being monotonic (tan of the angle off
  // axis): beyond it far-off points fold back into the picture, which the
  // real lens never shows, so predicted tags there are not searched for.
  max_normalized_radius_ = 1e9;
  if (camera_.params.size() >= 12 ||
      (camera_.model == CameraModelType::kFisheye && camera_.params.size() >= 8)) {
    for (double phi = 0.0; phi < kPi; phi += kPi / 8) {
      double last = -1.0;
      for (double r = 0.01; r < 20.0; r *= 1.02) {
        const double p[3] = {r * std::cos(phi), r * std::sin(phi), 1.0};
        double px[2];
        if (!ProjectWithModel(camera_.model, camera_.params.data(), p, px)) break;
        const double d = std::hypot((px[0] - camera_.params[2]) / camera_.params[0],
                                    (px[1] - camera_.params[3]) / camera_.params[1]);
        if (!(d > last)) {
          max_normalized_radius_ = std::min(max_normalized_radius_, r / 1.02);
          break;
        }
        last = d;
      }
    }
  }
  std::string error;
  if (!options_.Check(&error)) options_error_ = error;
  if (!camera_.IsValid(&error)) options_error_ = "tracker camera: " + error;
}

void Tracker::Reset() {
  history_.clear();
  last_state_ = TrackingState::kLost;
  frames_since_full_ = 0;
}

std::optional<Rigid3d> Tracker::Predict(double timestamp) const {
  if (history_.empty()) return std::nullopt;
  const Stamped& last = history_.back();
  if (!(std::abs(timestamp - last.timestamp) <= options_.max_prediction_gap_s)) {
    return std::nullopt;
  }
  if (history_.size() < 2) return last.T_beam_camera;
  const Stamped& prev = history_[history_.size() - 2];
  const double dt = last.timestamp - prev.timestamp;
  if (!(dt > 1e-6)) return last.T_beam_camera;
  return Interpolate(prev.T_beam_camera, last.T_beam_camera, (timestamp - prev.timestamp) / dt);
}

std::vector<MarkerCorrespondence> Tracker::Match(
    const std::vector<MarkerDetection>& detections) const {
  std::vector<MarkerCorrespondence> out;
  out.reserve(detections.size());
  for (const MarkerDetection& d : detections) {
    if (!d.family.empty() && !map_->family.empty() && d.family != map_->family) continue;
    const auto it = marker_index_.find(d.id);
    if (it == marker_index_.end()) continue;
    // A second detection of the same id (another beam, a reflection) is
    // dropped: the first one stays and the estimator judges it.
    if (std::any_of(out.begin(), out.end(),
                    [&](const MarkerCorrespondence& c) { return c.marker_id == d.id; })) {
      continue;
    }
    MarkerCorrespondence c;
    c.marker_id = d.id;
    c.corners_beam = map_->markers[it->second].corners;
    c.corners_pixel = d.corners;
    out.push_back(c);
  }
  return out;
}

bool Tracker::PlanRegions(double timestamp, std::vector<cv::Rect>* regions,
                          std::vector<int>* predicted_ids) const {
  regions->clear();
  if (predicted_ids) predicted_ids->clear();
  const std::optional<Rigid3d> predicted = Predict(timestamp);
  if (!predicted) return false;
  const Rigid3d T_camera_beam = predicted->inverse();
  const Eigen::Vector3d eye = predicted->translation();
  const double cos_max = std::cos(options_.predicted_max_view_angle_deg * kPi / 180.0);
  struct Candidate {
    double side;
    int id;
    std::array<Eigen::Vector2d, 4> quad;
  };
  std::vector<Candidate> candidates;
  for (const MapMarker& m : map_->markers) {
    const Eigen::Vector3d centre =
        0.25 * (m.corners[0] + m.corners[1] + m.corners[2] + m.corners[3]);
    const Eigen::Vector3d normal = (m.corners[1] - m.corners[0]).cross(m.corners[0] - m.corners[3]);
    if ((eye - centre).normalized().dot(normal.normalized()) < cos_max) continue;
    std::array<Eigen::Vector2d, 4> quad;
    bool inside = true;
    for (int i = 0; i < 4 && inside; ++i) {
      const Eigen::Vector3d p = T_camera_beam * m.corners[i];
      double px[2];
      inside = p.z() > 1e-3 && p.head<2>().norm() < max_normalized_radius_ * p.z() &&
               ProjectWithModel(camera_.model, camera_.params.data(), p.data(), px);
      if (inside) {
        quad[i] = Eigen::Vector2d(px[0], px[1]);
        inside = camera_.InImage(quad[i], options_.predicted_margin_px);
      }
    }
    if (!inside) continue;
    double side = 0.0;
    for (int i = 0; i < 4; ++i) side = std::max(side, (quad[i] - quad[(i + 1) % 4]).norm());
    if (side < options_.predicted_min_side_px) continue;
    candidates.push_back({side, m.id, quad});
  }
  if (static_cast<int>(candidates.size()) < options_.min_predicted_markers) return false;
  if (options_.max_roi_markers > 0 &&
      static_cast<int>(candidates.size()) > options_.max_roi_markers) {
    std::partial_sort(candidates.begin(), candidates.begin() + options_.max_roi_markers,
                      candidates.end(),
                      [](const Candidate& a, const Candidate& b) { return a.side > b.side; });
    candidates.resize(options_.max_roi_markers);
  }
  std::vector<std::array<Eigen::Vector2d, 4>> quads;
  for (const Candidate& c : candidates) {
    quads.push_back(c.quad);
    if (predicted_ids) predicted_ids->push_back(c.id);
  }
  *regions = CompactRegions(quads, cv::Size(camera_.width, camera_.height), options_.roi_margin,
                            options_.roi_merge_max_waste);
  return !regions->empty();
}

TrackingResult Tracker::Estimate(const std::vector<MarkerDetection>& detections, double timestamp) {
  TrackingResult r;
  r.frame_index = frame_count_;
  r.timestamp = timestamp;
  r.num_detections = static_cast<int>(detections.size());
  if (!options_error_.empty()) {
    r.message = options_error_;
    return r;
  }
  const std::vector<MarkerCorrespondence> corr = Match(detections);
  if (corr.empty()) {
    r.message = "no mapped marker detected (" + std::to_string(detections.size()) + " detections)";
    return r;
  }
  const std::optional<Rigid3d> prior = Predict(timestamp);
  MultiMarkerPnpResult pnp;
  const Status s =
      EstimateMultiMarkerPose(options_.pnp, camera_, corr, prior ? &*prior : nullptr, &pnp);
  r.outlier_marker_ids = pnp.outlier_marker_ids;
  if (!s.ok()) {
    r.message = s.message();
    return r;
  }
  r.rms_px = pnp.rms_px;
  r.used_prior = pnp.used_prior;
  if (pnp.rms_px > options_.max_rms_px) {
    r.message = "reprojection RMS " + std::to_string(pnp.rms_px) + " px above " +
                std::to_string(options_.max_rms_px);
    return r;
  }
  if (PositionSigma(pnp.covariance) > options_.max_position_sigma_m ||
      RotationSigma(pnp.covariance) > options_.max_rotation_sigma_rad) {
    r.message = "pose too uncertain (position sigma " +
                std::to_string(1000.0 * PositionSigma(pnp.covariance)) + " mm, rotation sigma " +
                std::to_string(RotationSigma(pnp.covariance) * 180.0 / kPi) + " deg)";
    return r;
  }
  const bool near_prior = prior && NearPrior(options_, pnp.T_beam_camera, *prior);
  if (prior && !near_prior &&
      static_cast<int>(pnp.inlier_marker_ids.size()) < options_.min_markers_against_prior) {
    const double jump_mm = 1000.0 * (pnp.T_beam_camera.translation() - prior->translation()).norm();
    r.message = std::to_string(pnp.inlier_marker_ids.size()) +
                " marker(s) contradict the motion prediction (" + std::to_string(jump_mm) +
                " mm away): not enough to relocalize";
    return r;
  }
  r.T_beam_camera = pnp.T_beam_camera;
  r.covariance = pnp.covariance;
  r.inlier_marker_ids = pnp.inlier_marker_ids;
  r.state = near_prior ? TrackingState::kTracking : TrackingState::kRelocalized;
  return r;
}

TrackingResult Tracker::ProcessDetections(const std::vector<MarkerDetection>& detections,
                                          double timestamp) {
  const auto start = std::chrono::steady_clock::now();
  TrackingResult r = Estimate(detections, timestamp);
  r.pose_ms = MillisecondsSince(start);
  r.full_frame_search = true;
  if (r.has_pose()) {
    if (r.state == TrackingState::kRelocalized) history_.clear();
    history_.push_back({timestamp, r.T_beam_camera});
    if (history_.size() > 2) history_.erase(history_.begin());
  }
  last_state_ = r.state;
  ++frame_count_;
  return r;
}

TrackingResult Tracker::ProcessImage(const cv::Mat& image, double timestamp) {
  if (!detector_) {
    TrackingResult r;
    r.frame_index = frame_count_++;
    r.timestamp = timestamp;
    r.message = "tracker has no marker detector";
    last_state_ = r.state;
    return r;
  }
  auto start = std::chrono::steady_clock::now();
  std::vector<cv::Rect> regions;
  std::vector<int> predicted_ids;
  bool roi = frames_since_full_ + 1 < options_.full_search_interval &&
             PlanRegions(timestamp, &regions, &predicted_ids);
  std::vector<MarkerDetection> detections;
  if (roi) {
    detections = DetectInEachRegion(detector_.get(), image, regions);
  } else {
    detections = detector_->Detect(image);
  }
  double detect_ms = MillisecondsSince(start);
  start = std::chrono::steady_clock::now();
  TrackingResult r = Estimate(detections, timestamp);
  double pose_ms = MillisecondsSince(start);
  if (roi) {
    // Too many predicted tags missing (occlusion, a wrong prediction): look
    // at the whole frame before giving up on it.
    int found = 0;
    for (const MarkerDetection& d : detections) {
      found += std::count(predicted_ids.begin(), predicted_ids.end(), d.id) > 0 ? 1 : 0;
    }
    if (!r.has_pose() || found < options_.min_found_fraction * predicted_ids.size()) {
      start = std::chrono::steady_clock::now();
      detections = detector_->Detect(image);
      detect_ms += MillisecondsSince(start);
      start = std::chrono::steady_clock::now();
      r = Estimate(detections, timestamp);
      pose_ms += MillisecondsSince(start);
      roi = false;
    }
  }
  r.full_frame_search = !roi;
  r.detect_ms = detect_ms;
  r.pose_ms = pose_ms;
  frames_since_full_ = roi ? frames_since_full_ + 1 : 0;
  if (r.has_pose()) {
    if (r.state == TrackingState::kRelocalized) history_.clear();
    history_.push_back({timestamp, r.T_beam_camera});
    if (history_.size() > 2) history_.erase(history_.begin());
  }
  last_state_ = r.state;
  ++frame_count_;
  return r;
}

}  // namespace kerf
