#include "server/core/camera.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace kerf {
namespace {

constexpr int kPinholeParams = 12;
constexpr int kFisheyeParams = 8;
// Undistortion stops when the distorted point is reproduced to this, in
// normalised units (1e-12 is ~1e-9 px at f = 1000).
constexpr double kUndistortTolerance = 1e-12;
// A solution is accepted when it reproduces the pixel to this (normalised).
constexpr double kUndistortAccept = 1e-9;
constexpr int kMaxIterations = 100;

// ---- Pinhole rad-tan ----

struct RadTanEval {
  double xd, yd;
  double j00, j01, j10, j11;  // d(xd, yd) / d(x, y)
};

// Radial factor (num/den) and its derivative with respect to r^2; false when
// the rational denominator vanishes.
bool RadialFactor(const double* k, double r2, double* radial, double* d_radial_d_r2) {
  const double r4 = r2 * r2;
  const double r6 = r4 * r2;
  const double num = 1.0 + k[0] * r2 + k[1] * r4 + k[4] * r6;
  const double den = 1.0 + k[5] * r2 + k[6] * r4 + k[7] * r6;
  if (!(std::abs(den) > 1e-12)) return false;
  const double dnum = k[0] + 2.0 * k[1] * r2 + 3.0 * k[4] * r4;
  const double dden = k[5] + 2.0 * k[6] * r2 + 3.0 * k[7] * r4;
  *radial = num / den;
  *d_radial_d_r2 = (dnum * den - num * dden) / (den * den);
  return true;
}

bool DistortRadTanWithJacobian(const double* k, double x, double y, RadTanEval* e) {
  const double r2 = x * x + y * y;
  double radial, dr;
  if (!RadialFactor(k, r2, &radial, &dr)) return false;
  const double p1 = k[2], p2 = k[3];
  e->xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
  e->yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
  e->j00 = radial + 2.0 * x * x * dr + 2.0 * p1 * y + 6.0 * p2 * x;
  e->j01 = 2.0 * x * y * dr + 2.0 * p1 * x + 2.0 * p2 * y;
  e->j10 = 2.0 * x * y * dr + 2.0 * p1 * x + 2.0 * p2 * y;
  e->j11 = radial + 2.0 * y * y * dr + 6.0 * p1 * y + 2.0 * p2 * x;
  return std::isfinite(e->xd) && std::isfinite(e->yd);
}

// d(r * radial(r)) / dr > 0 on (0, r_max]: the radial mapping is still
// one-to-one there. Beyond the first fold (strong barrel lenses such as
// TSLAM's RunCam file fold near r = 1.8) a distorted point has a second,
// spurious preimage; Undistort must never return that one.
bool RadialMonotonicUpTo(const double* k, double r_max) {
  const double s_max = r_max * r_max;
  if (k[5] == 0.0 && k[6] == 0.0 && k[7] == 0.0) {
    // Polynomial model: d(r * radial)/dr = g(s) = 1 + 3 k1 s + 5 k2 s^2 +
    // 7 k3 s^3 with s = r^2, a cubic. Its minimum over [0, s_max] is at an end
    // or at a root of g'(s) = 3 k1 + 10 k2 s + 21 k3 s^2: check those exactly.
    const double a = k[0], b = k[1], c = k[4];
    auto g = [&](double x) { return 1.0 + x * (3.0 * a + x * (5.0 * b + x * 7.0 * c)); };
    if (!(g(s_max) > 0.0)) return false;
    double roots[2];
    int n = 0;
    if (c != 0.0) {
      const double disc = 100.0 * b * b - 252.0 * a * c;
      if (disc >= 0.0) {
        const double q = std::sqrt(disc);
        roots[n++] = (-10.0 * b + q) / (42.0 * c);
        roots[n++] = (-10.0 * b - q) / (42.0 * c);
      }
    } else if (b != 0.0) {
      roots[n++] = -3.0 * a / (10.0 * b);
    }
    for (int i = 0; i < n; ++i) {
      if (roots[i] > 0.0 && roots[i] < s_max && !(g(roots[i]) > 0.0)) return false;
    }
    return true;
  }
  // Rational model: sample the derivative.
  constexpr int kSamples = 48;
  for (int i = 1; i <= kSamples; ++i) {
    const double r = r_max * i / kSamples;
    const double r2 = r * r;
    double radial, dr;
    if (!RadialFactor(k, r2, &radial, &dr)) return false;
    if (!(radial + 2.0 * r2 * dr > 0.0)) return false;
  }
  return true;
}

bool UndistortRadTan(const double* k, double xd, double yd, double* x_out, double* y_out) {
  // Damped Newton on distort(x) = xd, started from the distorted point: the
  // full 2x2 Jacobian (tangential terms included) converges quadratically
  // where OpenCV's fixed-point iteration needs many steps or diverges.
  double x = xd, y = yd;
  RadTanEval e;
  if (!DistortRadTanWithJacobian(k, x, y, &e)) return false;
  double fx = e.xd - xd, fy = e.yd - yd;
  double err = std::hypot(fx, fy);
  for (int it = 0; it < kMaxIterations && err > kUndistortTolerance; ++it) {
    const double det = e.j00 * e.j11 - e.j01 * e.j10;
    if (!(std::abs(det) > 1e-300)) return false;
    const double dx = (e.j11 * fx - e.j01 * fy) / det;
    const double dy = (-e.j10 * fx + e.j00 * fy) / det;
    double step = 1.0;
    bool improved = false;
    for (int halving = 0; halving < 30; ++halving, step *= 0.5) {
      const double xn = x - step * dx, yn = y - step * dy;
      RadTanEval en;
      if (!DistortRadTanWithJacobian(k, xn, yn, &en)) continue;
      const double fxn = en.xd - xd, fyn = en.yd - yd;
      const double errn = std::hypot(fxn, fyn);
      if (errn < err) {
        x = xn, y = yn, e = en, fx = fxn, fy = fyn, err = errn;
        improved = true;
        break;
      }
    }
    if (!improved) break;
  }
  if (!(err < kUndistortAccept)) return false;
  // On the one-to-one branch: Jacobian orientation-preserving at the
  // solution and no radial fold between the centre and it.
  if (!(e.j00 * e.j11 - e.j01 * e.j10 > 0.0)) return false;
  if (!RadialMonotonicUpTo(k, std::hypot(x, y))) return false;
  *x_out = x;
  *y_out = y;
  return true;
}

// ---- Fisheye (Kannala–Brandt as cv::fisheye) ----

double ThetaD(const double* k, double theta, double* d_theta_d_d_theta) {
  const double t2 = theta * theta;
  const double t4 = t2 * t2;
  const double t6 = t4 * t2;
  const double t8 = t4 * t4;
  if (d_theta_d_d_theta) {
    *d_theta_d_d_theta =
        1.0 + 3.0 * k[0] * t2 + 5.0 * k[1] * t4 + 7.0 * k[2] * t6 + 9.0 * k[3] * t8;
  }
  return theta * (1.0 + k[0] * t2 + k[1] * t4 + k[2] * t6 + k[3] * t8);
}

bool ThetaDMonotonicUpTo(const double* k, double theta_max) {
  constexpr int kSamples = 48;
  for (int i = 1; i <= kSamples; ++i) {
    double d;
    ThetaD(k, theta_max * i / kSamples, &d);
    if (!(d > 0.0)) return false;
  }
  return true;
}

// Solves theta_d(theta) = theta_d_target for theta in [0, pi) on the
// monotonic branch.
bool SolveTheta(const double* k, double theta_d_target, double* theta_out) {
  if (theta_d_target == 0.0) {
    *theta_out = 0.0;
    return true;
  }
  double theta = std::min(theta_d_target, std::numbers::pi * 0.5);
  double d;
  double f = ThetaD(k, theta, &d) - theta_d_target;
  double err = std::abs(f);
  for (int it = 0; it < kMaxIterations && err > kUndistortTolerance; ++it) {
    if (!(std::abs(d) > 1e-300)) return false;
    const double delta = f / d;
    double step = 1.0;
    bool improved = false;
    for (int halving = 0; halving < 30; ++halving, step *= 0.5) {
      const double tn = theta - step * delta;
      if (!(tn >= 0.0 && tn < std::numbers::pi)) continue;
      double dn;
      const double fn = ThetaD(k, tn, &dn) - theta_d_target;
      if (std::abs(fn) < err) {
        theta = tn, f = fn, d = dn, err = std::abs(fn);
        improved = true;
        break;
      }
    }
    if (!improved) break;
  }
  if (!(err < kUndistortAccept)) return false;
  if (!ThetaDMonotonicUpTo(k, theta)) return false;
  *theta_out = theta;
  return true;
}

bool ProjectFisheyeWithJacobian(const std::vector<double>& params, const Eigen::Vector3d& p,
                                Eigen::Vector2d* pixel, Eigen::Matrix<double, 2, 3>* J) {
  const double fx = params[0], fy = params[1], cx = params[2], cy = params[3];
  const double* k = params.data() + 4;
  const double X = p.x(), Y = p.y(), Z = p.z();
  const double r2 = X * X + Y * Y;
  if (r2 < 1e-24) {
    // On the axis: the same limit the templated function takes.
    if (!(Z > 0.0)) return false;
    (*pixel) << fx * X / Z + cx, fy * Y / Z + cy;
    if (J) {
      *J << fx / Z, 0.0, -fx * X / (Z * Z), 0.0, fy / Z, -fy * Y / (Z * Z);
    }
    return true;
  }
  const double r = std::sqrt(r2);
  const double theta = std::atan2(r, Z);
  double dtd;
  const double td = ThetaD(k, theta, &dtd);
  // Past the first turning point of theta_d the model folds back: pixels
  // there belong to smaller angles, so such points do not project.
  if (!(dtd > 0.0)) return false;
  const double s = td / r;
  (*pixel) << fx * X * s + cx, fy * Y * s + cy;
  if (J) {
    const double rho2 = r2 + Z * Z;
    // theta = atan2(r, Z): dtheta/dX = Z X / (r rho2), dtheta/dZ = -r / rho2.
    const double dth_dX = Z * X / (r * rho2);
    const double dth_dY = Z * Y / (r * rho2);
    const double dth_dZ = -r / rho2;
    // s = td / r: ds/dX = (dtd dtheta/dX r - td X / r) / r^2.
    const double ds_dX = (dtd * dth_dX * r - td * X / r) / r2;
    const double ds_dY = (dtd * dth_dY * r - td * Y / r) / r2;
    const double ds_dZ = dtd * dth_dZ / r;
    *J << fx * (s + X * ds_dX), fx * X * ds_dY, fx * X * ds_dZ,  //
        fy * Y * ds_dX, fy * (s + Y * ds_dY), fy * Y * ds_dZ;
  }
  return std::isfinite((*pixel)[0]) && std::isfinite((*pixel)[1]);
}

bool ProjectPinholeWithJacobian(const std::vector<double>& params, const Eigen::Vector3d& p,
                                Eigen::Vector2d* pixel, Eigen::Matrix<double, 2, 3>* J) {
  if (!(p.z() > 1e-9)) return false;
  const double iz = 1.0 / p.z();
  const double x = p.x() * iz, y = p.y() * iz;
  const double* k = params.data() + 4;
  // Beyond the radial fold the model maps farther points to smaller radii:
  // such points are outside the lens's modelled field of view.
  double radial, dr;
  const double r2 = x * x + y * y;
  if (!RadialFactor(k, r2, &radial, &dr) || !(radial + 2.0 * r2 * dr > 0.0)) return false;
  RadTanEval e;
  if (!DistortRadTanWithJacobian(k, x, y, &e)) return false;
  const double fx = params[0], fy = params[1];
  (*pixel) << fx * e.xd + params[2], fy * e.yd + params[3];
  if (J) {
    // d(x, y)/d(X, Y, Z) = [1/Z 0 -x/Z; 0 1/Z -y/Z].
    Eigen::Matrix<double, 2, 3> dn;
    dn << iz, 0.0, -x * iz, 0.0, iz, -y * iz;
    Eigen::Matrix2d dd;
    dd << fx * e.j00, fx * e.j01, fy * e.j10, fy * e.j11;
    *J = dd * dn;
  }
  return true;
}

}  // namespace

const char* ToString(CameraModelType type) {
  switch (type) {
    case CameraModelType::kPinholeRadTan:
      return "pinhole";
    case CameraModelType::kFisheye:
      return "fisheye";
  }
  return "unknown";
}

int NumParams(CameraModelType type) {
  return type == CameraModelType::kFisheye ? kFisheyeParams : kPinholeParams;
}

Camera Camera::Pinhole(int width, int height, double fx, double fy, double cx, double cy,
                       const std::vector<double>& distortion) {
  Camera camera;
  camera.model = CameraModelType::kPinholeRadTan;
  camera.width = width;
  camera.height = height;
  camera.params.assign(kPinholeParams, 0.0);
  camera.params[0] = fx;
  camera.params[1] = fy;
  camera.params[2] = cx;
  camera.params[3] = cy;
  const size_t n = std::min<size_t>(distortion.size(), 8);
  std::copy(distortion.begin(), distortion.begin() + n, camera.params.begin() + 4);
  // An unsupported count (not 4, 5 or 8) is kept so IsValid can name it.
  camera.num_distortion = distortion.empty() ? 5 : static_cast<int>(distortion.size());
  return camera;
}

Camera Camera::Fisheye(int width, int height, double fx, double fy, double cx, double cy,
                       const std::vector<double>& k1_to_k4) {
  Camera camera;
  camera.model = CameraModelType::kFisheye;
  camera.width = width;
  camera.height = height;
  camera.params.assign(kFisheyeParams, 0.0);
  camera.params[0] = fx;
  camera.params[1] = fy;
  camera.params[2] = cx;
  camera.params[3] = cy;
  const size_t n = std::min<size_t>(k1_to_k4.size(), 4);
  std::copy(k1_to_k4.begin(), k1_to_k4.begin() + n, camera.params.begin() + 4);
  camera.num_distortion = k1_to_k4.empty() ? 4 : static_cast<int>(k1_to_k4.size());
  return camera;
}

bool Camera::Project(const Eigen::Vector3d& p_camera, Eigen::Vector2d* pixel,
                     Eigen::Matrix<double, 2, 3>* d_pixel_d_point) const {
  if (static_cast<int>(params.size()) != NumParams(model) || pixel == nullptr) return false;
  if (!p_camera.allFinite()) return false;
  return model == CameraModelType::kFisheye
             ? ProjectFisheyeWithJacobian(params, p_camera, pixel, d_pixel_d_point)
             : ProjectPinholeWithJacobian(params, p_camera, pixel, d_pixel_d_point);
}

bool Camera::Undistort(const Eigen::Vector2d& pixel, Eigen::Vector2d* normalized) const {
  if (static_cast<int>(params.size()) != NumParams(model) || normalized == nullptr) return false;
  if (!pixel.allFinite() || !(fx() > 0.0) || !(fy() > 0.0)) return false;
  const double xd = (pixel.x() - cx()) / fx();
  const double yd = (pixel.y() - cy()) / fy();
  if (model == CameraModelType::kPinholeRadTan) {
    double x, y;
    if (!UndistortRadTan(params.data() + 4, xd, yd, &x, &y)) return false;
    (*normalized) << x, y;
    return true;
  }
  const double theta_d = std::hypot(xd, yd);
  double theta;
  if (!SolveTheta(params.data() + 4, theta_d, &theta)) return false;
  // Normalised coordinates exist only in front of the lens.
  if (!(theta < std::numbers::pi * 0.5 - 1e-12)) return false;
  if (theta_d == 0.0) {
    (*normalized) << 0.0, 0.0;
    return true;
  }
  const double scale = std::tan(theta) / theta_d;
  (*normalized) << xd * scale, yd * scale;
  return true;
}

bool Camera::Unproject(const Eigen::Vector2d& pixel, Eigen::Vector3d* ray) const {
  if (ray == nullptr) return false;
  if (model == CameraModelType::kPinholeRadTan) {
    Eigen::Vector2d n;
    if (!Undistort(pixel, &n)) return false;
    *ray = Eigen::Vector3d(n.x(), n.y(), 1.0).normalized();
    return true;
  }
  // Fisheye: straight to the ray, so pixels seeing 90 degrees or more (which
  // have no normalised coordinates) still unproject.
  if (static_cast<int>(params.size()) != kFisheyeParams || !pixel.allFinite()) return false;
  if (!(fx() > 0.0) || !(fy() > 0.0)) return false;
  const double xd = (pixel.x() - cx()) / fx();
  const double yd = (pixel.y() - cy()) / fy();
  const double theta_d = std::hypot(xd, yd);
  double theta;
  if (!SolveTheta(params.data() + 4, theta_d, &theta)) return false;
  if (theta_d == 0.0) {
    *ray = Eigen::Vector3d::UnitZ();
    return true;
  }
  const double s = std::sin(theta) / theta_d;
  *ray = Eigen::Vector3d(xd * s, yd * s, std::cos(theta));
  return true;
}

bool Camera::InImage(const Eigen::Vector2d& pixel, double margin) const {
  return pixel.x() >= -0.5 + margin && pixel.x() < width - 0.5 - margin &&
         pixel.y() >= -0.5 + margin && pixel.y() < height - 0.5 - margin;
}

bool Camera::IsValid(std::string* error) const {
  auto fail = [error](const std::string& message) {
    if (error) *error = message;
    return false;
  };
  if (width <= 0) return fail("image_width must be positive, got " + std::to_string(width));
  if (height <= 0) return fail("image_height must be positive, got " + std::to_string(height));
  const int expected = NumParams(model);
  if (static_cast<int>(params.size()) != expected) {
    return fail(std::string(ToString(model)) + " camera needs " + std::to_string(expected) +
                " params, got " + std::to_string(params.size()));
  }
  static const char* kPinholeNames[] = {"fx", "fy", "cx", "cy", "k1", "k2",
                                        "p1", "p2", "k3", "k4", "k5", "k6"};
  static const char* kFisheyeNames[] = {"fx", "fy", "cx", "cy", "k1", "k2", "k3", "k4"};
  const char* const* names = model == CameraModelType::kFisheye ? kFisheyeNames : kPinholeNames;
  for (int i = 0; i < expected; ++i) {
    if (!std::isfinite(params[i])) {
      return fail(std::string("camera parameter ") + names[i] + " is not finite");
    }
  }
  if (!(fx() > 0.0)) return fail("focal length fx must be positive, got " + std::to_string(fx()));
  if (!(fy() > 0.0)) return fail("focal length fy must be positive, got " + std::to_string(fy()));
  if (model == CameraModelType::kFisheye) {
    if (num_distortion != 4) {
      return fail("fisheye distortion needs 4 coefficients, got " + std::to_string(num_distortion));
    }
    return true;
  }
  if (num_distortion != 4 && num_distortion != 5 && num_distortion != 8) {
    return fail("pinhole distortion needs 4, 5 or 8 coefficients, got " +
                std::to_string(num_distortion));
  }
  // Coefficients beyond the stored count would be lost when written back.
  for (int i = 4 + num_distortion; i < expected; ++i) {
    if (params[i] != 0.0) {
      return fail(std::string("distortion coefficient ") + names[i] + " is non-zero but only " +
                  std::to_string(num_distortion) + " coefficients are declared");
    }
  }
  return true;
}

}  // namespace kerf
