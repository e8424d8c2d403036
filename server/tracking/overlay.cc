#include "server/tracking/overlay.h"

#include <algorithm>
#include <cstdio>
#include <opencv2/imgproc.hpp>
#include <string>

namespace kerf {

void DrawOverlay(const OverlayOptions& options, const Camera& camera, const TrackingResult& result,
                 const MeshContours* contours, const BeamMap* map, cv::Mat* image) {
  if (image->empty()) return;
  EnsureBgr(image);
  if (result.has_pose()) {
    if (contours)
      DrawMeshContours(options.contours, camera, result.T_beam_camera, *contours, image);
    if (map && options.draw_tags) {
      const Rigid3d T_camera_beam = result.T_beam_camera.inverse();
      auto draw_ids = [&](const std::vector<int>& ids, const cv::Scalar& color) {
        for (int id : ids) {
          const auto it = std::find_if(map->markers.begin(), map->markers.end(),
                                       [&](const MapMarker& m) { return m.id == id; });
          if (it == map->markers.end()) continue;
          for (int k = 0; k < 4; ++k) {
            DrawProjectedSegment(camera, T_camera_beam, it->corners[k], it->corners[(k + 1) % 4],
                                 map->tag_size / 4, color,
                                 std::max(1, options.contours.thickness - 1), image);
          }
        }
      };
      draw_ids(result.inlier_marker_ids, options.tag_color);
      draw_ids(result.outlier_marker_ids, options.outlier_color);
    }
  }
  if (options.draw_status) {
    char text[160];
    std::snprintf(text, sizeof(text), "%s  tags %d  rms %.2f px%s", ToString(result.state),
                  result.markers_used(), result.rms_px,
                  result.outlier_marker_ids.empty() ? "" : "  outliers");
    const cv::Scalar color = result.has_pose() ? options.tag_color : options.outlier_color;
    cv::putText(*image, text, {12, 28}, cv::FONT_HERSHEY_SIMPLEX, 0.8, cv::Scalar(0, 0, 0), 4,
                cv::LINE_AA);
    cv::putText(*image, text, {12, 28}, cv::FONT_HERSHEY_SIMPLEX, 0.8, color, 2, cv::LINE_AA);
  }
}

}  // namespace kerf
