#include "server/tracking/multi_marker_pnp.h"

#include <ceres/jet.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <opencv2/calib3d.hpp>
#include <random>
#include <string>

namespace kerf {
namespace {

int RequiredParams(CameraModelType model) { return model == CameraModelType::kFisheye ? 8 : 12; }

bool CameraUsable(const Camera& camera, std::string* error) {
  const int need = RequiredParams(camera.model);
  if (static_cast<int>(camera.params.size()) < need) {
    *error = "camera has " + std::to_string(camera.params.size()) + " parameters, the " +
             std::string(camera.model == CameraModelType::kFisheye ? "fisheye" : "pinhole") +
             " model needs " + std::to_string(need);
    return false;
  }
  for (double p : camera.params) {
    if (!std::isfinite(p)) {
      *error = "camera parameters are not finite";
      return false;
    }
  }
  if (!(camera.params[0] > 0.0) || !(camera.params[1] > 0.0)) {
    *error = "camera focal lengths must be positive";
    return false;
  }
  return true;
}

bool CorrespondenceFinite(const MarkerCorrespondence& c) {
  for (int i = 0; i < 4; ++i) {
    if (!c.corners_beam[i].allFinite() || !c.corners_pixel[i].allFinite()) return false;
  }
  return true;
}

bool ProjectPoint(const Camera& camera, const Eigen::Vector3d& p_camera, Eigen::Vector2d* pixel) {
  double px[2];
  if (!ProjectWithModel(camera.model, camera.params.data(), p_camera.data(), px)) return false;
  (*pixel) << px[0], px[1];
  return std::isfinite(px[0]) && std::isfinite(px[1]);
}

// Exp(δ) for δ = (ω, v) as the solver's retraction: rotation by ω, then
// translation by v (first-order consistent with the Jacobian at δ = 0).
Rigid3d Retract(const Vector6d& delta) {
  Rigid3d T = Rigid3d::Identity();
  const Eigen::Vector3d w = delta.head<3>();
  const double angle = w.norm();
  if (angle > 1e-15) T.linear() = Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
  T.translation() = delta.tail<3>();
  return T;
}

// A right-handed frame on the marker's plane: origin at the centroid, x from
// the left edge to the right edge, z out of the face (TL, TR, BR, BL clockwise
// seen from the front).
Rigid3d MarkerLocalFrame(const std::array<Eigen::Vector3d, 4>& c) {
  const Eigen::Vector3d origin = 0.25 * (c[0] + c[1] + c[2] + c[3]);
  Eigen::Vector3d x = (c[1] - c[0]) + (c[2] - c[3]);
  const Eigen::Vector3d y_guess = (c[0] - c[3]) + (c[1] - c[2]);
  Eigen::Vector3d z = x.cross(y_guess);
  x.normalize();
  z.normalize();
  const Eigen::Vector3d y = z.cross(x);
  Rigid3d T = Rigid3d::Identity();
  T.linear().col(0) = x;
  T.linear().col(1) = y;
  T.linear().col(2) = z;
  T.translation() = origin;
  return T;
}

struct Hypothesis {
  Rigid3d T_beam_camera;
  int source_marker = -1;  // index into the correspondences; -1 = prior
};

struct Score {
  double msac = std::numeric_limits<double>::infinity();
  int inliers = 0;
};

Score ScoreHypothesis(const MultiMarkerPnpOptions& options, const Camera& camera,
                      const std::vector<MarkerCorrespondence>& corr, const Rigid3d& T_beam_camera,
                      std::vector<double>* rms_per_marker) {
  const Rigid3d T_camera_beam = T_beam_camera.inverse();
  const double thr2 = options.inlier_threshold_px * options.inlier_threshold_px;
  Score s;
  s.msac = 0.0;
  if (rms_per_marker) rms_per_marker->resize(corr.size());
  for (size_t m = 0; m < corr.size(); ++m) {
    const double rms = CorrespondenceReprojectionRms(camera, T_camera_beam, corr[m]);
    if (rms_per_marker) (*rms_per_marker)[m] = rms;
    const double r2 = rms * rms;
    if (r2 < thr2) {
      ++s.inliers;
      s.msac += r2;
    } else {
      s.msac += thr2;
    }
  }
  return s;
}

std::vector<MarkerCorrespondence> Select(const std::vector<MarkerCorrespondence>& corr,
                                         const std::vector<double>& rms, double threshold) {
  std::vector<MarkerCorrespondence> out;
  for (size_t m = 0; m < corr.size(); ++m) {
    if (rms[m] < threshold) out.push_back(corr[m]);
  }
  return out;
}

void FillOutliers(const std::vector<MarkerCorrespondence>& corr, const std::vector<double>& rms,
                  double threshold, MultiMarkerPnpResult* result) {
  result->outlier_marker_ids.clear();
  for (size_t m = 0; m < corr.size(); ++m) {
    if (!(rms[m] < threshold)) result->outlier_marker_ids.push_back(corr[m].marker_id);
  }
  std::sort(result->outlier_marker_ids.begin(), result->outlier_marker_ids.end());
}

bool WithinPrior(const MultiMarkerPnpOptions& options, const Rigid3d& a, const Rigid3d& prior) {
  const Eigen::AngleAxisd d(a.linear().transpose() * prior.linear());
  return std::abs(d.angle()) <= options.prior_max_rotation_rad &&
         (a.translation() - prior.translation()).norm() <= options.prior_max_translation_m;
}

// Rotation angle plus translation in units of 1 rad per 5 cm: a single
// distance to rank hypotheses against the prior.
double PriorDistance(const Rigid3d& a, const Rigid3d& prior) {
  const Eigen::AngleAxisd d(a.linear().transpose() * prior.linear());
  return std::abs(d.angle()) + (a.translation() - prior.translation()).norm() / 0.05;
}

}  // namespace

bool MultiMarkerPnpOptions::Check(std::string* error) const {
  auto fail = [&](const std::string& what) {
    if (error) *error = "multi-marker PnP options: " + what;
    return false;
  };
  if (!(inlier_threshold_px > 0.0)) return fail("inlier_threshold_px must be > 0");
  if (!(huber_delta_px >= 0.0)) return fail("huber_delta_px must be >= 0");
  if (max_exhaustive_markers < 1) return fail("max_exhaustive_markers must be >= 1");
  if (ransac_markers < 1) return fail("ransac_markers must be >= 1");
  if (!(ambiguity_ratio >= 1.0)) return fail("ambiguity_ratio must be >= 1");
  if (!(ambiguity_floor_px >= 0.0)) return fail("ambiguity_floor_px must be >= 0");
  if (!(prior_max_rotation_rad >= 0.0)) return fail("prior_max_rotation_rad must be >= 0");
  if (!(prior_max_translation_m >= 0.0)) return fail("prior_max_translation_m must be >= 0");
  if (max_iterations < 1) return fail("max_iterations must be >= 1");
  if (!(min_pixel_sigma > 0.0)) return fail("min_pixel_sigma must be > 0");
  if (min_inlier_markers < 1) return fail("min_inlier_markers must be >= 1");
  if (max_outliers_for_single_marker < 0)
    return fail("max_outliers_for_single_marker must be >= 0");
  return true;
}

double CorrespondenceReprojectionRms(const Camera& camera, const Rigid3d& T_camera_beam,
                                     const MarkerCorrespondence& c) {
  double sum = 0.0;
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector3d p = T_camera_beam * c.corners_beam[i];
    Eigen::Vector2d px;
    if (p.z() <= 1e-6 || !ProjectPoint(camera, p, &px)) {
      return std::numeric_limits<double>::infinity();
    }
    sum += (px - c.corners_pixel[i]).squaredNorm();
  }
  return std::sqrt(sum / 4.0);
}

Status CameraPoseHypothesesFromMarker(const Camera& camera, const MarkerCorrespondence& c,
                                      std::array<Rigid3d, 2>* T_beam_camera,
                                      std::array<double, 2>* rms_px) {
  std::string error;
  if (!CameraUsable(camera, &error)) return Status::Error(error);
  if (!CorrespondenceFinite(c)) {
    return Status::Error("marker " + std::to_string(c.marker_id) + ": non-finite corners");
  }
  const Rigid3d T_beam_local = MarkerLocalFrame(c.corners_beam);
  const Rigid3d T_local_beam = T_beam_local.inverse();
  std::vector<cv::Point3d> object(4);
  std::vector<cv::Point2d> image(4);
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector3d p = T_local_beam * c.corners_beam[i];
    object[i] = cv::Point3d(p.x(), p.y(), 0.0);
    Eigen::Vector2d n;
    if (!camera.Undistort(c.corners_pixel[i], &n)) {
      return Status::Error("marker " + std::to_string(c.marker_id) + ": corner " +
                           std::to_string(i) + " cannot be undistorted");
    }
    image[i] = cv::Point2d(n.x(), n.y());
  }
  std::vector<cv::Mat> rvecs, tvecs;
  int count = 0;
  try {
    count = cv::solvePnPGeneric(object, image, cv::Mat::eye(3, 3, CV_64F), cv::noArray(), rvecs,
                                tvecs, false, cv::SOLVEPNP_IPPE);
  } catch (const cv::Exception& e) {
    return Status::Error("marker " + std::to_string(c.marker_id) + ": IPPE failed: " + e.what());
  }
  if (count < 1) {
    return Status::Error("marker " + std::to_string(c.marker_id) + ": IPPE found no solution");
  }
  std::array<std::pair<double, Rigid3d>, 2> sols;
  for (int k = 0; k < 2; ++k) {
    const int j = std::min(k, count - 1);
    const Eigen::Vector3d r(rvecs[j].at<double>(0), rvecs[j].at<double>(1), rvecs[j].at<double>(2));
    const Eigen::Vector3d t(tvecs[j].at<double>(0), tvecs[j].at<double>(1), tvecs[j].at<double>(2));
    Rigid3d T_camera_local = Rigid3d::Identity();
    const double angle = r.norm();
    if (angle > 1e-15)
      T_camera_local.linear() = Eigen::AngleAxisd(angle, r / angle).toRotationMatrix();
    T_camera_local.translation() = t;
    const Rigid3d T_camera_beam = T_camera_local * T_local_beam;
    sols[k] = {CorrespondenceReprojectionRms(camera, T_camera_beam, c), T_camera_beam.inverse()};
  }
  if (sols[1].first < sols[0].first) std::swap(sols[0], sols[1]);
  for (int k = 0; k < 2; ++k) {
    (*T_beam_camera)[k] = sols[k].second;
    (*rms_px)[k] = sols[k].first;
  }
  return Status::Ok();
}

Status RefineMultiMarkerPose(const MultiMarkerPnpOptions& options, const Camera& camera,
                             const std::vector<MarkerCorrespondence>& corr,
                             const Rigid3d& T_beam_camera_initial, MultiMarkerPnpResult* result) {
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector2d> pixels;
  points.reserve(4 * corr.size());
  pixels.reserve(4 * corr.size());
  for (const MarkerCorrespondence& c : corr) {
    for (int i = 0; i < 4; ++i) {
      points.push_back(c.corners_beam[i]);
      pixels.push_back(c.corners_pixel[i]);
    }
  }
  Rigid3d T_camera_beam = T_beam_camera_initial.inverse();
  CameraNormalEquations eq =
      BuildCameraNormalEquations(camera, T_camera_beam, points, pixels, options.huber_delta_px);
  if (eq.num_points < 4 || eq.num_failed > 0) {
    return Status::Error("pose refinement: " + std::to_string(eq.num_failed) + " of " +
                         std::to_string(points.size()) + " corners are behind the camera");
  }
  double lambda = 1e-4;
  int it = 0;
  for (; it < options.max_iterations; ++it) {
    Matrix6d H = eq.information;
    H.diagonal() += lambda * eq.information.diagonal().cwiseMax(1e-9);
    const Vector6d delta = H.ldlt().solve(-eq.gradient);
    if (!delta.allFinite()) break;
    const Rigid3d candidate = Retract(delta) * T_camera_beam;
    const CameraNormalEquations eq_new =
        BuildCameraNormalEquations(camera, candidate, points, pixels, options.huber_delta_px);
    if (eq_new.num_failed == 0 && eq_new.robust_cost <= eq.robust_cost) {
      T_camera_beam = candidate;
      eq = eq_new;
      lambda = std::max(1e-8, lambda * 0.1);
      if (delta.squaredNorm() < 1e-20) break;
    } else {
      lambda *= 10.0;
      if (lambda > 1e6) break;
    }
  }
  result->T_beam_camera = T_camera_beam.inverse();
  result->iterations = it;
  result->num_inlier_corners = eq.num_points;
  result->rms_px = std::sqrt(eq.squared_error / std::max(1, eq.num_points));
  result->inlier_marker_ids.clear();
  for (const MarkerCorrespondence& c : corr) result->inlier_marker_ids.push_back(c.marker_id);
  std::sort(result->inlier_marker_ids.begin(), result->inlier_marker_ids.end());
  const int dof = 2 * eq.num_points - 6;
  double sigma2 = dof > 0 ? eq.squared_error / dof : 0.0;
  sigma2 = std::max(sigma2, options.min_pixel_sigma * options.min_pixel_sigma);
  result->pixel_sigma = std::sqrt(sigma2);
  if (!BeamCovarianceFromCameraInformation(eq.information, sigma2, result->T_beam_camera,
                                           &result->covariance)) {
    return Status::Error("pose refinement: the corners do not constrain all 6 degrees of freedom");
  }
  return Status::Ok();
}

Status EstimateMultiMarkerPose(const MultiMarkerPnpOptions& options, const Camera& camera,
                               const std::vector<MarkerCorrespondence>& input, const Rigid3d* prior,
                               MultiMarkerPnpResult* result) {
  *result = MultiMarkerPnpResult();
  std::string error;
  if (!options.Check(&error)) return Status::Error(error);
  if (!CameraUsable(camera, &error)) return Status::Error(error);
  if (prior && !prior->matrix().allFinite()) prior = nullptr;

  std::vector<MarkerCorrespondence> corr;
  corr.reserve(input.size());
  for (const MarkerCorrespondence& c : input) {
    if (CorrespondenceFinite(c)) {
      corr.push_back(c);
    } else {
      result->outlier_marker_ids.push_back(c.marker_id);
    }
  }
  if (corr.empty()) return Status::Error("no mapped marker with finite corners in view");
  const double thr = options.inlier_threshold_px;
  std::vector<double> rms;

  // Fast path while tracking: the prediction already explains two or more
  // markers, so the IPPE hypotheses cannot do better than refining it.
  if (prior) {
    const Score s = ScoreHypothesis(options, camera, corr, *prior, &rms);
    if (s.inliers >= 2) {
      // Widen the gate for the first solve: the prediction may be a few
      // pixels off while every marker is still an inlier.
      std::vector<MarkerCorrespondence> inliers = Select(corr, rms, 2.0 * thr);
      MultiMarkerPnpResult refined;
      if (RefineMultiMarkerPose(options, camera, inliers, *prior, &refined).ok()) {
        ScoreHypothesis(options, camera, corr, refined.T_beam_camera, &rms);
        inliers = Select(corr, rms, thr);
        if (inliers.size() >= 2 &&
            RefineMultiMarkerPose(options, camera, inliers, refined.T_beam_camera, &refined).ok()) {
          ScoreHypothesis(options, camera, corr, refined.T_beam_camera, &rms);
          if (static_cast<int>(Select(corr, rms, thr).size()) >= 2) {
            refined.num_hypotheses = 1;
            *result = refined;
            FillOutliers(corr, rms, thr, result);
            return Status::Ok();
          }
        }
      }
    }
  }

  // Hypotheses: both IPPE solutions of every (or a random sample of) marker.
  std::vector<int> order(corr.size());
  std::iota(order.begin(), order.end(), 0);
  if (static_cast<int>(corr.size()) > options.max_exhaustive_markers) {
    std::mt19937_64 rng(options.seed);
    std::shuffle(order.begin(), order.end(), rng);
    order.resize(std::min<size_t>(order.size(), options.ransac_markers));
  }
  std::vector<Hypothesis> hypotheses;
  std::vector<std::array<Rigid3d, 2>> ippe(corr.size());
  std::vector<std::array<double, 2>> ippe_rms(
      corr.size(),
      {std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()});
  std::vector<bool> have_ippe(corr.size(), false);
  for (int m : order) {
    if (CameraPoseHypothesesFromMarker(camera, corr[m], &ippe[m], &ippe_rms[m]).ok()) {
      have_ippe[m] = true;
      for (int k = 0; k < 2; ++k) hypotheses.push_back({ippe[m][k], m});
    }
  }
  if (prior) hypotheses.push_back({*prior, -1});
  result->num_hypotheses = static_cast<int>(hypotheses.size());
  if (hypotheses.empty()) return Status::Error("no marker gave a pose hypothesis");

  int best = -1;
  Score best_score;
  for (size_t h = 0; h < hypotheses.size(); ++h) {
    const Score s = ScoreHypothesis(options, camera, corr, hypotheses[h].T_beam_camera, nullptr);
    if (s.inliers > 0 && s.msac < best_score.msac) {
      best_score = s;
      best = static_cast<int>(h);
    }
  }
  if (best < 0) {
    for (const MarkerCorrespondence& c : corr) result->outlier_marker_ids.push_back(c.marker_id);
    std::sort(result->outlier_marker_ids.begin(), result->outlier_marker_ids.end());
    return Status::Error("no pose hypothesis explains any marker within " + std::to_string(thr) +
                         " px");
  }

  // Refine on the inliers, re-classify, refine again if the set changed.
  Rigid3d T = hypotheses[best].T_beam_camera;
  ScoreHypothesis(options, camera, corr, T, &rms);
  std::vector<MarkerCorrespondence> inliers = Select(corr, rms, thr);
  MultiMarkerPnpResult refined;
  for (int round = 0; round < 2; ++round) {
    Status s = RefineMultiMarkerPose(options, camera, inliers, T, &refined);
    if (!s.ok()) return s;
    T = refined.T_beam_camera;
    ScoreHypothesis(options, camera, corr, T, &rms);
    std::vector<MarkerCorrespondence> again = Select(corr, rms, thr);
    if (again.empty()) break;
    const bool same = again.size() == inliers.size();
    inliers = std::move(again);
    if (same) break;
  }
  if (inliers.empty()) {
    FillOutliers(corr, rms, thr, result);
    return Status::Error("refined pose explains no marker");
  }
  if (inliers.size() != refined.inlier_marker_ids.size()) {
    KERF_RETURN_IF_ERROR(RefineMultiMarkerPose(options, camera, inliers, T, &refined));
    ScoreHypothesis(options, camera, corr, refined.T_beam_camera, &rms);
  }

  // A single marker: its two IPPE solutions must be told apart, by the
  // corners themselves or by the prior.
  if (inliers.size() == 1 &&
      static_cast<int>(corr.size()) - 1 > options.max_outliers_for_single_marker) {
    FillOutliers(corr, rms, thr, result);
    return Status::Error("only marker " + std::to_string(inliers[0].marker_id) + " of " +
                         std::to_string(corr.size()) +
                         " agrees with the best pose (blurred or wrong detections)");
  }
  if (inliers.size() == 1) {
    size_t m = 0;
    while (m < corr.size() && corr[m].marker_id != inliers[0].marker_id) ++m;
    if (!have_ippe[m]) {
      if (!CameraPoseHypothesesFromMarker(camera, corr[m], &ippe[m], &ippe_rms[m]).ok()) {
        return Status::Error("marker " + std::to_string(corr[m].marker_id) +
                             ": no IPPE solution to check the single-marker pose");
      }
    }
    const double floor = std::max(ippe_rms[m][0], options.ambiguity_floor_px);
    const bool distinct = ippe_rms[m][1] >= options.ambiguity_ratio * floor;
    if (!distinct) {
      if (!prior) {
        FillOutliers(corr, rms, thr, result);
        return Status::Error("marker " + std::to_string(corr[m].marker_id) +
                             " alone is ambiguous (IPPE solutions " +
                             std::to_string(ippe_rms[m][0]) + " and " +
                             std::to_string(ippe_rms[m][1]) + " px) and there is no prior");
      }
      // Refine from each IPPE solution and from the prior itself on this
      // marker alone; keep the local minimum nearest the prediction.
      const Rigid3d starts[3] = {ippe[m][0], ippe[m][1], *prior};
      double best_distance = std::numeric_limits<double>::infinity();
      MultiMarkerPnpResult chosen;
      for (const Rigid3d& start : starts) {
        MultiMarkerPnpResult candidate;
        if (!RefineMultiMarkerPose(options, camera, inliers, start, &candidate).ok()) continue;
        if (!(candidate.rms_px < thr)) continue;
        const double d = PriorDistance(candidate.T_beam_camera, *prior);
        if (d < best_distance) {
          best_distance = d;
          chosen = candidate;
        }
      }
      if (!std::isfinite(best_distance) || !WithinPrior(options, chosen.T_beam_camera, *prior)) {
        FillOutliers(corr, rms, thr, result);
        return Status::Error("marker " + std::to_string(corr[m].marker_id) +
                             " alone is ambiguous and no solution is near the prior");
      }
      refined = chosen;
      refined.used_prior = true;
    } else if (PriorDistance(refined.T_beam_camera, ippe[m][0]) >
               1e-3 + PriorDistance(refined.T_beam_camera, ippe[m][1])) {
      // The refinement settled on the worse solution: restart from the better.
      KERF_RETURN_IF_ERROR(RefineMultiMarkerPose(options, camera, inliers, ippe[m][0], &refined));
    }
    ScoreHypothesis(options, camera, corr, refined.T_beam_camera, &rms);
  }
  if (static_cast<int>(refined.inlier_marker_ids.size()) < options.min_inlier_markers) {
    FillOutliers(corr, rms, thr, result);
    return Status::Error("only " + std::to_string(refined.inlier_marker_ids.size()) +
                         " inlier markers, need " + std::to_string(options.min_inlier_markers));
  }
  refined.num_hypotheses = static_cast<int>(hypotheses.size());
  *result = refined;
  FillOutliers(corr, rms, thr, result);
  return Status::Ok();
}

std::vector<MarkerCorrespondence> MatchDetectionsToMap(
    const BeamMap& map, const std::vector<MarkerDetection>& detections,
    std::vector<int>* duplicate_ids) {
  std::vector<MarkerCorrespondence> out;
  for (const MarkerDetection& d : detections) {
    if (!d.family.empty() && !map.family.empty() && d.family != map.family) continue;
    const auto it = std::find_if(map.markers.begin(), map.markers.end(),
                                 [&](const MapMarker& m) { return m.id == d.id; });
    if (it == map.markers.end()) continue;
    const bool seen = std::any_of(
        out.begin(), out.end(), [&](const MarkerCorrespondence& c) { return c.marker_id == d.id; });
    if (seen) {
      if (duplicate_ids) duplicate_ids->push_back(d.id);
      continue;
    }
    MarkerCorrespondence c;
    c.marker_id = d.id;
    c.corners_beam = it->corners;
    c.corners_pixel = d.corners;
    out.push_back(c);
  }
  return out;
}

}  // namespace kerf
