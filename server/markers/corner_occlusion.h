// Is any corner of a decoded marker hidden? A chip, the drill's head or a
// finger over a corner leaves a quad whose lines are fitted partly on the
// occluder's outline: on rendered stripes such detections came back with a
// corner 3-8 px off (issue 20, item 3), indistinguishable by their id or bit
// errors. Every square marker Kerf reads has ink just inside its corners
// (STag's frame is thickest there, AprilTag's and ArUco's border ring) and
// paper just outside (the quiet zone), so each corner's neighbourhood is
// sampled through the quad's homography and compared with the marker's own
// ink and paper levels; a corner whose ink reads light or whose paper reads
// dark is occluded, and the detectors drop the marker.
#pragma once

#include <Eigen/Core>
#include <array>
#include <opencv2/core.hpp>

#include "server/markers/quad_refine.h"

namespace kerf {

struct CornerOcclusionOptions {
  // Per corner, along each of its two sides at these distances from it
  // (units of the side), one sample just inside the edge (ink) and one just
  // outside (paper), `edge_offset` units or `edge_offset_px` pixels across
  // the edge, whichever is more (at most 0.1: STag's quiet zone is 0.125);
  // plus the frame's corner at `ink_depth` and the quiet zone's corner.
  std::array<double, 3> along = {0.04, 0.09, 0.14};
  double edge_offset = 0.05;
  double edge_offset_px = 1.5;
  double ink_depth = 0.16;
  // Normalised level (0 = the marker's ink, 1 = its paper) beyond which an
  // ink sample reads light / below which a paper sample reads dark.
  double max_ink_level = 0.5;
  double min_paper_level = 0.5;
};

struct CornerOcclusion {
  int occluded_corner = -1;             // -1: none
  std::array<double, 4> worst_ink{};    // per corner, the lightest ink sample (normalised)
  std::array<double, 4> worst_paper{};  // per corner, the darkest paper sample (normalised)
};

// `corners`: the quad (0..3 clockwise in the image, any start), `ink` and
// `paper`: the marker's grey levels (e.g. medians over its frame and quiet
// zone). Samples outside the image are skipped.
CornerOcclusion CheckCornerOcclusion(const cv::Mat& gray,
                                     const std::array<Eigen::Vector2d, 4>& corners, double ink,
                                     double paper, const CornerOcclusionOptions& options = {});

// The other symptom of a hidden corner: the edge-line fit found no edge
// points near it. Per corner, the longest stretch next to it (fraction of
// the side, measured from t = `t_begin` of each of its two sides) without an
// inlier edge point of `edges` (RefineQuadCorners' output for `quad`).
// Dust leaves gaps of a few percent; a chip over a corner 15-30 %.
std::array<double, 4> UnsupportedCornerStretch(const QuadEdges& edges,
                                               const std::array<Eigen::Vector2d, 4>& quad,
                                               double t_begin = 0.08);

}  // namespace kerf
