#include "client-sdk/examples/monitor/monitor_view.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

namespace kerf::monitor {

View FitView(const TriangleMesh& mesh, const std::vector<Eigen::Vector3d>& also_show, int width,
             int height, double horizontal_fov_deg) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = Eigen::Vector3d::Constant(-1e9);
  auto extend = [&](const Eigen::Vector3d& p) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  };
  for (const Eigen::Vector3d& v : mesh.vertices) extend(v);
  for (const Eigen::Vector3d& p : also_show) extend(p);
  if (lo.x() > hi.x()) lo = hi = Eigen::Vector3d::Zero();  // nothing to show yet
  const Eigen::Vector3d centre = 0.5 * (lo + hi);
  const double radius = std::max(0.05, 0.5 * (hi - lo).norm());

  const double fx = 0.5 * width / std::tan(0.5 * horizontal_fov_deg * M_PI / 180.0);
  View view;
  view.camera = Camera::Pinhole(width, height, fx, fx, 0.5 * (width - 1), 0.5 * (height - 1));
  // The bounding sphere fits the narrower side of the image with a margin.
  const double half_fov = std::atan(0.5 * std::min(width, height) / fx);
  const double distance = 1.15 * radius / std::sin(half_fov);
  const Eigen::Vector3d direction = Eigen::Vector3d(0.45, -0.75, 0.6).normalized();
  const Eigen::Vector3d eye = centre + distance * direction;
  // OpenCV camera axes: z forward (to the centre), x right, y down (-z of the beam).
  const Eigen::Vector3d z = (centre - eye).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  view.T_beam_view.linear().col(0) = x;
  view.T_beam_view.linear().col(1) = y;
  view.T_beam_view.linear().col(2) = z;
  view.T_beam_view.translation() = eye;
  return view;
}

std::vector<Eigen::Vector3d> FrustumPoints(const DrawStyle& style, const Rigid3d& T_beam_camera) {
  const double d = style.frustum_depth_m;
  const double sx = style.frustum_half_fov_x * d, sy = style.frustum_half_fov_y * d;
  std::vector<Eigen::Vector3d> points = {
      Eigen::Vector3d::Zero(), {-sx, -sy, d}, {sx, -sy, d}, {sx, sy, d}, {-sx, sy, d}};
  for (Eigen::Vector3d& p : points) p = T_beam_camera * p;
  return points;
}

namespace {

// A segment of the beam frame, clipped to the front of the view, drawn
// through the (distortion-free) virtual camera.
void DrawSegment(const View& view, const Eigen::Vector3d& a_beam, const Eigen::Vector3d& b_beam,
                 const cv::Scalar& color, int thickness, cv::Mat* image) {
  const Rigid3d T_view_beam = view.T_beam_view.inverse();
  Eigen::Vector3d a = T_view_beam * a_beam, b = T_view_beam * b_beam;
  constexpr double kNear = 0.01;
  if (a.z() < kNear && b.z() < kNear) return;
  if (a.z() < kNear) a = b + (a - b) * ((b.z() - kNear) / (b.z() - a.z()));
  if (b.z() < kNear) b = a + (b - a) * ((a.z() - kNear) / (a.z() - b.z()));
  Eigen::Vector2d pa, pb;
  if (!view.camera.Project(a, &pa) || !view.camera.Project(b, &pb)) return;
  cv::line(*image, cv::Point2d(pa.x(), pa.y()), cv::Point2d(pb.x(), pb.y()), color, thickness,
           cv::LINE_AA);
}

}  // namespace

cv::Mat DrawFrame(const DrawStyle& style, const View& view, const MeshContours* contours,
                  const std::vector<ToolMark>& tools, const std::string& title) {
  cv::Mat image(view.camera.height, view.camera.width, CV_8UC3, style.background);
  if (contours) DrawMeshContours(style.contours, view.camera, view.T_beam_view, *contours, &image);
  for (const ToolMark& t : tools) {
    const cv::Scalar color = t.tracked ? style.frustum_color : style.lost_color;
    const std::vector<Eigen::Vector3d> f = FrustumPoints(style, t.T_beam_camera);
    for (int i = 1; i <= 4; ++i) {
      DrawSegment(view, f[0], f[i], color, 2, &image);
      DrawSegment(view, f[i], f[i % 4 + 1], color, 2, &image);
    }
    Eigen::Vector2d label;
    const Eigen::Vector3d apex_view = view.T_beam_view.inverse() * f[0];
    if (view.camera.Project(apex_view, &label)) {
      cv::putText(image, t.label, cv::Point2d(label.x() + 8, label.y() - 8),
                  cv::FONT_HERSHEY_SIMPLEX, 0.45, style.text_color, 1, cv::LINE_AA);
    }
  }
  cv::putText(image, title, cv::Point(10, 22), cv::FONT_HERSHEY_SIMPLEX, 0.55, style.text_color, 1,
              cv::LINE_AA);
  return image;
}

}  // namespace kerf::monitor
