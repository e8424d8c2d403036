// A beam mesh's outer contours and their projection through the camera model
// onto a (raw, distorted) image: the augmented view's outline, usable by any
// client that has a mesh, a camera and a pose (the tracker's overlay,
// kerf-monitor), with nothing but core.
//
//   const MeshContours contours = ComputeMeshContours(mesh);                // once
//   DrawMeshContours({}, camera, T_beam_camera, contours, &image);          // per frame
//
// Contours are the mesh's boundary edges and its creases (edges whose two
// faces meet at more than `feature_angle_deg`), drawn when at least one of
// their faces looks toward the camera. Edges are sampled along their length so
// they bend with the lens distortion.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <vector>

#include "server/core/camera.h"
#include "server/core/geometry.h"
#include "server/core/triangle_mesh.h"

namespace kerf {

struct MeshContourEdge {
  Eigen::Vector3d a, b;  // end points, beam frame
  // Outward normals of the faces on either side (one for a boundary edge).
  Eigen::Vector3d normal_left = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal_right = Eigen::Vector3d::Zero();
  bool boundary = false;
};

struct MeshContours {
  std::vector<MeshContourEdge> edges;
};

// Boundary and crease edges of the mesh (creases: faces at more than
// `feature_angle_deg` to each other). Degenerate triangles are skipped.
MeshContours ComputeMeshContours(const TriangleMesh& mesh, double feature_angle_deg = 30.0);

struct ContourStyle {
  cv::Scalar color = cv::Scalar(0, 220, 255);  // BGR, amber
  int thickness = 2;                           // pixels
  double sample_spacing_m = 0.01;              // edge sampling step (metres) to follow distortion
};

// Draws the contours seen from `T_beam_camera` onto `image` (8-bit BGR or
// grey; grey is converted to BGR in place).
void DrawMeshContours(const ContourStyle& style, const Camera& camera, const Rigid3d& T_beam_camera,
                      const MeshContours& contours, cv::Mat* image);

// A 3D segment (beam frame) as a polyline through the lens, sampled every
// `spacing_m`; pieces behind the camera are left out. `image` is 8-bit BGR.
void DrawProjectedSegment(const Camera& camera, const Rigid3d& T_camera_beam,
                          const Eigen::Vector3d& a, const Eigen::Vector3d& b, double spacing_m,
                          const cv::Scalar& color, int thickness, cv::Mat* image);

// Converts an 8-bit grey image to BGR in place (others are left alone).
void EnsureBgr(cv::Mat* image);

}  // namespace kerf
