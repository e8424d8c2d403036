// Sub-pixel corners of a dark square on a bright surround by edge-line
// fitting: locate the edge along its normal at many points of each side (the
// centroid of the intensity gradient, which is unbiased for any symmetric
// blur), fit a line per side with outlier rejection, and intersect adjacent
// lines. More robust than cv::cornerSubPix on blurred, small markers because
// every side contributes dozens of edge points instead of one corner window.
#pragma once

#include <Eigen/Core>
#include <array>
#include <opencv2/core.hpp>
#include <vector>

#include "server/core/camera.h"
#include "server/markers/quad_candidates.h"

namespace kerf {

struct QuadRefineOptions {
  // Edge points are sampled along each side between these fractions of the
  // side measured from its start corner (corners themselves are rounded by
  // blur). Points between skip_begin and skip_end are left out (STag's black
  // frame is thinnest mid-side, where the white disc's edge is close).
  double t_begin = 0.08;
  double t_end = 0.92;
  double skip_begin = 0.40;
  double skip_end = 0.60;
  // How far the edge is searched inside and outside the current side, as a
  // fraction of the side's length; clamped to [min_search_px, max_search_px].
  double inner_depth = 0.10;
  double outer_depth = 0.11;
  double min_search_px = 1.2;
  double max_search_px = 4.0;
  // Search step along the normal, pixels.
  double step_px = 0.25;
  // Edge points tried per pixel of side length, spread over [t_begin,
  // t_end] (those in the skipped part are not sampled): at least 8, at most
  // 60 x max(1, samples_per_px) a side.
  double samples_per_px = 1.0;
  // The first iteration searches at twice step_px (robust start from a rough
  // contour polygon); off when the corners are already good.
  bool coarse_first = true;
  // Keep each side's direction from the input quad and fit only its offset
  // (a second pass from good corners over part of the sides: the direction
  // is better known from the whole side).
  bool fixed_directions = false;
  // Least gradient peak (grey levels per pixel) for an edge point to count.
  double min_gradient = 4.0;
  int iterations = 3;
  // Corners may move at most this fraction of the shorter side (else the
  // candidate is rejected: the lines locked onto something else).
  double max_corner_shift = 0.25;
};

// Edge points found on each side (side i runs from corner i to corner i+1),
// in image pixels, and the fitted lines (a, b, c) with a x + b y + c = 0,
// (a, b) the unit outward normal (in the fitting frame: pixels, or the
// undistorted virtual pinhole when a camera was given).
struct QuadEdges {
  std::array<std::vector<Eigen::Vector2d>, 4> points;
  std::array<Eigen::Vector3d, 4> lines;
  double rms_px = 0.0;  // RMS distance of the kept edge points to their lines
  // Median width (weighted standard deviation, pixels) of the gradient
  // peaks across the edges: grows with blur (~0.25 px on sharp renders).
  double gradient_spread_px = 0.0;
};

// Refines `quad` (corners clockwise in the image) in place. False, with the
// quad unchanged, when a side has too few edge points or the fit moved too far.
//
// `camera` (optional): the lens that took `gray`. Edges of a square are
// curved in a distorted image, so a line fit there biases the corners (by
// ~0.2 px for 20 mm tags near the edge of the RunCam's view); with the camera
// the edge points are undistorted first, lines fitted and intersected where
// they are straight, and the corners distorted back. `roi_offset` is where
// `gray`'s (0, 0) sits in the camera's image (ROI detection).
bool RefineQuadCorners(const cv::Mat& gray, const QuadRefineOptions& options, Quad* quad,
                       QuadEdges* edges = nullptr, const Camera* camera = nullptr,
                       const Eigen::Vector2d& roi_offset = Eigen::Vector2d::Zero());

// Locates a dark-to-bright step edge along `normal` (pointing to the bright
// side) around `origin`, searching s in [-inner, outer] at `step` pixels: the
// centroid of the gradient's peak. `weight` gets the peak gradient, `spread`
// (optional) the peak's width (weighted standard deviation, pixels).
bool LocateStepEdge(const cv::Mat& gray, const Eigen::Vector2d& origin,
                    const Eigen::Vector2d& normal, double inner, double outer, double step,
                    double min_gradient, Eigen::Vector2d* edge, double* weight,
                    double* spread = nullptr);

// Bilinear sample of an 8-bit gray image; false outside [0, w-1] x [0, h-1].
inline bool SampleBilinear(const cv::Mat& gray, double x, double y, double* value) {
  if (!(x >= 0.0 && y >= 0.0 && x <= gray.cols - 1 && y <= gray.rows - 1)) return false;
  int x0 = static_cast<int>(x);
  int y0 = static_cast<int>(y);
  if (x0 >= gray.cols - 1) x0 = gray.cols - 2;
  if (y0 >= gray.rows - 1) y0 = gray.rows - 2;
  if (x0 < 0 || y0 < 0) {  // 1-pixel-wide or -high image
    *value = gray.at<uint8_t>(std::max(y0, 0), std::max(x0, 0));
    return true;
  }
  const double fx = x - x0;
  const double fy = y - y0;
  const uint8_t* r0 = gray.ptr<uint8_t>(y0) + x0;
  const uint8_t* r1 = r0 + gray.step[0];
  const double top = r0[0] + fx * (r0[1] - r0[0]);
  const double bottom = r1[0] + fx * (r1[1] - r1[0]);
  *value = top + fy * (bottom - top);
  return true;
}

}  // namespace kerf
