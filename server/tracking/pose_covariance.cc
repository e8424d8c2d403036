#include "server/tracking/pose_covariance.h"

#include <ceres/jet.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <string>

namespace kerf {
namespace {

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

// Pixel of a camera-frame point and its 2x3 Jacobian, by forward-mode
// autodiff through the same templated projection Ceres cost functors use.
bool ProjectWithJacobian(const Camera& camera, const Eigen::Vector3d& p_camera,
                         Eigen::Vector2d* pixel, Eigen::Matrix<double, 2, 3>* d_pixel_d_point) {
  using Jet = ceres::Jet<double, 3>;
  Jet p[3];
  for (int i = 0; i < 3; ++i) p[i] = Jet(p_camera[i], i);
  Jet params[12];
  const int n = static_cast<int>(std::min<size_t>(camera.params.size(), 12));
  for (int i = 0; i < 12; ++i) params[i] = Jet(i < n ? camera.params[i] : 0.0);
  Jet px[2];
  if (!ProjectWithModel(camera.model, params, p, px)) return false;
  for (int r = 0; r < 2; ++r) {
    (*pixel)[r] = px[r].a;
    d_pixel_d_point->row(r) = px[r].v.transpose();
  }
  return std::isfinite(px[0].a) && std::isfinite(px[1].a);
}

}  // namespace

CameraNormalEquations BuildCameraNormalEquations(const Camera& camera, const Rigid3d& T_camera_beam,
                                                 const std::vector<Eigen::Vector3d>& points_beam,
                                                 const std::vector<Eigen::Vector2d>& pixels,
                                                 double huber_delta_px) {
  CameraNormalEquations eq;
  const size_t n = std::min(points_beam.size(), pixels.size());
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d p_camera = T_camera_beam * points_beam[i];
    Eigen::Vector2d pixel;
    Eigen::Matrix<double, 2, 3> d_pixel_d_point;
    if (p_camera.z() <= 1e-6 || !ProjectWithJacobian(camera, p_camera, &pixel, &d_pixel_d_point)) {
      ++eq.num_failed;
      continue;
    }
    const Eigen::Vector2d r = pixel - pixels[i];
    const double e2 = r.squaredNorm();
    double weight = 1.0;
    double rho = e2;
    if (huber_delta_px > 0.0) {
      const double e = std::sqrt(e2);
      if (e > huber_delta_px) {
        weight = huber_delta_px / e;
        rho = 2.0 * huber_delta_px * e - huber_delta_px * huber_delta_px;
      }
    }
    // d p_camera / d δ for Exp(δ) T_camera_beam: [-[p]x | I].
    Eigen::Matrix<double, 3, 6> d_point_d_delta;
    d_point_d_delta.leftCols<3>() = -Skew(p_camera);
    d_point_d_delta.rightCols<3>().setIdentity();
    const Eigen::Matrix<double, 2, 6> J = d_pixel_d_point * d_point_d_delta;
    eq.information.noalias() += weight * J.transpose() * J;
    eq.gradient.noalias() += weight * J.transpose() * r;
    eq.robust_cost += rho;
    eq.squared_error += e2;
    ++eq.num_points;
  }
  return eq;
}

bool BeamCovarianceFromCameraInformation(const Matrix6d& information_camera, double pixel_sigma2,
                                         const Rigid3d& T_beam_camera, Matrix6d* covariance_beam) {
  Eigen::LDLT<Matrix6d> ldlt(information_camera);
  if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) return false;
  const Eigen::Matrix<double, 6, 1> d = ldlt.vectorD();
  if (d.minCoeff() <= 1e-12 * std::max(1.0, d.maxCoeff())) return false;
  const Matrix6d cov_camera = pixel_sigma2 * ldlt.solve(Matrix6d::Identity());
  // T_beam_camera ← T_beam_camera Exp(-δ): to first order the camera centre
  // moves by -R v_c and the rotation by Exp(-R ω_c) on the left.
  const Eigen::Matrix3d R = T_beam_camera.linear();
  Matrix6d A = Matrix6d::Zero();
  A.block<3, 3>(0, 3) = -R;  // position <- v_c
  A.block<3, 3>(3, 0) = -R;  // rotation <- ω_c
  Matrix6d cov = A * cov_camera * A.transpose();
  *covariance_beam = 0.5 * (cov + cov.transpose());
  return covariance_beam->allFinite();
}

Status ComputePoseCovariance(const PoseCovarianceOptions& options, const Camera& camera,
                             const Rigid3d& T_beam_camera,
                             const std::vector<Eigen::Vector3d>& points_beam,
                             const std::vector<Eigen::Vector2d>& pixels, Matrix6d* covariance_beam,
                             double* pixel_sigma) {
  if (points_beam.size() != pixels.size()) {
    return Status::Error("pose covariance: " + std::to_string(points_beam.size()) + " points but " +
                         std::to_string(pixels.size()) + " pixels");
  }
  const CameraNormalEquations eq = BuildCameraNormalEquations(
      camera, T_beam_camera.inverse(), points_beam, pixels, options.huber_delta_px);
  if (eq.num_points < 3) {
    return Status::Error("pose covariance: only " + std::to_string(eq.num_points) +
                         " corners project into the camera (need 3)");
  }
  const int dof = 2 * eq.num_points - 6;
  double sigma2 = dof > 0 ? eq.squared_error / dof : 0.0;
  sigma2 = std::max(sigma2, options.min_pixel_sigma * options.min_pixel_sigma);
  if (!BeamCovarianceFromCameraInformation(eq.information, sigma2, T_beam_camera,
                                           covariance_beam)) {
    return Status::Error("pose covariance: the corners do not constrain all 6 degrees of freedom");
  }
  if (pixel_sigma) *pixel_sigma = std::sqrt(sigma2);
  return Status::Ok();
}

double PositionSigma(const Matrix6d& covariance_beam) {
  return std::sqrt(std::max(0.0, covariance_beam.block<3, 3>(0, 0).trace()));
}

double RotationSigma(const Matrix6d& covariance_beam) {
  return std::sqrt(std::max(0.0, covariance_beam.block<3, 3>(3, 3).trace()));
}

}  // namespace kerf
