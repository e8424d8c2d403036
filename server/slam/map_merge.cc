#include "server/slam/map_merge.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <sstream>
#include <unordered_map>

#include "server/slam/map_keypoint_bundle.h"

namespace kerf {
namespace {

struct Pair {
  const MapMarker* a;
  const MapMarker* b;
};

bool FitPairs(const std::vector<const Pair*>& pairs, Rigid3d* T_a_b) {
  std::vector<Eigen::Vector3d> src, dst;
  for (const Pair* p : pairs) {
    for (int c = 0; c < 4; ++c) {
      src.push_back(p->b->corners[c]);
      dst.push_back(p->a->corners[c]);
    }
  }
  Sim3d fit;
  if (!UmeyamaFit(src, dst, false, &fit)) return false;
  *T_a_b = fit.Rigid();
  return true;
}

double PairRms(const Pair& p, const Rigid3d& T_a_b) {
  double sum = 0.0;
  for (int c = 0; c < 4; ++c) sum += (T_a_b * p.b->corners[c] - p.a->corners[c]).squaredNorm();
  return std::sqrt(sum / 4);
}

bool SameCamera(const Camera& a, const Camera& b) {
  if (a.model != b.model || a.width != b.width || a.height != b.height ||
      a.params.size() != b.params.size()) {
    return false;
  }
  for (size_t i = 0; i < a.params.size(); ++i) {
    if (std::abs(a.params[i] - b.params[i]) > 1e-9 * std::max(1.0, std::abs(a.params[i]))) {
      return false;
    }
  }
  return true;
}

}  // namespace

std::string MapMergeReport::Summary() const {
  std::ostringstream s;
  s.precision(3);
  s << common_markers << " common markers, " << inlier_markers << " agree (fit RMS "
    << fit_rms * 1e3 << " mm)";
  if (!outlier_ids.empty()) {
    s << ", disagreeing:";
    for (int id : outlier_ids) s << " " << id;
  }
  if (adjusted) s << "; " << ba.BriefReport();
  return s.str();
}

void TransformMap(const Rigid3d& T_a_b, BeamMap* map) {
  for (MapMarker& m : map->markers) {
    m.T_beam_marker = T_a_b * m.T_beam_marker;
    for (auto& c : m.corners) c = T_a_b * c;
  }
  for (Keyframe& kf : map->keyframes) kf.T_beam_camera = T_a_b * kf.T_beam_camera;
  for (Keypoint& k : map->keypoints) k.position_beam = T_a_b * k.position_beam;
}

Status MergeMaps(const MapMergeOptions& options, const BeamMap& a, const BeamMap& b,
                 BeamMap* merged, MapMergeReport* report) {
  MapMergeReport r;
  if (a.family != b.family) {
    return Status::Error("merge refused: tag families differ ('" + a.family + "' vs '" + b.family +
                         "')");
  }
  if (std::abs(a.tag_size - b.tag_size) > 1e-9) {
    return Status::Error("merge refused: tag sizes differ (" + std::to_string(a.tag_size) +
                         " m vs " + std::to_string(b.tag_size) + " m)");
  }
  std::unordered_map<int, const MapMarker*> in_a;
  for (const MapMarker& m : a.markers) in_a[m.id] = &m;
  std::vector<Pair> pairs;
  for (const MapMarker& m : b.markers) {
    auto it = in_a.find(m.id);
    if (it != in_a.end()) pairs.push_back({it->second, &m});
  }
  r.common_markers = int(pairs.size());
  if (r.common_markers < options.min_common_markers) {
    if (report) *report = r;
    return Status::Error("merge refused: the maps share " + std::to_string(r.common_markers) +
                         " markers, at least " + std::to_string(options.min_common_markers) +
                         " are needed; scan more overlap between the two passes");
  }

  // RANSAC with one marker per sample (its 4 corners fix a rigid transform);
  // exhaustive when there are few common markers.
  std::mt19937 rng(options.seed);
  std::vector<int> order(pairs.size());
  std::iota(order.begin(), order.end(), 0);
  if (int(pairs.size()) > options.ransac_iterations) std::shuffle(order.begin(), order.end(), rng);
  const int iterations = std::min<int>(options.ransac_iterations, int(pairs.size()));
  std::vector<const Pair*> best_inliers;
  for (int it = 0; it < iterations; ++it) {
    Rigid3d T;
    if (!FitPairs({&pairs[order[it]]}, &T)) continue;
    std::vector<const Pair*> inliers;
    for (const Pair& p : pairs) {
      if (PairRms(p, T) < options.inlier_threshold) inliers.push_back(&p);
    }
    if (inliers.size() > best_inliers.size()) best_inliers = inliers;
  }
  Rigid3d T_a_b = Rigid3d::Identity();
  if (best_inliers.empty() || !FitPairs(best_inliers, &T_a_b)) {
    if (report) *report = r;
    return Status::Error("merge refused: no rigid transform fits any common marker");
  }
  // Re-collect inliers with the refit, once.
  best_inliers.clear();
  for (const Pair& p : pairs) {
    if (PairRms(p, T_a_b) < options.inlier_threshold) best_inliers.push_back(&p);
  }
  if (!best_inliers.empty()) FitPairs(best_inliers, &T_a_b);
  r.inlier_markers = int(best_inliers.size());
  double sum = 0.0;
  for (const Pair* p : best_inliers) sum += std::pow(PairRms(*p, T_a_b), 2);
  r.fit_rms = best_inliers.empty() ? 0.0 : std::sqrt(sum / best_inliers.size());
  for (const Pair& p : pairs) {
    if (std::find(best_inliers.begin(), best_inliers.end(), &p) == best_inliers.end()) {
      r.outlier_ids.push_back(p.a->id);
    }
  }
  r.T_a_b = T_a_b;
  const double fraction = double(r.inlier_markers) / r.common_markers;
  if (r.inlier_markers < options.min_common_markers || fraction < options.min_inlier_fraction) {
    if (report) *report = r;
    std::ostringstream s;
    s.precision(3);
    s << "merge refused: the overlap is inconsistent: only " << r.inlier_markers << " of "
      << r.common_markers << " common markers agree on one rigid transform within "
      << options.inlier_threshold * 1e3 << " mm (need " << options.min_common_markers << " and "
      << options.min_inlier_fraction * 100 << " %)";
    return Status::Error(s.str());
  }

  BeamMap b_in_a = b;
  TransformMap(T_a_b, &b_in_a);
  BeamMap out = a;
  const std::vector<int> outliers = r.outlier_ids;
  auto is_outlier = [&](int id) {
    return std::find(outliers.begin(), outliers.end(), id) != outliers.end();
  };
  for (const MapMarker& m : b_in_a.markers) {
    if (!in_a.count(m.id)) out.markers.push_back(m);
  }
  const bool same_camera = SameCamera(a.camera, b.camera);
  // B's keypoints follow A's, so B's keyframes' references shift by A's count.
  const int keypoint_offset = int(out.keypoints.size());
  if (same_camera) {
    for (Keyframe kf : b_in_a.keyframes) {
      for (KeypointObservation& o : kf.keypoint_observations) o.keypoint += keypoint_offset;
      // B's views of markers on which the maps disagree would pull A's pose.
      std::vector<MarkerObservation> obs;
      for (const MarkerObservation& o : kf.observations) {
        if (!is_outlier(o.marker_id)) obs.push_back(o);
      }
      kf.observations = std::move(obs);
      out.keyframes.push_back(std::move(kf));
    }
  }
  out.keypoints.insert(out.keypoints.end(), b_in_a.keypoints.begin(), b_in_a.keypoints.end());
  if (options.bundle_adjust && !out.keyframes.empty() && same_camera) {
    BundleAdjustmentOptions ba = options.ba;
    ba.gauge_marker_id = a.markers.front().id;
    KERF_RETURN_IF_ERROR(BundleAdjustMap(ba, options.keypoints, &out, &r.ba)
                             .WithContext("merge: bundle adjustment"));
    r.adjusted = true;
  }
  *merged = std::move(out);
  if (report) *report = r;
  return Status::Ok();
}

}  // namespace kerf
