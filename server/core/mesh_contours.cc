#include "server/core/mesh_contours.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <opencv2/imgproc.hpp>
#include <utility>

namespace kerf {
namespace {

bool ProjectPoint(const Camera& camera, const Rigid3d& T_camera_beam, const Eigen::Vector3d& p_beam,
                  cv::Point2d* pixel) {
  const Eigen::Vector3d p = T_camera_beam * p_beam;
  if (p.z() <= 1e-3) return false;
  double px[2];
  if (!ProjectWithModel(camera.model, camera.params.data(), p.data(), px)) return false;
  if (!std::isfinite(px[0]) || !std::isfinite(px[1])) return false;
  // Far outside the image the lens polynomial is meaningless: stop there.
  if (std::abs(px[0]) > 4.0 * camera.width + 1000 || std::abs(px[1]) > 4.0 * camera.height + 1000)
    return false;
  *pixel = cv::Point2d(px[0], px[1]);
  return true;
}

}  // namespace

void EnsureBgr(cv::Mat* image) {
  if (image->type() == CV_8UC1) {
    cv::Mat bgr;
    cv::cvtColor(*image, bgr, cv::COLOR_GRAY2BGR);
    *image = bgr;
  }
}

void DrawProjectedSegment(const Camera& camera, const Rigid3d& T_camera_beam,
                          const Eigen::Vector3d& a, const Eigen::Vector3d& b, double spacing_m,
                          const cv::Scalar& color, int thickness, cv::Mat* image) {
  const int n = std::clamp(static_cast<int>(std::ceil((b - a).norm() / spacing_m)), 1, 400);
  cv::Point2d prev;
  bool have_prev = false;
  for (int i = 0; i <= n; ++i) {
    cv::Point2d p;
    if (!ProjectPoint(camera, T_camera_beam, a + (b - a) * (double(i) / n), &p)) {
      have_prev = false;
      continue;
    }
    if (have_prev) {
      // Fixed-point coordinates (4 fractional bits) keep sub-pixel placement.
      cv::line(*image, cv::Point(cvRound(prev.x * 16), cvRound(prev.y * 16)),
               cv::Point(cvRound(p.x * 16), cvRound(p.y * 16)), color, thickness, cv::LINE_AA, 4);
    }
    prev = p;
    have_prev = true;
  }
}

MeshContours ComputeMeshContours(const TriangleMesh& mesh, double feature_angle_deg) {
  MeshContours out;
  const int nv = static_cast<int>(mesh.vertices.size());
  std::vector<Eigen::Vector3d> normals(mesh.triangles.size(), Eigen::Vector3d::Zero());
  // Undirected edge -> the faces using it.
  std::map<std::pair<int, int>, std::vector<int>> edge_faces;
  for (size_t f = 0; f < mesh.triangles.size(); ++f) {
    const auto& t = mesh.triangles[f];
    if (t[0] < 0 || t[1] < 0 || t[2] < 0 || t[0] >= nv || t[1] >= nv || t[2] >= nv) continue;
    const Eigen::Vector3d n = (mesh.vertices[t[1]] - mesh.vertices[t[0]])
                                  .cross(mesh.vertices[t[2]] - mesh.vertices[t[0]]);
    if (!(n.norm() > 1e-15)) continue;
    normals[f] = n.normalized();
    for (int k = 0; k < 3; ++k) {
      const int a = t[k], b = t[(k + 1) % 3];
      edge_faces[{std::min(a, b), std::max(a, b)}].push_back(static_cast<int>(f));
    }
  }
  const double cos_feature = std::cos(feature_angle_deg * std::numbers::pi / 180.0);
  for (const auto& [edge, faces] : edge_faces) {
    MeshContourEdge e;
    e.a = mesh.vertices[edge.first];
    e.b = mesh.vertices[edge.second];
    if (faces.size() == 1) {
      e.boundary = true;
      e.normal_left = normals[faces[0]];
      out.edges.push_back(e);
      continue;
    }
    // Non-manifold edges (more than two faces) count as creases when any
    // pair bends.
    bool crease = false;
    for (size_t i = 0; i < faces.size() && !crease; ++i) {
      for (size_t j = i + 1; j < faces.size() && !crease; ++j) {
        crease = normals[faces[i]].dot(normals[faces[j]]) < cos_feature;
      }
    }
    if (!crease) continue;
    e.normal_left = normals[faces[0]];
    e.normal_right = normals[faces[1]];
    out.edges.push_back(e);
  }
  return out;
}

void DrawMeshContours(const ContourStyle& style, const Camera& camera, const Rigid3d& T_beam_camera,
                      const MeshContours& contours, cv::Mat* image) {
  EnsureBgr(image);
  const Rigid3d T_camera_beam = T_beam_camera.inverse();
  const Eigen::Vector3d eye = T_beam_camera.translation();
  for (const MeshContourEdge& e : contours.edges) {
    const Eigen::Vector3d mid = 0.5 * (e.a + e.b);
    const Eigen::Vector3d to_eye = eye - mid;
    const bool front_left = e.normal_left.dot(to_eye) > 0;
    const bool front_right = !e.boundary && e.normal_right.dot(to_eye) > 0;
    if (!e.boundary && !front_left && !front_right) continue;  // hidden behind the solid
    DrawProjectedSegment(camera, T_camera_beam, e.a, e.b, style.sample_spacing_m, style.color,
                         style.thickness, image);
  }
}

}  // namespace kerf
