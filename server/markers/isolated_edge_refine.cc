#include "server/markers/isolated_edge_refine.h"

#include <algorithm>
#include <cmath>

#include "server/markers/stag_geometry.h"

namespace kerf {

double IsolatedEdgeWeight(double gradient_spread_px) {
  return std::clamp((gradient_spread_px - 0.40) / 0.10, 0.0, 1.0);
}

QuadRefineOptions StagIsolatedEdgeOptions(const QuadRefineOptions& base, double side_px,
                                          const IsolatedEdgeOptions& options) {
  QuadRefineOptions o = base;
  const double side = std::max(side_px, 1.0);
  // The frame's thickness at t along a side is 0.5 - sqrt(R^2 - (t - 0.5)^2)
  // (R = disc radius, marker units) where the disc reaches, so it is at
  // least w for |t - 0.5| >= sqrt(R^2 - (0.5 - w)^2).
  const double w =
      std::clamp(std::max(options.min_frame_fraction, options.min_frame_px / side), 0.0, 0.45);
  const double R = kStagDiscRadius;
  const double half_skip = std::sqrt(std::max(0.0, R * R - (0.5 - w) * (0.5 - w)));
  o.t_begin = std::clamp(options.corner_clearance_px / side, base.t_begin, 0.3);
  o.t_end = 1.0 - o.t_begin;
  o.skip_begin = std::max(o.t_begin + 0.02, 0.5 - half_skip);
  o.skip_end = 1.0 - o.skip_begin;
  // Inside the thick frame the edge is isolated on both sides: search
  // symmetrically (the quiet zone, 0.125 wide, bounds the outer side).
  o.inner_depth = std::min(base.inner_depth, base.outer_depth);
  o.outer_depth = o.inner_depth;
  o.samples_per_px = options.samples_per_px;
  o.iterations = options.iterations;
  o.coarse_first = false;
  o.fixed_directions = options.fixed_directions;
  return o;
}

}  // namespace kerf
