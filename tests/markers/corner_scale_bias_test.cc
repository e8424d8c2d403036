// Issue 20, item 1: detected quads must not grow with blur. Under blur the
// gradient-centroid edge locator was pulled outward by STag's white disc
// (0.1 inside the square at mid-side): quads came out 0.5-1.5 % too large on
// blurred stripe tags with paper around them, and maps as much too small.
// The isolated-edge refit (isolated_edge_refine.h) removes it.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>

#include "server/markers/marker_detector.h"
#include "tests/markers/marker_render.h"

namespace kerf {
namespace {

struct SizeError {
  double outward_px = 0.0;  // mean outward corner shift
  double relative = 0.0;    // mean relative size error of the quads
  int found = 0;
};

// A stripe of 7 touching tags on white paper (the stripe's margin), seen from
// a few poses, blurred; the middle 5 measured.
SizeError MeasureSizeError(MarkerDetector* detector, double side_px, double blur) {
  const Camera camera = testing::PinholeCamera1280();
  SizeError e;
  std::mt19937 rng(7);
  for (int pose = 0; pose < 3; ++pose) {
    std::vector<testing::PlacedMarker> markers;
    const Rigid3d T_stripe = testing::MarkerPoseAt(camera.fx() * 0.02 / side_px, 0.01 * pose, -0.02,
                                                   0.03 + 0.2 * pose, 0.2, 0.1 - 0.1 * pose);
    for (int k = 0; k < 7; ++k) {
      Rigid3d T = T_stripe;
      T.translation() += T_stripe.linear() * Eigen::Vector3d((k - 3) * 1.25 * 0.02, 0, 0);
      markers.push_back({"stag-hd11", 470 + k, 0.02, T});
    }
    cv::Mat image = testing::RenderMarkers(camera, markers, 235, 4);
    testing::Degrade(&image, blur, 2.0, 0, &rng);
    for (const MarkerDetection& d : detector->Detect(image)) {
      for (int k = 1; k < 6; ++k) {
        if (d.id != markers[k].id) continue;
        const auto truth = testing::TrueCorners(camera, markers[k]);
        const Eigen::Vector2d gc = 0.25 * (truth[0] + truth[1] + truth[2] + truth[3]);
        const Eigen::Vector2d dc =
            0.25 * (d.corners[0] + d.corners[1] + d.corners[2] + d.corners[3]);
        double num = 0.0, den = 0.0;
        for (int c = 0; c < 4; ++c) {
          e.outward_px += (d.corners[c] - truth[c]).dot((truth[c] - gc).normalized()) / 4;
          num += (d.corners[c] - dc).dot(truth[c] - gc);
          den += (truth[c] - gc).squaredNorm();
        }
        e.relative += num / den - 1.0;
        ++e.found;
      }
    }
  }
  if (e.found > 0) {
    e.outward_px /= e.found;
    e.relative /= e.found;
  }
  return e;
}

TEST(CornerScaleBias, BlurredStripeTagsKeepTheirSize) {
  MarkerDetectorOptions options;
  options.family = "stag-hd11";
  std::unique_ptr<MarkerDetector> detector;
  ASSERT_TRUE(CreateMarkerDetector(options, &detector).ok());
  // Before the refit (isolated_edge_refinement = false): +0.08 px / +0.46 %
  // at 24 px and blur 1.0, +0.15 px / +0.66 % at 32 px and blur 1.5.
  struct Case {
    double side_px, blur;
  };
  for (const Case& c : {Case{24, 1.0}, Case{32, 1.0}, Case{32, 1.5}, Case{48, 1.5}}) {
    const SizeError e = MeasureSizeError(detector.get(), c.side_px, c.blur);
    SCOPED_TRACE(::testing::Message()
                 << c.side_px << " px, blur " << c.blur << ": outward " << e.outward_px
                 << " px, size " << 1e6 * e.relative << " ppm, " << e.found << " tags");
    ASSERT_GE(e.found, 12);
    EXPECT_LT(std::abs(e.outward_px), 0.03);
    EXPECT_LT(std::abs(e.relative), 0.0015);
  }
}

TEST(CornerScaleBias, WithoutTheRefitTheBiasShows) {
  // The symptom, kept visible: the first fit alone grows blurred quads.
  MarkerDetectorOptions options;
  options.family = "stag-hd11";
  options.isolated_edge_refinement = false;
  std::unique_ptr<MarkerDetector> detector;
  ASSERT_TRUE(CreateMarkerDetector(options, &detector).ok());
  const SizeError e = MeasureSizeError(detector.get(), 32, 1.5);
  ASSERT_GE(e.found, 12);
  EXPECT_GT(e.outward_px, 0.05);
}

}  // namespace
}  // namespace kerf
