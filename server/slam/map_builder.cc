#include "server/slam/map_builder.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <limits>
#include <optional>
#include <set>
#include <sstream>

#include "server/slam/corner_cost.h"
#include "server/slam/marker_pose_ambiguity.h"

namespace kerf {
namespace {

double AngleBetween(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0));
}

const std::array<Eigen::Vector2d, 4>& obs_corners_of(const std::vector<MarkerObservation>& obs,
                                                     int id) {
  for (const MarkerObservation& o : obs) {
    if (o.marker_id == id) return o.corners;
  }
  static const std::array<Eigen::Vector2d, 4> kNone{};
  return kNone;
}

// Least-squares marker pose from several views with the cameras held fixed.
Rigid3d RefineMarkerPose(
    const Camera& camera, double tag_size,
    const std::vector<std::pair<Rigid3d, std::array<Eigen::Vector2d, 4>>>& views,
    const Rigid3d& initial) {
  std::array<double, 7> marker = slam_internal::ToPoseBlock(initial);
  std::vector<std::array<double, 7>> cameras;
  cameras.reserve(views.size());
  for (const auto& v : views) cameras.push_back(slam_internal::ToPoseBlock(v.first.inverse()));
  std::vector<double> params = camera.params;
  ceres::Problem::Options problem_options;
  problem_options.manifold_ownership = ceres::TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  ceres::LossFunction* loss = new ceres::HuberLoss(1.0);
  for (size_t i = 0; i < views.size(); ++i) {
    for (int c = 0; c < 4; ++c) {
      slam_internal::AddCornerResidual(&problem, camera, params.data(), cameras[i].data(),
                                       marker.data(), slam_internal::CornerInMarker(c, tag_size),
                                       views[i].second[c], loss);
    }
    problem.SetParameterBlockConstant(cameras[i].data());
  }
  problem.SetParameterBlockConstant(params.data());
  problem.SetManifold(marker.data(), new slam_internal::PoseManifold);
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = 10;
  options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  return summary.IsSolutionUsable() ? slam_internal::FromPoseBlock(marker.data()) : initial;
}

}  // namespace

bool MapBuilderOptions::Check(std::string* error) const {
  auto fail = [&](const std::string& what) {
    if (error) *error = what;
    return false;
  };
  if (!(tag_size > 0)) return fail("tag_size must be > 0 (metres)");
  for (const auto& r : id_ranges) {
    if (r.first > r.second)
      return fail("id range " + std::to_string(r.first) + "-" + std::to_string(r.second) +
                  " is empty");
  }
  if (marker_min_views < 1) return fail("marker_min_views must be >= 1");
  if (marker_max_views < marker_min_views) return fail("marker_max_views < marker_min_views");
  if (max_keyframes_per_marker < 1) return fail("max_keyframes_per_marker must be >= 1");
  if (local_ba_window < 1) return fail("local_ba_window must be >= 1");
  if (local_ba_every_keyframes_tag_rich < 1)
    return fail("local_ba_every_keyframes_tag_rich must be >= 1");
  std::string e;
  if (!keypoints.Check(&e)) return fail(e);
  if (!local_ba.Check(&e)) return fail("local_ba: " + e);
  if (!global_ba.Check(&e)) return fail("global_ba: " + e);
  return true;
}

std::string MappingReport::Summary() const {
  std::ostringstream s;
  s.precision(3);
  s << frames << " frames, " << frames_tracked << " tracked, " << keyframes << " keyframes, "
    << markers << " markers (" << markers_rejected << " candidates rejected, "
    << dropped_markers.size() << " dropped as warped); ";
  if (warped) s << "WARPED, kept on request; ";
  if (keypoints > 0 || frames_tracked_by_keypoints > 0) {
    s << keypoints << " keypoints, " << frames_tracked_by_keypoints
      << " frames tracked from keypoints (" << keypoint_seconds << " s); ";
  }
  s << local_ba_runs << " local BAs in " << local_ba_seconds << " s; " << global_ba.BriefReport()
    << "; quality: " << quality.Summary();
  return s.str();
}

MapBuilder::MapBuilder(const Camera& camera, const MapBuilderOptions& options)
    : camera_(camera), options_(options) {
  map_.beam_id = options.beam_id;
  map_.family = options.family;
  map_.tag_size = options.tag_size;
  map_.camera = camera;
  map_.software_version = options.software_version;
  if (options.keypoints.enabled) {
    keypoints_ = std::make_unique<KeypointMap>(camera, options.keypoints);
  }
}

MapBuilder::~MapBuilder() = default;

std::vector<int> MapBuilder::MarkersPerKeyframe(const BeamMap& map) const {
  std::vector<int> n(map.keyframes.size(), 0);
  for (size_t k = 0; k < map.keyframes.size(); ++k) {
    for (const MarkerObservation& o : map.keyframes[k].observations) {
      n[k] += marker_index_.count(o.marker_id) ? 1 : 0;
    }
  }
  return n;
}

bool MapBuilder::KeypointWantsKeyframe(const Rigid3d& T_beam_camera, int keypoints_used) const {
  if (map_.keyframes.empty()) return true;
  const Rigid3d& last = map_.keyframes.back().T_beam_camera;
  const KeypointOptions& o = options_.keypoints;
  if ((T_beam_camera.translation() - last.translation()).norm() > o.keyframe_translation_m)
    return true;
  const double angle =
      Eigen::AngleAxisd(last.linear().transpose() * T_beam_camera.linear()).angle();
  if (angle > o.keyframe_angle_deg * kDegToRad) return true;
  return keypoints_used < o.keyframe_min_tracked_fraction * keypoints_->last_keyframe_observed();
}

bool MapBuilder::Allowed(int id) const {
  if (options_.id_ranges.empty()) return true;
  for (const auto& r : options_.id_ranges) {
    if (id >= r.first && id <= r.second) return true;
  }
  return false;
}

std::unordered_map<int, Rigid3d> MapBuilder::MarkerPoses() const {
  std::unordered_map<int, Rigid3d> poses;
  for (const MapMarker& m : map_.markers) poses[m.id] = m.T_beam_marker;
  return poses;
}

void MapBuilder::AddMarker(int id, const Rigid3d& T_beam_marker) {
  MapMarker m;
  m.id = id;
  m.T_beam_marker = T_beam_marker;
  m.corners = MarkerCorners(T_beam_marker, options_.tag_size);
  marker_index_[id] = int(map_.markers.size());
  map_.markers.push_back(m);
  candidates_.erase(id);
  // Earlier keyframes may already hold observations of this marker.
  for (size_t k = 0; k < map_.keyframes.size(); ++k) {
    for (const MarkerObservation& o : map_.keyframes[k].observations) {
      if (o.marker_id == id) keyframes_of_marker_[id].push_back(int(k));
    }
  }
}

bool MapBuilder::TryInitialize(const std::vector<MarkerObservation>& obs, Rigid3d* T_beam_camera) {
  int best = -1;
  double best_ratio = 0.0;
  MarkerPoseHypotheses best_h;
  for (size_t i = 0; i < obs.size(); ++i) {
    MarkerPoseHypotheses h;
    if (!EstimateMarkerPoseHypotheses(camera_, options_.tag_size, obs[i].corners, &h).ok())
      continue;
    if (h.rms_px[0] > options_.max_marker_rms_px) continue;
    const double ratio = h.AmbiguityRatio(options_.ambiguity_noise_floor_px);
    if (ratio > best_ratio) {
      best_ratio = ratio;
      best = int(i);
      best_h = h;
    }
  }
  if (best < 0 || best_ratio < options_.init_min_ambiguity_ratio) return false;
  AddMarker(obs[best].marker_id, Rigid3d::Identity());
  *T_beam_camera = best_h.T_camera_marker[0].inverse();
  initialized_ = true;
  return true;
}

bool MapBuilder::TryInitializeFromTwoViews(int64_t frame_index,
                                           const std::vector<MarkerObservation>& obs,
                                           Rigid3d* T_beam_camera) {
  const double tag = options_.tag_size;
  // Hypotheses of the current view's markers.
  std::map<int, MarkerPoseHypotheses> now;
  for (const MarkerObservation& o : obs) {
    MarkerPoseHypotheses h;
    if (EstimateMarkerPoseHypotheses(camera_, tag, o.corners, &h).ok() && h.num_solutions == 2 &&
        h.rms_px[0] <= options_.max_marker_rms_px) {
      now[o.marker_id] = h;
    }
  }
  auto keep_this_view = [&] {
    if (now.size() < 2) return;
    init_view_.frame_index = frame_index;
    init_view_.corners.clear();
    for (const MarkerObservation& o : obs) {
      if (now.count(o.marker_id)) init_view_.corners[o.marker_id] = o.corners;
    }
  };
  if (init_view_.frame_index < 0 ||
      frame_index - init_view_.frame_index > options_.init_two_view_max_gap_frames) {
    keep_this_view();
    return false;
  }
  std::map<int, MarkerPoseHypotheses> then;
  for (const auto& [id, corners] : init_view_.corners) {
    if (!now.count(id)) continue;
    MarkerPoseHypotheses h;
    if (EstimateMarkerPoseHypotheses(camera_, tag, corners, &h).ok() && h.num_solutions == 2)
      then[id] = h;
  }
  if (then.size() < 2) {
    if (then.empty()) keep_this_view();  // nothing in common any more: start over
    return false;
  }
  // The reference marker (the beam frame): the clearest in the current view.
  int ref = then.begin()->first;
  for (const auto& [id, h] : then) {
    if (h.AmbiguityRatio(options_.ambiguity_noise_floor_px) >
        then[ref].AmbiguityRatio(options_.ambiguity_noise_floor_px))
      ref = id;
  }
  // Each hypothesis pair of the reference fixes both cameras in its frame;
  // the other common markers start from their better hypothesis under it,
  // and a two-view bundle adjustment settles everything. The pair whose
  // adjusted cost (squared RMS) is `init_two_view_margin` times below the
  // runner-up's wins; otherwise wait for more baseline.
  struct Candidate {
    double rms;
    int i, j;
    BeamMap map;
  };
  std::vector<Candidate> candidates;
  for (int i = 0; i < 2; ++i) {
    for (int j = 0; j < 2; ++j) {
      const Rigid3d T_c1_m = then[ref].T_camera_marker[i];
      const Rigid3d T_c2_m = now[ref].T_camera_marker[j];
      // Baseline: the two cameras must see the reference from different directions.
      const Eigen::Vector3d e1 = T_c1_m.inverse().translation(),
                            e2 = T_c2_m.inverse().translation();
      if (AngleBetween(e1, e2) < options_.init_two_view_min_angle_deg * kDegToRad) return false;
      Candidate c{0.0, i, j, BeamMap()};
      c.map.tag_size = tag;
      c.map.camera = camera_;
      const Rigid3d T_beam_c1 = T_c1_m.inverse(), T_beam_c2 = T_c2_m.inverse();
      const Rigid3d T_c2_c1 = T_c2_m * T_c1_m.inverse();
      Keyframe k1, k2;
      k1.T_beam_camera = T_beam_c1;
      k2.T_beam_camera = T_beam_c2;
      for (const auto& [id, h1] : then) {
        Rigid3d T_beam_b = Rigid3d::Identity();
        if (id != ref) {
          const int k = MarkerReprojectionRms(camera_, tag, T_c2_c1 * h1.T_camera_marker[0],
                                              obs_corners_of(obs, id)) <=
                                MarkerReprojectionRms(camera_, tag, T_c2_c1 * h1.T_camera_marker[1],
                                                      obs_corners_of(obs, id))
                            ? 0
                            : 1;
          T_beam_b = T_beam_c1 * h1.T_camera_marker[k];
        }
        MapMarker m;
        m.id = id;
        m.T_beam_marker = T_beam_b;
        m.corners = MarkerCorners(T_beam_b, tag);
        (id == ref ? c.map.markers.insert(c.map.markers.begin(), m)
                   : c.map.markers.insert(c.map.markers.end(), m));
        k1.observations.push_back({id, init_view_.corners.at(id)});
        k2.observations.push_back({id, obs_corners_of(obs, id)});
      }
      c.map.keyframes = {k1, k2};
      BundleAdjustmentOptions ba;
      ba.max_iterations = 20;
      ba.outlier_rounds = 0;
      ba.gauge_marker_id = ref;
      BundleAdjustmentSummary summary;
      if (!BundleAdjust(ba, &c.map, &summary).ok()) continue;
      c.rms = summary.final_rms_px;
      candidates.push_back(std::move(c));
    }
  }
  if (candidates.size() < 2) return false;
  std::sort(candidates.begin(), candidates.end(),
            [](const Candidate& a, const Candidate& b) { return a.rms < b.rms; });
  if (candidates[0].rms > options_.max_marker_rms_px ||
      candidates[0].rms * candidates[0].rms * options_.init_two_view_margin >
          candidates[1].rms * candidates[1].rms) {
    return false;
  }
  AddMarker(ref, Rigid3d::Identity());
  *T_beam_camera = candidates[0].map.keyframes[1].T_beam_camera;
  // The first view's other markers become candidate views (the current
  // view's are added by AddFrame).
  const Rigid3d T_beam_c1 = candidates[0].map.keyframes[0].T_beam_camera;
  for (const auto& [id, corners] : init_view_.corners) {
    if (id != ref) candidates_[id].push_back({T_beam_c1, corners});
  }
  initialized_ = true;
  return true;
}

bool MapBuilder::TryInsertMarker(int id) {
  std::vector<View>& views = candidates_[id];
  if (int(views.size()) < options_.marker_min_views) return false;
  // Every view proposes two marker poses; keep the one that explains most views.
  Rigid3d best_pose = Rigid3d::Identity();
  int best_inliers = -1;
  double best_cost = std::numeric_limits<double>::infinity();
  double max_ratio = 0.0;
  for (const View& v : views) {
    MarkerPoseHypotheses h;
    if (!EstimateMarkerPoseHypotheses(camera_, options_.tag_size, v.corners, &h).ok()) continue;
    max_ratio = std::max(max_ratio, h.AmbiguityRatio(options_.ambiguity_noise_floor_px));
    for (int k = 0; k < h.num_solutions; ++k) {
      const Rigid3d T_beam_marker = v.T_beam_camera * h.T_camera_marker[k];
      int inliers = 0;
      double cost = 0.0;
      for (const View& w : views) {
        const double rms = MarkerReprojectionRms(
            camera_, options_.tag_size, w.T_beam_camera.inverse() * T_beam_marker, w.corners);
        const double e = std::min(rms, options_.max_marker_rms_px * 2);
        cost += e * e;
        if (rms < options_.max_marker_rms_px * 2) ++inliers;
      }
      if (inliers > best_inliers || (inliers == best_inliers && cost < best_cost)) {
        best_inliers = inliers;
        best_cost = cost;
        best_pose = T_beam_marker;
      }
    }
  }
  // Keep the views that agree; the rest were wrong or the marker moved.
  std::vector<std::pair<Rigid3d, std::array<Eigen::Vector2d, 4>>> agreeing;
  for (const View& w : views) {
    if (MarkerReprojectionRms(camera_, options_.tag_size, w.T_beam_camera.inverse() * best_pose,
                              w.corners) < options_.max_marker_rms_px * 2) {
      agreeing.emplace_back(w.T_beam_camera, w.corners);
    }
  }
  if (int(agreeing.size()) < options_.marker_min_views) {
    if (int(views.size()) >= options_.marker_max_views) {
      views.erase(views.begin(), views.begin() + views.size() / 2);
      ++markers_rejected_;
    }
    return false;
  }
  // Baseline: viewing directions from the marker must spread, unless a view
  // is unambiguous on its own.
  double spread = 0.0;
  const Eigen::Vector3d centre = best_pose.translation();
  for (size_t i = 0; i < agreeing.size(); ++i) {
    for (size_t j = i + 1; j < agreeing.size(); ++j) {
      spread = std::max(spread, AngleBetween(agreeing[i].first.translation() - centre,
                                             agreeing[j].first.translation() - centre));
    }
  }
  if (spread < options_.marker_min_baseline_deg * kDegToRad &&
      max_ratio < options_.marker_unambiguous_ratio) {
    return false;
  }
  const Rigid3d refined = RefineMarkerPose(camera_, options_.tag_size, agreeing, best_pose);
  for (const auto& v : agreeing) {
    if (MarkerReprojectionRms(camera_, options_.tag_size, v.first.inverse() * refined, v.second) >
        options_.max_marker_rms_px * 2) {
      return false;
    }
  }
  AddMarker(id, refined);
  return true;
}

bool MapBuilder::TagRich(int markers_tracked) const {
  // Never below tau_m: keypoints must keep their say where their weight is > 0.
  return markers_tracked >= options_.tag_rich_markers &&
         markers_tracked >= options_.keypoints.tau_m;
}

bool MapBuilder::WantsKeyframe(const Rigid3d& T_beam_camera, const std::vector<int>& inlier_ids,
                               bool tag_rich) const {
  const Eigen::Vector3d eye = T_beam_camera.translation();
  int fresh = 0;  // inlier markers seen from a new direction
  for (int id : inlier_ids) {
    auto it = keyframes_of_marker_.find(id);
    if (it == keyframes_of_marker_.end() || it->second.empty()) return true;
    if (int(it->second.size()) >= options_.max_keyframes_per_marker) continue;
    const Eigen::Vector3d centre = map_.markers[marker_index_.at(id)].T_beam_marker.translation();
    double nearest = std::numeric_limits<double>::infinity();
    for (int k : it->second) {
      nearest = std::min(
          nearest,
          AngleBetween(eye - centre, map_.keyframes[k].T_beam_camera.translation() - centre));
    }
    if (nearest > options_.keyframe_min_angle_deg * kDegToRad) ++fresh;
  }
  return fresh > 0 &&
         (!tag_rich || fresh >= options_.keyframe_new_view_fraction * double(inlier_ids.size()));
}

void MapBuilder::InsertKeyframe(int64_t frame_index, double timestamp, const Rigid3d& T_beam_camera,
                                const std::vector<MarkerObservation>& obs,
                                const std::vector<int>& outlier_ids, KeypointFeatures* features,
                                const std::vector<int>& tracked_landmarks, bool tag_rich) {
  Keyframe kf;
  kf.frame_index = frame_index;
  kf.timestamp = timestamp;
  kf.T_beam_camera = T_beam_camera;
  const std::set<int> outliers(outlier_ids.begin(), outlier_ids.end());
  for (const MarkerObservation& o : obs) {
    if (!outliers.count(o.marker_id)) kf.observations.push_back(o);
  }
  const int k = int(map_.keyframes.size());
  map_.keyframes.push_back(kf);
  for (const MarkerObservation& o : kf.observations) {
    if (marker_index_.count(o.marker_id)) keyframes_of_marker_[o.marker_id].push_back(k);
  }
  last_keyframe_frame_ = frame_index;
  if (keypoints_ && features) {
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<double> depths;
    const Rigid3d T_camera_beam = T_beam_camera.inverse();
    for (const MarkerObservation& o : kf.observations) {
      auto it = marker_index_.find(o.marker_id);
      if (it == marker_index_.end()) continue;
      depths.push_back((T_camera_beam * map_.markers[it->second].T_beam_marker.translation()).z());
    }
    keypoints_->AddKeyframe(k, T_beam_camera, std::move(*features), tracked_landmarks, depths);
    keypoint_seconds_ +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }

  // Local BA on every `local_ba_every_keyframes`-th keyframe: the keyframes
  // added since the last one and their most recent covisible neighbours
  // vary, with the markers they see.
  pending_local_ba_.push_back(k);
  if (tag_rich && int(pending_local_ba_.size()) < options_.local_ba_every_keyframes_tag_rich)
    return;
  std::set<int> covisible;
  for (int p : pending_local_ba_) {
    for (const MarkerObservation& o : map_.keyframes[p].observations) {
      auto it = keyframes_of_marker_.find(o.marker_id);
      if (it == keyframes_of_marker_.end()) continue;
      covisible.insert(it->second.begin(), it->second.end());
    }
    if (keypoints_) {
      for (int kk : keypoints_->CovisibleKeyframes(p)) covisible.insert(kk);
    }
  }
  for (int p : pending_local_ba_) covisible.erase(p);
  BundleAdjustmentOptions local = options_.local_ba;
  local.variable_keyframes = pending_local_ba_;
  pending_local_ba_.clear();
  for (auto it = covisible.rbegin();
       it != covisible.rend() && int(local.variable_keyframes.size()) < options_.local_ba_window;
       ++it) {
    local.variable_keyframes.push_back(*it);
  }
  std::set<int> markers;
  for (int kk : local.variable_keyframes) {
    for (const MarkerObservation& o : map_.keyframes[kk].observations) {
      if (marker_index_.count(o.marker_id)) markers.insert(o.marker_id);
    }
  }
  local.variable_markers.assign(markers.begin(), markers.end());
  if (map_.keyframes.size() < 2) return;
  BundleAdjustmentSummary summary;
  // A failed local BA leaves the map as it was; the global BA gets another go.
  std::optional<KeypointBundle> bundle;
  if (keypoints_)
    bundle = keypoints_->MakeBundle(MarkersPerKeyframe(map_), local.variable_keyframes);
  if (BundleAdjust(local, &map_, bundle ? &*bundle : nullptr, &summary).ok()) {
    if (bundle) {
      keypoints_->ApplyBundle(*bundle);
      for (int kk : local.variable_keyframes)
        keypoints_->UpdateKeyframePose(kk, map_.keyframes[kk].T_beam_camera);
    }
    ++local_ba_runs_;
    local_ba_seconds_ += summary.seconds;
    if (summary.num_outliers > 0) {
      // Rebuild the marker -> keyframe index lists (observations were dropped).
      keyframes_of_marker_.clear();
      for (size_t kk = 0; kk < map_.keyframes.size(); ++kk) {
        for (const MarkerObservation& o : map_.keyframes[kk].observations) {
          if (marker_index_.count(o.marker_id))
            keyframes_of_marker_[o.marker_id].push_back(int(kk));
        }
      }
    }
  }
}

MappingFrameResult MapBuilder::AddFrame(int64_t frame_index, double timestamp,
                                        const std::vector<MarkerObservation>& observations) {
  return AddFrame(frame_index, timestamp, observations, cv::Mat());
}

MappingFrameResult MapBuilder::AddFrame(int64_t frame_index, double timestamp,
                                        const std::vector<MarkerObservation>& observations,
                                        const cv::Mat& image) {
  MappingFrameResult result;
  const bool use_keypoints = keypoints_ && !image.empty();
  std::optional<KeypointFeatures> features;
  auto get_features = [&]() -> KeypointFeatures& {
    if (!features) {
      const auto t0 = std::chrono::steady_clock::now();
      features = keypoints_->Extract(image);
      keypoint_seconds_ +=
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    }
    return *features;
  };
  std::vector<int> tracked_landmarks;
  bool by_keypoints = false;
  // Filter: allowed ids, ids seen once in this frame.
  std::map<int, int> count;
  for (const MarkerObservation& o : observations) ++count[o.marker_id];
  std::vector<MarkerObservation> obs;
  for (const MarkerObservation& o : observations) {
    if (Allowed(o.marker_id) && count[o.marker_id] == 1) obs.push_back(o);
  }
  StoredFrame stored_frame;
  stored_frame.frame_index = frame_index;
  stored_frame.timestamp = timestamp;
  stored_frame.observations = obs;
  stored_frame.tracked = false;
  frames_.push_back(std::move(stored_frame));

  Rigid3d T_beam_camera = Rigid3d::Identity();
  std::vector<int> inliers, outliers;
  if (!initialized_) {
    if (!TryInitialize(obs, &T_beam_camera) &&
        !(options_.init_two_view && TryInitializeFromTwoViews(frame_index, obs, &T_beam_camera))) {
      result.note = obs.empty() ? "no markers" : "waiting for an unambiguous marker to initialize";
      return result;
    }
    result.initialized_here = true;
    inliers.push_back(map_.markers.front().id);
  } else {
    // Constant-velocity prior from the last two tracked frames.
    Rigid3d prior;
    const Rigid3d* prior_ptr = nullptr;
    if (!trajectory_.empty() &&
        frame_index - trajectory_.back().frame_index <= options_.max_prior_gap_frames) {
      prior = trajectory_.back().T_beam_camera;
      if (trajectory_.size() >= 2) {
        const TrajectoryPose& a = trajectory_[trajectory_.size() - 2];
        const TrajectoryPose& b = trajectory_.back();
        const double steps = double(frame_index - b.frame_index) /
                             std::max<double>(1.0, double(b.frame_index - a.frame_index));
        prior = Interpolate(a.T_beam_camera, b.T_beam_camera, 1.0 + steps);
      }
      prior_ptr = &prior;
    }
    FrameLocalization loc;
    const Status s = LocalizeFrame(options_.localizer, camera_, options_.tag_size, MarkerPoses(),
                                   obs, prior_ptr, &loc);
    const int n_markers = s.ok() ? int(loc.inlier_ids.size()) : 0;
    if (s.ok()) {
      T_beam_camera = loc.T_beam_camera;
      inliers = loc.inlier_ids;
      outliers = loc.outlier_ids;
    }
    // Fewer than tau_m markers: the keypoints (with the corners of the
    // markers that were found) give the pose.
    if (use_keypoints && n_markers < options_.keypoints.tau_m && keypoints_->num_landmarks() > 0 &&
        (s.ok() || prior_ptr)) {
      const auto t0 = std::chrono::steady_clock::now();
      std::vector<PointMatch> extra;
      for (const MarkerObservation& o : obs) {
        if (!s.ok() || !std::count(inliers.begin(), inliers.end(), o.marker_id)) continue;
        const MapMarker& m = map_.markers[marker_index_.at(o.marker_id)];
        for (int c = 0; c < 4; ++c) extra.push_back({m.corners[c], o.corners[c]});
      }
      KeypointTrackResult track;
      std::string why;
      const bool ok = keypoints_->Track(get_features(), s.ok() ? loc.T_beam_camera : *prior_ptr,
                                        extra, &track, &why);
      keypoint_seconds_ +=
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (ok) {
        T_beam_camera = track.T_beam_camera;
        tracked_landmarks = std::move(track.landmark_of_feature);
        result.keypoints_used = track.inliers;
        by_keypoints = true;
        ++frames_by_keypoints_;
      } else if (!s.ok()) {
        result.note = s.message() + "; " + why;
        return result;
      }
    } else if (!s.ok()) {
      result.note = s.message();
      return result;
    }
  }
  result.tracked = true;
  frames_.back().tracked = true;
  ++frames_tracked_;

  // Unmapped markers collect views; insert those that became consistent.
  for (const MarkerObservation& o : obs) {
    if (marker_index_.count(o.marker_id)) continue;
    std::vector<View>& views = candidates_[o.marker_id];
    views.push_back({T_beam_camera, o.corners});
    if (int(views.size()) > options_.marker_max_views) views.erase(views.begin());
    if (TryInsertMarker(o.marker_id)) ++result.markers_added;
  }

  // Tag-rich frames (docs/mapping.md "Keyframe policy"): the markers alone
  // carry the map, so fewer keyframes, no ORB and deferred local BAs; the
  // rest keep every lever the keypoint bridge needs.
  const bool tag_rich = TagRich(int(inliers.size()));
  const bool gap_ok =
      frame_index - last_keyframe_frame_ >=
      (tag_rich ? options_.keyframe_min_frame_gap_tag_rich : options_.keyframe_min_frame_gap);
  const bool keyframe =
      result.initialized_here || result.markers_added > 0 ||
      (gap_ok && WantsKeyframe(T_beam_camera, inliers, tag_rich)) ||
      (gap_ok && by_keypoints && KeypointWantsKeyframe(T_beam_camera, result.keypoints_used));
  if (keyframe) {
    InsertKeyframe(frame_index, timestamp, T_beam_camera, obs, outliers,
                   use_keypoints && !tag_rich ? &get_features() : nullptr, tracked_landmarks,
                   tag_rich);
    T_beam_camera = map_.keyframes.back().T_beam_camera;
    result.keyframe = true;
  }
  result.markers_used = int(inliers.size());
  result.T_beam_camera = T_beam_camera;
  StoredFrame& stored = frames_.back();
  stored.by_keypoints = by_keypoints;
  stored.T_beam_camera = T_beam_camera;
  if (!map_.keyframes.empty()) {
    stored.reference_keyframe = int(map_.keyframes.size()) - 1;
    stored.T_reference = map_.keyframes.back().T_beam_camera;
  }
  trajectory_.push_back({frame_index, timestamp, T_beam_camera, result.markers_used});
  return result;
}

Status MapBuilder::Finish(BeamMap* out, MappingReport* report) {
  MappingReport r;
  r.frames = int(frames_.size());
  r.frames_tracked = frames_tracked_;
  r.local_ba_runs = local_ba_runs_;
  r.local_ba_seconds = local_ba_seconds_;
  r.markers_rejected = markers_rejected_ + int(candidates_.size());
  std::string error;
  if (!options_.Check(&error)) return Status::Error("mapping options: " + error);
  if (!initialized_) {
    if (report) *report = r;
    return Status::Error("mapping never initialized: in " + std::to_string(frames_.size()) +
                         " frames no marker was seen clearly enough (IPPE ambiguity ratio >= " +
                         std::to_string(options_.init_min_ambiguity_ratio) +
                         "); view a tag obliquely and closer");
  }
  BeamMap map = map_;
  // Observations of markers that never made it into the map are not kept.
  for (Keyframe& kf : map.keyframes) {
    std::vector<MarkerObservation> kept;
    for (const MarkerObservation& o : kf.observations) {
      if (marker_index_.count(o.marker_id)) kept.push_back(o);
    }
    kf.observations = std::move(kept);
  }
  BundleAdjustmentOptions global = options_.global_ba;
  global.gauge_marker_id = map.markers.front().id;
  // Keypoints join the global BA with their weights; refined landmarks and
  // dropped observations go back into the keypoint map.
  auto adjust = [&](const char* what) -> Status {
    std::optional<KeypointBundle> bundle;
    if (keypoints_ && keypoints_->num_landmarks() > 0)
      bundle = keypoints_->MakeBundle(MarkersPerKeyframe(map));
    KERF_RETURN_IF_ERROR(
        BundleAdjust(global, &map, bundle ? &*bundle : nullptr, &r.global_ba).WithContext(what));
    if (bundle) {
      keypoints_->ApplyBundle(*bundle);
      if (options_.final_markers_only_ba) {
        // The keypoints have placed what only they connect; where tags
        // constrain the geometry, the tags' corners (~0.1 px) decide it,
        // not hundreds of ~1 px ORB points (keypoint-only keyframes are not
        // in this problem and stay where the hybrid adjustment put them).
        BundleAdjustmentSummary markers_only;
        KERF_RETURN_IF_ERROR(BundleAdjust(global, &map, nullptr, &markers_only).WithContext(what));
        r.global_ba.final_rms_px = markers_only.final_rms_px;
        r.global_ba.num_outliers += markers_only.num_outliers;
        r.global_ba.seconds += markers_only.seconds;
        r.global_ba.iterations += markers_only.iterations;
      }
    }
    return Status::Ok();
  };
  KERF_RETURN_IF_ERROR(adjust("global bundle adjustment"));

  r.quality = AssessMapQuality(options_.quality, map);
  // A map bent as a whole (rolling shutter, wrong calibration, fast motion):
  // every tag fits its views at ~1 px, yet the residual is far above the
  // noise floor everywhere. Checked first: tags flagged in such a map are
  // symptoms of the same bend, and dropping them repairs nothing.
  auto check_bent = [&]() -> Status {
    if (!r.quality.warped()) return Status::Ok();
    if (!options_.keep_warped_map) {
      if (report) *report = r;
      return Status::Error(r.quality.residuals.message +
                           " (to keep it anyway: MapBuilderOptions::keep_warped_map, "
                           "kerf map --allow-warped)");
    }
    r.warped = true;  // kept on request, as it is
    return Status::Ok();
  };
  KERF_RETURN_IF_ERROR(check_bent());
  // Warped markers: drop, re-adjust, re-check.
  if (!r.quality.ok() && !r.warped) {
    const double fraction = double(r.quality.flagged_ids.size()) / map.markers.size();
    if (fraction > options_.max_warped_fraction) {
      if (report) *report = r;
      return Status::Error("the map is warped (" + std::to_string(r.quality.flagged_ids.size()) +
                           " of " + std::to_string(map.markers.size()) +
                           " markers inconsistent): " + r.quality.Summary());
    }
    const std::set<int> drop(r.quality.flagged_ids.begin(), r.quality.flagged_ids.end());
    if (drop.count(global.gauge_marker_id)) {
      if (report) *report = r;
      return Status::Error("the marker that defines the beam frame is inconsistent: " +
                           r.quality.Summary());
    }
    std::vector<MapMarker> kept;
    for (const MapMarker& m : map.markers) {
      if (!drop.count(m.id)) kept.push_back(m);
    }
    map.markers = std::move(kept);
    for (Keyframe& kf : map.keyframes) {
      std::vector<MarkerObservation> obs;
      for (const MarkerObservation& o : kf.observations) {
        if (!drop.count(o.marker_id)) obs.push_back(o);
      }
      kf.observations = std::move(obs);
    }
    r.dropped_markers.assign(drop.begin(), drop.end());
    KERF_RETURN_IF_ERROR(adjust("global bundle adjustment (repair)"));
    r.quality = AssessMapQuality(options_.quality, map);
    if (!r.quality.ok()) {
      if (report) *report = r;
      return Status::Error("the map is still warped after dropping markers: " +
                           r.quality.Summary());
    }
    KERF_RETURN_IF_ERROR(check_bent());
  }
  r.keyframes = int(map.keyframes.size());
  r.markers = int(map.markers.size());

  // Trajectory against the final map.
  if (options_.relocalize_trajectory) {
    std::unordered_map<int, Rigid3d> poses;
    for (const MapMarker& m : map.markers) poses[m.id] = m.T_beam_marker;
    for (const StoredFrame& f : frames_) {
      if (!f.tracked) continue;
      if (f.by_keypoints && f.reference_keyframe >= 0) {
        // Where its keyframe moved in the bundle adjustment, the frame moves too.
        const Rigid3d T = map.keyframes[f.reference_keyframe].T_beam_camera *
                          f.T_reference.inverse() * f.T_beam_camera;
        r.trajectory.push_back({f.frame_index, f.timestamp, T, 0});
        continue;
      }
      FrameLocalization loc;
      const TrajectoryPose* previous = r.trajectory.empty() ? nullptr : &r.trajectory.back();
      const Rigid3d* prior =
          previous && f.frame_index - previous->frame_index <= options_.max_prior_gap_frames
              ? &previous->T_beam_camera
              : nullptr;
      if (!LocalizeFrame(options_.localizer, map.camera, map.tag_size, poses, f.observations, prior,
                         &loc)
               .ok()) {
        continue;
      }
      r.trajectory.push_back(
          {f.frame_index, f.timestamp, loc.T_beam_camera, int(loc.inlier_ids.size())});
    }
  } else {
    r.trajectory = trajectory_;
  }
  if (keypoints_) {
    keypoints_->ExportTo(&map);
    r.keypoints = int(map.keypoints.size());
  }
  r.frames_tracked_by_keypoints = frames_by_keypoints_;
  r.keypoint_seconds = keypoint_seconds_;
  map.created_unix = int64_t(std::time(nullptr));
  map.software_version = options_.software_version;
  *out = std::move(map);
  if (report) *report = std::move(r);
  return Status::Ok();
}

}  // namespace kerf
