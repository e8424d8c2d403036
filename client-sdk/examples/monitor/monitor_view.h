// The monitor's picture: a virtual camera looking at the beam, the beam's
// outer contours (server/core/mesh_contours.h: boundary and crease edges,
// projected through the camera model) and each tool camera as a frustum at
// its pose.
// Pure drawing, no DDS: monitor.cc feeds it what kerf::Client receives.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "server/core/camera.h"
#include "server/core/geometry.h"
#include "server/core/mesh_contours.h"
#include "server/core/triangle_mesh.h"

namespace kerf::monitor {

// A fixed 3D view: where the virtual camera is and what it sees.
struct View {
  Camera camera;                              // pinhole, no distortion
  Rigid3d T_beam_view = Rigid3d::Identity();  // the virtual camera in the beam frame
};

// A three-quarter view from above (+z is up in the beam frame) that fits the
// mesh's bounding box and the points in `also_show` (e.g. tool positions).
View FitView(const TriangleMesh& mesh, const std::vector<Eigen::Vector3d>& also_show, int width,
             int height, double horizontal_fov_deg = 60.0);

// One tool as drawn: its pose and a label.
struct ToolMark {
  std::string label;  // e.g. "drill OK 34 tags 1.2 ms"
  Rigid3d T_beam_camera = Rigid3d::Identity();
  bool tracked = false;  // drawn solid when tracked, dim when not
};

struct DrawStyle {
  cv::Scalar background = cv::Scalar(40, 40, 40);
  cv::Scalar frustum_color = cv::Scalar(255, 200, 0);  // BGR: cyan-ish
  cv::Scalar lost_color = cv::Scalar(110, 110, 110);
  cv::Scalar text_color = cv::Scalar(235, 235, 235);
  double frustum_depth_m = 0.08;    // drawn size of a tool camera
  double frustum_half_fov_x = 0.7;  // tan of half the nominal fields of view
  double frustum_half_fov_y = 0.45;
  ContourStyle contours;  // beam contour colour and thickness
};

// The frustum of a tool camera in the beam frame: apex (camera centre), then
// the four far corners (TL, TR, BR, BL in the tool's image).
std::vector<Eigen::Vector3d> FrustumPoints(const DrawStyle& style, const Rigid3d& T_beam_camera);

// Draws one frame: background, beam contours (if any), the tools, a title.
cv::Mat DrawFrame(const DrawStyle& style, const View& view, const MeshContours* contours,
                  const std::vector<ToolMark>& tools, const std::string& title);

}  // namespace kerf::monitor
