// The augmented view of the paper: the beam mesh's outer contours
// (server/core/mesh_contours.h) and the tracked tags, projected through the
// camera model onto the (raw, distorted) frame, with the tracking state. A
// library function so clients with images can draw the same view.
//
//   const MeshContours contours = ComputeMeshContours(mesh);   // once
//   DrawOverlay({}, camera, result, &contours, &map, &frame);  // per frame
#pragma once

#include <opencv2/core.hpp>

#include "mapstore/beam_map.h"
#include "server/core/camera.h"
#include "server/core/mesh_contours.h"
#include "server/tracking/tracker.h"

namespace kerf {

struct OverlayOptions {
  ContourStyle contours;  // the mesh's outline; tags are drawn one pixel thinner
  cv::Scalar tag_color = cv::Scalar(0, 200, 0);      // markers used
  cv::Scalar outlier_color = cv::Scalar(0, 0, 255);  // markers rejected
  bool draw_tags = true;
  bool draw_status = true;  // state, markers used and RMS in the top-left corner
};

// Draws onto `image` (8-bit BGR or grey; grey is converted to BGR in place).
// With a lost result only the status line is drawn. `contours` and `map` may
// be null (nothing of theirs is drawn).
void DrawOverlay(const OverlayOptions& options, const Camera& camera, const TrackingResult& result,
                 const MeshContours* contours, const BeamMap* map, cv::Mat* image);

}  // namespace kerf
