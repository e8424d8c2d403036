#include "server/core/camera_check.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace kerf {
namespace {

constexpr double kMaxFocalPx = 1e6;
constexpr double kMinFocalPx = 1.0;
constexpr double kMaxAspect = 5.0;
constexpr double kMaxCoefficient = 1e4;
constexpr double kMaxRadialScale = 10.0;
constexpr int kRings = 16;
constexpr int kAngles = 64;

std::string Num(double v) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.6g", v);
  return buffer;
}

// The ray of a pixel and the radial scale the distortion applies there
// (distorted / undistorted radius in the model's own radial measure).
bool RayAndScale(const Camera& camera, const Eigen::Vector2d& pixel, double* scale) {
  Eigen::Vector3d ray;
  if (!camera.Unproject(pixel, &ray)) return false;
  const double xd = (pixel.x() - camera.cx()) / camera.fx();
  const double yd = (pixel.y() - camera.cy()) / camera.fy();
  const double rd = std::hypot(xd, yd);
  const double r_xy = std::hypot(ray.x(), ray.y());
  if (rd < 1e-9 || r_xy < 1e-12) {
    *scale = 1.0;
    return true;
  }
  // Pinhole: r = tan(angle); fisheye: theta.
  const double r =
      camera.model == CameraModelType::kFisheye ? std::atan2(r_xy, ray.z()) : r_xy / ray.z();
  *scale = rd / r;
  return std::isfinite(*scale);
}

}  // namespace

Status CheckCameraPlausible(const Camera& camera, const CameraFieldNames& names,
                            CameraCoverage* coverage) {
  std::string error;
  if (!camera.IsValid(&error)) return Status::Error(error);
  if (camera.width > kMaxImageSide) {
    return Status::Error(names.width + " " + std::to_string(camera.width) + " is above " +
                         std::to_string(kMaxImageSide) + " pixels");
  }
  if (camera.height > kMaxImageSide) {
    return Status::Error(names.height + " " + std::to_string(camera.height) + " is above " +
                         std::to_string(kMaxImageSide) + " pixels");
  }
  for (const auto& [name, f] : {std::pair{names.fx, camera.fx()}, {names.fy, camera.fy()}}) {
    if (!(f >= kMinFocalPx && f <= kMaxFocalPx)) {
      return Status::Error(name + " (focal length) must be in [1, 1e6] pixels, got " + Num(f));
    }
  }
  const double aspect = camera.fy() / camera.fx();
  if (!(aspect >= 1.0 / kMaxAspect && aspect <= kMaxAspect)) {
    return Status::Error(names.fy + " / " + names.fx + " (pixel aspect) is " + Num(aspect) +
                         ": no camera has pixels that unequal (allowed 0.2 to 5)");
  }
  if (!(camera.cx() >= -0.5 && camera.cx() <= camera.width - 0.5)) {
    return Status::Error(names.cx + " (principal point x) " + Num(camera.cx()) +
                         " is outside the image [-0.5, " + Num(camera.width - 0.5) + "]");
  }
  if (!(camera.cy() >= -0.5 && camera.cy() <= camera.height - 0.5)) {
    return Status::Error(names.cy + " (principal point y) " + Num(camera.cy()) +
                         " is outside the image [-0.5, " + Num(camera.height - 0.5) + "]");
  }
  for (int i = 0; i < camera.num_distortion; ++i) {
    const double k = camera.params[4 + i];
    if (!(std::abs(k) <= kMaxCoefficient)) {
      return Status::Error(names.distortion + "[" + std::to_string(i) + "] = " + Num(k) +
                           " is out of range (|coefficient| <= 1e4)");
    }
  }

  // One-to-one over the inscribed disc, with a sane radial scale.
  const Eigen::Vector2d c(camera.cx(), camera.cy());
  const double inscribed =
      std::max(0.0, std::min({camera.cx() + 0.5, camera.width - 0.5 - camera.cx(),
                              camera.cy() + 0.5, camera.height - 0.5 - camera.cy()}));
  for (int ring = 1; ring <= kRings; ++ring) {
    const double rho = inscribed * ring / kRings;
    for (int a = 0; a < kAngles; ++a) {
      const double phi = 2.0 * M_PI * a / kAngles;
      const Eigen::Vector2d pixel = c + rho * Eigen::Vector2d(std::cos(phi), std::sin(phi));
      double scale = 1.0;
      if (!RayAndScale(camera, pixel, &scale)) {
        return Status::Error(names.distortion + ": the lens model has no ray (it folds back) " +
                             Num(rho) + " px from the principal point, inside the image (the " +
                             "nearest image edge is " + Num(inscribed) +
                             " px away): pixels there would belong to two directions");
      }
      if (!(scale >= 1.0 / kMaxRadialScale && scale <= kMaxRadialScale)) {
        return Status::Error(names.distortion + ": the lens model scales radii by " + Num(scale) +
                             " at " + Num(rho) +
                             " px from the principal point (allowed 0.1 to 10): not a lens");
      }
    }
  }
  if (coverage != nullptr) {
    constexpr int kGridX = 64, kGridY = 36;
    int without = 0;
    for (int j = 0; j < kGridY; ++j) {
      for (int i = 0; i < kGridX; ++i) {
        const Eigen::Vector2d pixel((i + 0.5) * camera.width / kGridX - 0.5,
                                    (j + 0.5) * camera.height / kGridY - 0.5);
        Eigen::Vector3d ray;
        if (!camera.Unproject(pixel, &ray)) ++without;
      }
    }
    coverage->fraction_without_ray = static_cast<double>(without) / (kGridX * kGridY);
    coverage->inscribed_radius_px = inscribed;
  }
  return Status::Ok();
}

}  // namespace kerf
