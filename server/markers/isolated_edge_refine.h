// A second, unbiased edge-line fit for decoded STag markers.
//
// RefineQuadCorners locates each edge point as the centroid of the intensity
// gradient across the side. Under blur that centroid is pulled by any nearby
// edge of the opposite sign: STag's white disc comes within 0.10 of the
// square's side at the middle of each side, and its edge pushed the detected
// sides outward. On the independent slow sweep detected quads were 0.14 %
// too large (0.053 px on tags under 20 px, 0.012 px on 40-60 px tags; more
// with blur), and every map came out 0.15 % too small (the BA fixes the tag
// size, so too-large tags mean too-close cameras; docs/benchmarks/markers.md
// "Scale bias"). Where the black frame is thick - near the corners, outside
// the disc - the edge is isolated: the profiles there cross 50 % within
// 0.004 px of the true edge on the same frames.
//
// So once a candidate is decoded (its corners are already good), its sides
// are fitted again from those stretches only: edge points where the frame is
// at least `min_frame_px` (and 0.2 of the side) thick and at least
// `corner_clearance_px` from a corner, denser along the side, symmetric
// search, fine steps.
#pragma once

#include "server/markers/quad_refine.h"

namespace kerf {

struct IsolatedEdgeOptions {
  double min_frame_px = 3.0;        // black frame between the edge and the disc
  double min_frame_fraction = 0.2;  // ... and at least this fraction of the side
  double corner_clearance_px = 2.0;
  double samples_per_px = 2.5;
  int iterations = 2;
  // Only the sides' offsets are refit: the disc pulls a side outward
  // symmetrically about its middle, and its direction is known better from
  // the first fit over the whole side (sharp-view corner RMS: 0.095 px with
  // fixed directions, 0.116 px refitting them from the thick stretches).
  bool fixed_directions = true;
};

// How much of the isolated fit to take, from the first fit's gradient
// spread (QuadEdges::gradient_spread_px): 0 on sharp views (spread <= 0.40
// px: sharp renders give 0.31-0.41, where the disc does not reach the edge
// and the full side's edge points are less noisy), 1 from 0.50 px (the
// independent slow sweep: 0.44-0.79, median 0.54), linear between.
double IsolatedEdgeWeight(double gradient_spread_px);

// The edge-line fit options for a decoded STag marker of side `side_px`,
// derived from the candidate refinement's `base`.
QuadRefineOptions StagIsolatedEdgeOptions(const QuadRefineOptions& base, double side_px,
                                          const IsolatedEdgeOptions& options = {});

}  // namespace kerf
