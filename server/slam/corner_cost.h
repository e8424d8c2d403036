// INTERNAL to kerf_slam (includes Ceres, which the library links privately):
// include only from server/slam/*.cc.
//
// The corner reprojection residual shared by bundle adjustment and frame
// localization. Poses are 7-vectors [qx qy qz qw tx ty tz] (Eigen's
// quaternion storage order, which is also the wire order) on the manifold
// EigenQuaternion x R^3:
//   p_camera = T_camera_beam * (T_beam_marker * corner_marker)
//   residual = Project(camera, p_camera) - observed_pixel
#pragma once

#include <ceres/ceres.h>
#include <ceres/product_manifold.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <vector>

#include "server/core/camera.h"
#include "server/core/geometry.h"
#include "server/slam/residuals/corner_error.h"

namespace kerf::slam_internal {

using PoseManifold =
    ceres::ProductManifold<ceres::EigenQuaternionManifold, ceres::EuclideanManifold<3>>;

// Pose block <-> Rigid3d.
inline std::array<double, 7> ToPoseBlock(const Rigid3d& T) {
  const Eigen::Quaterniond q(T.linear());
  return {
      q.x(), q.y(), q.z(), q.w(), T.translation().x(), T.translation().y(), T.translation().z()};
}
inline Rigid3d FromPoseBlock(const double* b) {
  Eigen::Quaterniond q(b[3], b[0], b[1], b[2]);
  q.normalize();
  Rigid3d T = Rigid3d::Identity();
  T.linear() = q.toRotationMatrix();
  T.translation() = Eigen::Vector3d(b[4], b[5], b[6]);
  return T;
}

// Corner `corner_index` of a marker of side `tag_size` in the marker frame.
inline Eigen::Vector3d CornerInMarker(int corner_index, double tag_size) {
  const double h = tag_size / 2;
  static constexpr double kSigns[4][2] = {{-1, 1}, {1, 1}, {1, -1}, {-1, -1}};
  return Eigen::Vector3d(kSigns[corner_index][0] * h, kSigns[corner_index][1] * h, 0.0);
}

template <int kNumParams>
struct CornerCost {
  CornerCost(CameraModelType model, const Eigen::Vector3d& corner_marker,
             const Eigen::Vector2d& observed, double weight)
      : model(model), corner_marker(corner_marker), observed(observed), weight(weight) {}

  template <typename T>
  bool operator()(const T* params, const T* camera_from_beam, const T* beam_from_marker,
                  T* residual) const {
    const Eigen::Map<const Eigen::Quaternion<T>> q_cb(camera_from_beam);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> t_cb(camera_from_beam + 4);
    const Eigen::Map<const Eigen::Quaternion<T>> q_bm(beam_from_marker);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> t_bm(beam_from_marker + 4);
    const Eigen::Matrix<T, 3, 1> p_beam = q_bm * corner_marker.cast<T>() + t_bm;
    const Eigen::Matrix<T, 3, 1> p_camera = q_cb * p_beam + t_cb;
    T pixel[2];
    if (!ProjectWithModel(model, params, p_camera.data(), pixel)) return false;
    residual[0] = T(weight) * (pixel[0] - T(observed.x()));
    residual[1] = T(weight) * (pixel[1] - T(observed.y()));
    return true;
  }

  static ceres::CostFunction* Create(CameraModelType model, const Eigen::Vector3d& corner_marker,
                                     const Eigen::Vector2d& observed, double weight = 1.0) {
    return new ceres::AutoDiffCostFunction<CornerCost, 2, kNumParams, 7, 7>(
        new CornerCost(model, corner_marker, observed, weight));
  }

  CameraModelType model;
  Eigen::Vector3d corner_marker;
  Eigen::Vector2d observed;
  double weight;
};

// Adds one corner residual for either camera model (12 or 8 parameters).
inline ceres::ResidualBlockId AddCornerResidual(ceres::Problem* problem, const Camera& camera,
                                                double* params, double* camera_from_beam,
                                                double* beam_from_marker,
                                                const Eigen::Vector3d& corner_marker,
                                                const Eigen::Vector2d& observed,
                                                ceres::LossFunction* loss, double weight = 1.0) {
  ceres::CostFunction* cost =
      camera.model == CameraModelType::kFisheye
          ? CornerCost<8>::Create(camera.model, corner_marker, observed, weight)
          : CornerCost<12>::Create(camera.model, corner_marker, observed, weight);
  return problem->AddResidualBlock(cost, loss, params, camera_from_beam, beam_from_marker);
}

// Keypoint residual: a landmark (beam frame, 3 parameters) seen by a
// keyframe, divided by the keypoint's scale (1.2^octave):
//   residual = (Project(camera, T_camera_beam * point) - observed) / sigma
template <int kNumParams>
struct PointCost {
  PointCost(CameraModelType model, const Eigen::Vector2d& observed, double sigma)
      : model(model), observed(observed), inv_sigma(1.0 / sigma) {}

  template <typename T>
  bool operator()(const T* params, const T* camera_from_beam, const T* point, T* residual) const {
    const Eigen::Map<const Eigen::Quaternion<T>> q_cb(camera_from_beam);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> t_cb(camera_from_beam + 4);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> p_beam(point);
    const Eigen::Matrix<T, 3, 1> p_camera = q_cb * p_beam + t_cb;
    T pixel[2];
    if (!ProjectWithModel(model, params, p_camera.data(), pixel)) return false;
    residual[0] = T(inv_sigma) * (pixel[0] - T(observed.x()));
    residual[1] = T(inv_sigma) * (pixel[1] - T(observed.y()));
    return true;
  }

  CameraModelType model;
  Eigen::Vector2d observed;
  double inv_sigma;
};

// The same with the intrinsics copied in (not a parameter block): the Jets
// carry 10 instead of 22 derivatives, which halves the cost of the many
// keypoint residuals when the intrinsics are held fixed.
struct PointCostFixedIntrinsics {
  PointCostFixedIntrinsics(CameraModelType model, const std::vector<double>& params,
                           const Eigen::Vector2d& observed, double sigma)
      : model(model), params(params), observed(observed), inv_sigma(1.0 / sigma) {}

  template <typename T>
  bool operator()(const T* camera_from_beam, const T* point, T* residual) const {
    T p[12];
    for (size_t i = 0; i < params.size() && i < 12; ++i) p[i] = T(params[i]);
    const Eigen::Map<const Eigen::Quaternion<T>> q_cb(camera_from_beam);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> t_cb(camera_from_beam + 4);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> p_beam(point);
    const Eigen::Matrix<T, 3, 1> p_camera = q_cb * p_beam + t_cb;
    T pixel[2];
    if (!ProjectWithModel(model, p, p_camera.data(), pixel)) return false;
    residual[0] = T(inv_sigma) * (pixel[0] - T(observed.x()));
    residual[1] = T(inv_sigma) * (pixel[1] - T(observed.y()));
    return true;
  }

  CameraModelType model;
  std::vector<double> params;
  Eigen::Vector2d observed;
  double inv_sigma;
};

inline ceres::ResidualBlockId AddPointResidual(ceres::Problem* problem, const Camera& camera,
                                               double* params, double* camera_from_beam,
                                               double* point, const Eigen::Vector2d& observed,
                                               double sigma, ceres::LossFunction* loss,
                                               bool intrinsics_fixed = false) {
  if (intrinsics_fixed) {
    const int n = camera.model == CameraModelType::kFisheye ? 8 : 12;
    return problem->AddResidualBlock(
        new ceres::AutoDiffCostFunction<PointCostFixedIntrinsics, 2, 7, 3>(
            new PointCostFixedIntrinsics(camera.model, std::vector<double>(params, params + n),
                                         observed, sigma)),
        loss, camera_from_beam, point);
  }
  ceres::CostFunction* cost = camera.model == CameraModelType::kFisheye
                                  ? static_cast<ceres::CostFunction*>(
                                        new ceres::AutoDiffCostFunction<PointCost<8>, 2, 8, 7, 3>(
                                            new PointCost<8>(camera.model, observed, sigma)))
                                  : new ceres::AutoDiffCostFunction<PointCost<12>, 2, 12, 7, 3>(
                                        new PointCost<12>(camera.model, observed, sigma));
  return problem->AddResidualBlock(cost, loss, params, camera_from_beam, point);
}

}  // namespace kerf::slam_internal
