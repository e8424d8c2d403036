// Issue 20, item 3: a tag partly hidden by a chip or the tool head (2-5 % of
// its area, geometry known) is either found with correct corners or not
// reported at all; never with a corner pixels off.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <opencv2/imgproc.hpp>
#include <random>

#include "server/markers/marker_detector.h"
#include "tests/markers/marker_render.h"

namespace kerf {
namespace {

struct OcclusionCounts {
  int occluded = 0;  // occluded tags rendered
  int found = 0;     // of which reported
  int wrong = 0;     // of which reported with a corner > 1 px off
  double worst_px = 0.0;
  int clean_found = 0, clean = 0;  // unoccluded neighbours
};

// A stripe of 5 tags; the middle one gets an elliptic occluder of `area`
// (fraction of the tag's square) at a corner or a side, bright (a chip) or
// dark (the tool head). Returns what the detector made of it.
OcclusionCounts RunOccluded(MarkerDetector* detector, const Camera& camera, double side_px,
                            double blur, uint32_t seed) {
  OcclusionCounts counts;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int trial = 0; trial < 16; ++trial) {
    std::vector<testing::PlacedMarker> markers;
    const Rigid3d T_stripe = testing::MarkerPoseAt(
        camera.fx() * 0.02 / side_px, 0.05 * (u(rng) - 0.5), 0.05 * (u(rng) - 0.5),
        0.3 * (u(rng) - 0.5), 0.4 * (u(rng) - 0.5), 0.4 * (u(rng) - 0.5));
    for (int k = 0; k < 5; ++k) {
      Rigid3d T = T_stripe;
      T.translation() += T_stripe.linear() * Eigen::Vector3d((k - 2) * 1.25 * 0.02, 0, 0);
      markers.push_back({"stag-hd11", 300 + 5 * trial + k, 0.02, T});
    }
    cv::Mat image = testing::RenderMarkers(camera, markers, 120, 3);
    const auto truth = testing::TrueCorners(camera, markers[2]);
    // The occluder: an ellipse of 2-5 % of the square's area, centred on a
    // corner (or the middle of a side) of the middle tag, pushed in or out.
    const double area = (0.02 + 0.03 * u(rng)) * side_px * side_px;
    const double aspect = 0.4 + 0.6 * u(rng);
    const double ry = std::sqrt(area / (M_PI * aspect)), rx = aspect * ry;
    const int where = trial % 8;  // 0..3 corners, 4..7 side middles
    Eigen::Vector2d centre =
        where < 4 ? truth[where] : 0.5 * (truth[where - 4] + truth[(where - 3) % 4]);
    const Eigen::Vector2d mid = 0.25 * (truth[0] + truth[1] + truth[2] + truth[3]);
    centre += (mid - centre).normalized() * (u(rng) - 0.3) * ry;
    const double grey = trial % 2 ? 60.0 + 40.0 * u(rng) : 150.0 + 60.0 * u(rng);
    cv::ellipse(image, cv::Point2d(centre.x(), centre.y()), cv::Size2d(rx, ry), 180.0 * u(rng), 0,
                360, cv::Scalar(grey), cv::FILLED, cv::LINE_AA);
    testing::Degrade(&image, blur, 2.0, 0, &rng);
    ++counts.occluded;
    for (const MarkerDetection& d : detector->Detect(image)) {
      if (d.id == markers[2].id) {
        ++counts.found;
        double worst = 0.0;
        for (int c = 0; c < 4; ++c) worst = std::max(worst, (d.corners[c] - truth[c]).norm());
        counts.worst_px = std::max(counts.worst_px, worst);
        if (worst > 1.0) {
          ++counts.wrong;
        }
      } else if (d.id == markers[1].id || d.id == markers[3].id) {
        ++counts.clean_found;
      }
    }
    counts.clean += 2;
  }
  return counts;
}

TEST(OccludedTags, NeverReportedWithACornerOff) {
  const Camera camera = testing::PinholeCamera1280();
  MarkerDetectorOptions options;
  options.family = "stag-hd11";
  std::unique_ptr<MarkerDetector> detector;
  ASSERT_TRUE(CreateMarkerDetector(options, &detector).ok());
  for (double side_px : {25.0, 40.0, 70.0}) {
    for (double blur : {0.0, 0.8}) {
      const OcclusionCounts c = RunOccluded(detector.get(), camera, side_px, blur, 11);
      SCOPED_TRACE(::testing::Message()
                   << side_px << " px, blur " << blur << ": occluded found " << c.found << "/"
                   << c.occluded << ", wrong " << c.wrong << " (worst " << c.worst_px
                   << " px), neighbours " << c.clean_found << "/" << c.clean);
      std::printf(
          "%.0f px blur %.1f: occluded found %d/%d wrong %d worst %.2f px, neighbours %d/%d\n",
          side_px, blur, c.found, c.occluded, c.wrong, c.worst_px, c.clean_found, c.clean);
      EXPECT_EQ(c.wrong, 0);
      EXPECT_GE(c.clean_found, c.clean * 9 / 10);  // the neighbours are unharmed
    }
  }
}

TEST(OccludedTags, WithoutTheCheckTheSymptomShows) {
  // The symptom the issue reports, kept visible: with the corner check off
  // some occluded tags come back with a corner 1.5-6 px off.
  const Camera camera = testing::PinholeCamera1280();
  MarkerDetectorOptions options;
  options.family = "stag-hd11";
  options.drop_occluded_corners = false;
  std::unique_ptr<MarkerDetector> detector;
  ASSERT_TRUE(CreateMarkerDetector(options, &detector).ok());
  const OcclusionCounts c = RunOccluded(detector.get(), camera, 70.0, 0.0, 11);
  EXPECT_GE(c.wrong, 1);
  EXPECT_GT(c.worst_px, 3.0);
}

}  // namespace
}  // namespace kerf
