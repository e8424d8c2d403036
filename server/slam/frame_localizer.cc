#include "server/slam/frame_localizer.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "server/slam/corner_cost.h"
#include "server/slam/marker_pose_ambiguity.h"

namespace kerf {
namespace {

struct Visible {
  const MarkerObservation* obs;
  Rigid3d T_beam_marker;
};

// Truncated cost of a camera pose over all visible markers, and inlier count.
double PoseCost(const Camera& camera, double tag_size, double threshold,
                const std::vector<Visible>& visible, const Rigid3d& T_beam_camera, int* inliers) {
  const Rigid3d T_camera_beam = T_beam_camera.inverse();
  double cost = 0.0;
  *inliers = 0;
  for (const Visible& v : visible) {
    const double rms =
        MarkerReprojectionRms(camera, tag_size, T_camera_beam * v.T_beam_marker, v.obs->corners);
    const double e = std::min(rms, threshold);
    if (rms < threshold) ++*inliers;
    cost += e * e;
  }
  return cost;
}

}  // namespace

Status LocalizeFrame(const FrameLocalizerOptions& options, const Camera& camera, double tag_size,
                     const std::unordered_map<int, Rigid3d>& markers,
                     const std::vector<MarkerObservation>& observations, const Rigid3d* prior,
                     FrameLocalization* result) {
  std::vector<Visible> visible;
  for (const MarkerObservation& obs : observations) {
    auto it = markers.find(obs.marker_id);
    if (it != markers.end()) visible.push_back({&obs, it->second});
  }
  if (visible.empty()) return Status::Error("no mapped marker visible");

  struct Candidate {
    Rigid3d T_beam_camera;
    double cost;
    int inliers;
  };
  std::vector<Candidate> candidates;
  double best_single_ratio = 0.0;
  auto add = [&](const Rigid3d& T) {
    Candidate c{T, 0.0, 0};
    c.cost = PoseCost(camera, tag_size, options.inlier_threshold_px, visible, T, &c.inliers);
    candidates.push_back(c);
  };
  for (const Visible& v : visible) {
    MarkerPoseHypotheses h;
    if (!EstimateMarkerPoseHypotheses(camera, tag_size, v.obs->corners, &h).ok()) continue;
    best_single_ratio =
        std::max(best_single_ratio, h.AmbiguityRatio(options.ambiguity_noise_floor_px));
    for (int k = 0; k < h.num_solutions; ++k) add(v.T_beam_marker * h.T_camera_marker[k].inverse());
  }
  if (prior) add(*prior);
  if (candidates.empty()) return Status::Error("no marker pose hypothesis could be computed");

  // Best = most inliers, then lowest cost; ties broken by the prior.
  std::sort(candidates.begin(), candidates.end(), [](const Candidate& a, const Candidate& b) {
    return a.inliers != b.inliers ? a.inliers > b.inliers : a.cost < b.cost;
  });
  Candidate best = candidates.front();
  if (best.inliers == 0) return Status::Error("no pose hypothesis explains any marker");
  bool prior_decided = false;
  if (prior) {
    double best_distance = std::numeric_limits<double>::infinity();
    for (const Candidate& c : candidates) {
      if (c.inliers != best.inliers || c.cost > options.tie_factor * best.cost + 1e-9) continue;
      const double dt = (c.T_beam_camera.translation() - prior->translation()).norm();
      const double dr = RotationAngleBetween(c.T_beam_camera.linear(), prior->linear());
      if (dt > options.prior_max_translation || dr > options.prior_max_rotation_deg * kDegToRad) {
        continue;
      }
      const double d = dt + 0.1 * dr;  // 0.1 m per radian
      if (d < best_distance) {
        best_distance = d;
        best = c;
        prior_decided = true;
      }
    }
  }
  // One marker only: both hypotheses explain it; needs a clear ratio or the prior.
  if (visible.size() == 1 && !prior_decided &&
      best_single_ratio < options.single_marker_min_ratio) {
    return Status::Error("single ambiguous marker and no usable motion prior");
  }

  // Refine on the inlier markers.
  std::vector<const Visible*> inliers;
  {
    const Rigid3d T_camera_beam = best.T_beam_camera.inverse();
    for (const Visible& v : visible) {
      if (MarkerReprojectionRms(camera, tag_size, T_camera_beam * v.T_beam_marker, v.obs->corners) <
          options.inlier_threshold_px) {
        inliers.push_back(&v);
      }
    }
  }
  std::array<double, 7> pose = slam_internal::ToPoseBlock(best.T_beam_camera.inverse());
  std::vector<double> params = camera.params;
  std::vector<std::array<double, 7>> marker_blocks;
  marker_blocks.reserve(inliers.size());
  ceres::Problem::Options problem_options;
  problem_options.manifold_ownership = ceres::TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  ceres::LossFunction* loss = new ceres::HuberLoss(1.0);
  for (const Visible* v : inliers) {
    marker_blocks.push_back(slam_internal::ToPoseBlock(v->T_beam_marker));
  }
  for (size_t i = 0; i < inliers.size(); ++i) {
    for (int c = 0; c < 4; ++c) {
      slam_internal::AddCornerResidual(
          &problem, camera, params.data(), pose.data(), marker_blocks[i].data(),
          slam_internal::CornerInMarker(c, tag_size), inliers[i]->obs->corners[c], loss);
    }
    problem.SetParameterBlockConstant(marker_blocks[i].data());
  }
  problem.SetParameterBlockConstant(params.data());
  problem.SetManifold(pose.data(), new slam_internal::PoseManifold);
  ceres::Solver::Options solver_options;
  solver_options.linear_solver_type = ceres::DENSE_QR;
  solver_options.max_num_iterations = options.max_iterations;
  solver_options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(solver_options, &problem, &summary);
  if (!summary.IsSolutionUsable()) {
    return Status::Error("pose refinement failed: " + summary.message);
  }

  FrameLocalization out;
  const Rigid3d T_camera_beam = slam_internal::FromPoseBlock(pose.data());
  out.T_beam_camera = T_camera_beam.inverse();
  double sum = 0.0;
  int n = 0;
  for (const Visible& v : visible) {
    const double rms =
        MarkerReprojectionRms(camera, tag_size, T_camera_beam * v.T_beam_marker, v.obs->corners);
    if (rms < options.inlier_threshold_px) {
      out.inlier_ids.push_back(v.obs->marker_id);
      sum += rms * rms;
      ++n;
    } else {
      out.outlier_ids.push_back(v.obs->marker_id);
    }
  }
  if (n == 0) return Status::Error("refined pose explains no marker");
  out.rms_px = std::sqrt(sum / n);
  *result = out;
  return Status::Ok();
}

}  // namespace kerf
