#include "server/markers/corner_occlusion.h"

#include <algorithm>

#include "server/markers/quad_refine.h"
#include "server/markers/stag_reader.h"

namespace kerf {

CornerOcclusion CheckCornerOcclusion(const cv::Mat& gray,
                                     const std::array<Eigen::Vector2d, 4>& corners, double ink,
                                     double paper, const CornerOcclusionOptions& options) {
  CornerOcclusion result;
  Eigen::Matrix3d H;
  const double contrast = paper - ink;
  if (!SquareToQuadHomography(corners, &H) || !(contrast > 1.0)) return result;
  double side_px = 0.0;
  for (int i = 0; i < 4; ++i) side_px += 0.25 * (corners[(i + 1) % 4] - corners[i]).norm();
  // Across the edge: far enough that blur leaves ink dark and paper light,
  // inside the quiet zone.
  const double e = std::min(0.1, std::max(options.edge_offset, options.edge_offset_px / side_px));
  // Unit-square corner i and the directions of its two sides into the square.
  static const double kCorner[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  static const double kInto[4][2] = {{1, 1}, {-1, 1}, {-1, -1}, {1, -1}};
  for (int i = 0; i < 4; ++i) {
    // (along u, along v), signed into the square from corner i.
    auto level = [&](double a, double b, double* value) {
      const Eigen::Vector2d x =
          MapHomography(H, kCorner[i][0] + kInto[i][0] * a, kCorner[i][1] + kInto[i][1] * b);
      double g;
      if (!SampleBilinear(gray, x.x(), x.y(), &g)) return false;
      *value = (g - ink) / contrast;
      return true;
    };
    double worst_ink = 0.0, worst_paper = 1.0, v;
    for (double along : options.along) {
      // Both sides meeting at the corner: ink just inside, paper just outside.
      if (level(along, e, &v)) worst_ink = std::max(worst_ink, v);
      if (level(e, along, &v)) worst_ink = std::max(worst_ink, v);
      if (level(along, -e, &v)) worst_paper = std::min(worst_paper, v);
      if (level(-e, along, &v)) worst_paper = std::min(worst_paper, v);
    }
    if (level(options.ink_depth, options.ink_depth, &v)) worst_ink = std::max(worst_ink, v);
    if (level(-e, -e, &v)) worst_paper = std::min(worst_paper, v);
    result.worst_ink[i] = worst_ink;
    result.worst_paper[i] = worst_paper;
    if (result.occluded_corner < 0 &&
        (worst_ink > options.max_ink_level || worst_paper < options.min_paper_level)) {
      result.occluded_corner = i;
    }
  }
  return result;
}

std::array<double, 4> UnsupportedCornerStretch(const QuadEdges& edges,
                                               const std::array<Eigen::Vector2d, 4>& quad,
                                               double t_begin) {
  std::array<double, 4> stretch{};
  for (int side = 0; side < 4; ++side) {
    const Eigen::Vector2d a = quad[side], b = quad[(side + 1) % 4];
    const double len2 = (b - a).squaredNorm();
    double first = 1.0, last = 0.0;  // extreme edge points along the side
    for (const Eigen::Vector2d& p : edges.points[side]) {
      const double t = len2 > 0.0 ? (p - a).dot(b - a) / len2 : 0.0;
      first = std::min(first, t);
      last = std::max(last, t);
    }
    if (edges.points[side].empty()) first = last = 0.5;
    // The start of side i is corner i, its end corner i + 1.
    stretch[side] = std::max(stretch[side], std::max(0.0, first - t_begin));
    const int end = (side + 1) % 4;
    stretch[end] = std::max(stretch[end], std::max(0.0, (1.0 - t_begin) - last));
  }
  return stretch;
}

}  // namespace kerf
