// Pose quality from the final solve: the Gauss–Newton normal equations of a
// camera pose over corner reprojections, and the 6x6 covariance they imply.
//
// Covariance convention (what every Kerf pose carries, ROS
// geometry_msgs/PoseWithCovariance-compatible):
//   order  (tx, ty, tz, rx, ry, rz)
//   frame  the beam frame. (tx, ty, tz) is the error of the camera centre
//          t_beam_camera in metres; (rx, ry, rz) is a small rotation vector in
//          radians, in the beam frame, applied on the left of the estimate:
//          R_beam_camera_true = Exp(r) * R_beam_camera_est.
//   value  sigma² (Jᵀ W J)⁻¹ with the Huber weights W of the final iteration,
//          sigma the corner noise in pixels (estimated from the residuals,
//          never below `min_pixel_sigma`).
//
// Internally the solver perturbs T_camera_beam on the left in the camera frame,
// δ = (ω_c, v_c): T_camera_beam ← Exp(δ) T_camera_beam; `CameraNormalEquations`
// is in that parameterisation and `BeamCovarianceFromCameraInformation` maps it
// to the convention above.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "server/core/camera.h"
#include "server/core/geometry.h"
#include "server/core/status.h"

namespace kerf {

using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

// Jᵀ W J, Jᵀ W r and the robust cost over a set of point/pixel pairs, in the
// camera-frame left perturbation δ = (ω_c, v_c) of T_camera_beam.
struct CameraNormalEquations {
  Matrix6d information = Matrix6d::Zero();  // Jᵀ W J (pixels⁻² per unit δ²)
  Vector6d gradient = Vector6d::Zero();     // Jᵀ W r
  double robust_cost = 0.0;                 // Σ ρ(r²) (Huber), pixels²
  double squared_error = 0.0;               // Σ |r|², pixels², unweighted
  int num_points = 0;                       // pairs that projected
  int num_failed = 0;                       // pairs behind the camera / not projectable
};

// Builds the normal equations of the reprojection of `points_beam` through
// `T_camera_beam` against `pixels`. `huber_delta_px` <= 0 means plain least
// squares. Pairs that do not project are counted in `num_failed` and skipped.
CameraNormalEquations BuildCameraNormalEquations(const Camera& camera, const Rigid3d& T_camera_beam,
                                                 const std::vector<Eigen::Vector3d>& points_beam,
                                                 const std::vector<Eigen::Vector2d>& pixels,
                                                 double huber_delta_px);

// Maps a camera-frame information matrix (Jᵀ W J of δ) and a pixel variance to
// the covariance in the convention at the top of this file. Returns false when
// the information matrix is singular (fewer than 3 non-degenerate points).
bool BeamCovarianceFromCameraInformation(const Matrix6d& information_camera, double pixel_sigma2,
                                         const Rigid3d& T_beam_camera, Matrix6d* covariance_beam);

struct PoseCovarianceOptions {
  // Floor of the corner noise (pixels): a perfect fit on few corners must not
  // report a near-zero covariance.
  double min_pixel_sigma = 0.15;
  // Huber threshold (pixels) used to weight the corners, as in the solve.
  double huber_delta_px = 1.0;
};

// Covariance of T_beam_camera from its corner correspondences (convention
// above). `pixel_sigma` (optional) receives the noise used.
Status ComputePoseCovariance(const PoseCovarianceOptions& options, const Camera& camera,
                             const Rigid3d& T_beam_camera,
                             const std::vector<Eigen::Vector3d>& points_beam,
                             const std::vector<Eigen::Vector2d>& pixels, Matrix6d* covariance_beam,
                             double* pixel_sigma = nullptr);

// Standard deviations of position (m, norm of the 3 position sigmas) and
// rotation (rad, norm of the 3 rotation sigmas) of a covariance in the
// convention above; handy for quality gates and reports.
double PositionSigma(const Matrix6d& covariance_beam);
double RotationSigma(const Matrix6d& covariance_beam);

}  // namespace kerf
