#include "server/tracking/overlay.h"

#include <gtest/gtest.h>

#include "tests/tracking/tool_sequence.h"

namespace kerf {
namespace {

// A closed box [0, L] x [-w/2, w/2] x [-h/2, h/2], triangles counter-clockwise
// seen from outside.
TriangleMesh Box(double L, double w, double h) {
  TriangleMesh m;
  for (int i = 0; i < 8; ++i) {
    m.vertices.emplace_back((i & 1) ? L : 0.0, (i & 2) ? w / 2 : -w / 2, (i & 4) ? h / 2 : -h / 2);
  }
  auto quad = [&](int a, int b, int c, int d) {
    m.triangles.push_back({a, b, c});
    m.triangles.push_back({a, c, d});
  };
  quad(0, 2, 3, 1);  // -z
  quad(4, 5, 7, 6);  // +z
  quad(0, 1, 5, 4);  // -y
  quad(2, 6, 7, 3);  // +y
  quad(0, 4, 6, 2);  // -x
  quad(1, 3, 7, 5);  // +x
  return m;
}

TEST(Overlay, BoxContoursAreItsTwelveEdges) {
  const MeshContours c = ComputeMeshContours(Box(1.0, 0.1, 0.1));
  EXPECT_EQ(c.edges.size(), 12u);
  for (const auto& e : c.edges) EXPECT_FALSE(e.boundary);
  // An open mesh (one triangle): three boundary edges.
  TriangleMesh tri;
  tri.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  tri.triangles = {{0, 1, 2}, {0, 1, 7}};  // the second is invalid and skipped
  const MeshContours t = ComputeMeshContours(tri);
  EXPECT_EQ(t.edges.size(), 3u);
}

// Looking straight down at the beam: the top face's four edges are drawn,
// the hidden bottom and vertical edges are not; the tracked tag is outlined.
TEST(Overlay, DrawsVisibleContoursThroughTheLens) {
  const Camera camera = testing::RunCamLikeCamera();
  const TriangleMesh mesh = Box(0.3, 0.1, 0.1);
  const MeshContours contours = ComputeMeshContours(mesh);
  Rigid3d T_beam_camera = Rigid3d::Identity();
  // Camera 0.25 m above the top face centre, looking down (-z), image x = beam x.
  T_beam_camera.linear() << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  T_beam_camera.translation() = Eigen::Vector3d(0.15, 0.0, 0.30);
  TrackingResult result;
  result.state = TrackingState::kTracking;
  result.T_beam_camera = T_beam_camera;
  BeamMap map;
  MapMarker tag;
  tag.id = 3;
  tag.T_beam_marker.translation() = Eigen::Vector3d(0.15, 0.0, 0.05);
  tag.corners = MarkerCorners(tag.T_beam_marker, 0.02);
  map.markers = {tag};
  map.tag_size = 0.02;
  result.inlier_marker_ids = {3};
  cv::Mat image = cv::Mat::zeros(camera.height, camera.width, CV_8UC1);
  OverlayOptions options;
  options.draw_status = false;
  DrawOverlay(options, camera, result, &contours, &map, &image);
  ASSERT_EQ(image.type(), CV_8UC3);
  const Rigid3d T_camera_beam = T_beam_camera.inverse();
  auto painted_near = [&](const Eigen::Vector3d& p_beam, const cv::Scalar& color) {
    Eigen::Vector2d px;
    if (!camera.Project(T_camera_beam * p_beam, &px)) return false;
    for (int dy = -2; dy <= 2; ++dy) {
      for (int dx = -2; dx <= 2; ++dx) {
        const int x = static_cast<int>(std::lround(px.x())) + dx;
        const int y = static_cast<int>(std::lround(px.y())) + dy;
        if (x < 0 || y < 0 || x >= image.cols || y >= image.rows) continue;
        const cv::Vec3b v = image.at<cv::Vec3b>(y, x);
        if (std::abs(v[0] - color[0]) < 60 && std::abs(v[1] - color[1]) < 60 &&
            std::abs(v[2] - color[2]) < 60 && (v[0] + v[1] + v[2]) > 100) {
          return true;
        }
      }
    }
    return false;
  };
  // Top edges (z = +0.05): midpoints of the four.
  EXPECT_TRUE(painted_near({0.15, -0.05, 0.05}, options.contours.color));
  EXPECT_TRUE(painted_near({0.15, 0.05, 0.05}, options.contours.color));
  EXPECT_TRUE(painted_near({0.0, 0.0, 0.05}, options.contours.color));
  EXPECT_TRUE(painted_near({0.3, 0.0, 0.05}, options.contours.color));
  // Bottom edges (both faces turned away) are hidden.
  EXPECT_FALSE(painted_near({0.15, -0.05, -0.05}, options.contours.color));
  EXPECT_FALSE(painted_near({0.0, 0.0, -0.05}, options.contours.color));
  // The tag's outline, not its centre.
  EXPECT_TRUE(painted_near({0.15, 0.01, 0.05}, options.tag_color));
  EXPECT_FALSE(painted_near({0.15, 0.0, 0.05}, options.tag_color));

  // Lost: nothing but the status line.
  cv::Mat lost_image = cv::Mat::zeros(camera.height, camera.width, CV_8UC3);
  TrackingResult lost;
  DrawOverlay({}, camera, lost, &contours, &map, &lost_image);
  EXPECT_GT(cv::countNonZero(lost_image(cv::Rect(0, 0, 500, 40)).reshape(1)), 100);
  EXPECT_EQ(
      cv::countNonZero(lost_image(cv::Rect(0, 60, camera.width, camera.height - 60)).reshape(1)),
      0);
}

// A camera inside or right at the mesh, or a pose behind it, must not crash
// or draw garbage across the image.
TEST(Overlay, DegeneratePosesAreSafe) {
  const Camera camera = testing::FisheyeCamera();
  const MeshContours contours = ComputeMeshContours(Box(1.0, 0.1, 0.1));
  cv::Mat image = cv::Mat::zeros(camera.height, camera.width, CV_8UC3);
  Rigid3d inside = Rigid3d::Identity();
  inside.translation() = Eigen::Vector3d(0.5, 0, 0);
  DrawMeshContours({}, camera, inside, contours, &image);
  Rigid3d far_behind = Rigid3d::Identity();
  far_behind.translation() = Eigen::Vector3d(0.5, 0, -1e6);
  DrawMeshContours({}, camera, far_behind, contours, &image);
  cv::Mat empty;
  DrawOverlay({}, camera, TrackingResult(), &contours, nullptr, &empty);
  EXPECT_TRUE(empty.empty());
}

}  // namespace
}  // namespace kerf
