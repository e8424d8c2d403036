// Rigid and similarity transforms on Eigen.
//
// Naming: T_a_b maps points from frame b to frame a (p_a = T_a_b * p_b); the
// pose Kerf reports for a camera is T_beam_camera. Quaternions on the wire and
// in files are ordered x, y, z, w (ROS/TUM); Eigen's storage order is the same
// but its constructor takes (w, x, y, z): use the helpers below, never the
// constructor, at format boundaries.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <numbers>
#include <vector>

namespace kerf {

using Rigid3d = Eigen::Isometry3d;

// Degrees <-> radians (pi itself is std::numbers::pi).
inline constexpr double kDegToRad = std::numbers::pi / 180.0;
inline constexpr double kRadToDeg = 180.0 / std::numbers::pi;

// Builds a rigid transform from a translation and a quaternion in x,y,z,w order
// (normalised here).
Rigid3d RigidFromTranslationQuaternionXYZW(const Eigen::Vector3d& t,
                                           const std::array<double, 4>& q_xyzw);
// Quaternion of a rigid transform in x,y,z,w order, with w >= 0.
std::array<double, 4> QuaternionXYZW(const Rigid3d& T);

// Rotation vector (axis * angle, radians) <-> rotation matrix.
Eigen::Matrix3d RotationFromAngleAxis(const Eigen::Vector3d& rotation_vector);
Eigen::Vector3d AngleAxisFromRotation(const Eigen::Matrix3d& R);

// Angle of the relative rotation between two rotations, radians in [0, pi].
double RotationAngleBetween(const Eigen::Matrix3d& R_a, const Eigen::Matrix3d& R_b);

// Interpolates between two poses: slerp on rotation, linear on translation;
// alpha = 0 gives a, 1 gives b, values outside [0,1] extrapolate.
Rigid3d Interpolate(const Rigid3d& a, const Rigid3d& b, double alpha);

// A similarity transform p_a = scale * R * p_b + t.
struct Sim3d {
  double scale = 1.0;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  Eigen::Vector3d operator*(const Eigen::Vector3d& p) const {
    return scale * rotation * p + translation;
  }
  Rigid3d Rigid() const;  // drops the scale
};

// Umeyama's least-squares fit of `dst ≈ T * src` (Umeyama 1991). With
// `with_scale` false the scale is fixed to 1 (rigid fit). Returns false when
// fewer than 3 points or the points are degenerate (collinear).
bool UmeyamaFit(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                bool with_scale, Sim3d* dst_from_src);

}  // namespace kerf
