// Reprojection error of one corner in double precision, without Ceres
// (corner_cost.h has the Ceres costs; this is what checks and reports use).
#pragma once

#include <Eigen/Core>

#include "server/core/camera.h"
#include "server/core/geometry.h"

namespace kerf::slam_internal {

// Reprojection error (pixels) of one corner; false: behind the camera.
inline bool CornerError(const Camera& camera, const Rigid3d& T_camera_beam,
                        const Eigen::Vector3d& corner_beam, const Eigen::Vector2d& observed,
                        double* error) {
  const Eigen::Vector3d p = T_camera_beam * corner_beam;
  double px[2];
  if (!ProjectWithModel(camera.model, camera.params.data(), p.data(), px)) return false;
  *error = (Eigen::Vector2d(px[0], px[1]) - observed).norm();
  return true;
}

}  // namespace kerf::slam_internal
