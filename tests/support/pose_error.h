// Pose errors as the tests and the docs' tables state them: the distance
// between two positions in millimetres and the angle of the relative rotation
// in degrees (server/core/geometry.h: RotationAngleBetween).
#pragma once

#include "server/core/geometry.h"

namespace kerf::testing {

inline double PositionErrorMm(const Rigid3d& a, const Rigid3d& b) {
  return 1000.0 * (a.translation() - b.translation()).norm();
}

inline double RotationErrorDeg(const Rigid3d& a, const Rigid3d& b) {
  return kRadToDeg * RotationAngleBetween(a.linear(), b.linear());
}

}  // namespace kerf::testing
