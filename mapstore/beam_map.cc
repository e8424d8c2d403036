#include "mapstore/beam_map.h"

namespace kerf {

std::array<Eigen::Vector3d, 4> MarkerCorners(const Rigid3d& T_beam_marker, double size) {
  const double h = 0.5 * size;
  // Marker frame, z out of the face: TL, TR, BR, BL as seen on the upright print.
  const std::array<Eigen::Vector3d, 4> corners_marker = {
      Eigen::Vector3d(-h, h, 0.0), Eigen::Vector3d(h, h, 0.0), Eigen::Vector3d(h, -h, 0.0),
      Eigen::Vector3d(-h, -h, 0.0)};
  std::array<Eigen::Vector3d, 4> corners_beam;
  for (int i = 0; i < 4; ++i) corners_beam[i] = T_beam_marker * corners_marker[i];
  return corners_beam;
}

Rigid3d MarkerPoseFromCorners(const std::array<Eigen::Vector3d, 4>& c) {
  const Eigen::Vector3d x = ((c[1] - c[0]) + (c[2] - c[3])).normalized();
  Eigen::Vector3d y = ((c[0] - c[3]) + (c[1] - c[2]));
  y = (y - y.dot(x) * x).normalized();
  Rigid3d T = Rigid3d::Identity();
  T.linear().col(0) = x;
  T.linear().col(1) = y;
  T.linear().col(2) = x.cross(y);
  T.translation() = 0.25 * (c[0] + c[1] + c[2] + c[3]);
  return T;
}

}  // namespace kerf
