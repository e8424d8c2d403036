// AprilTag (libapriltag) and ArUco (OpenCV) through MarkerDetector, against
// rendered ground truth: ids, Kerf's corner order and pixel convention.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

#include "server/markers/marker_detector.h"
#include "tests/markers/marker_render.h"

namespace kerf {
namespace {

std::unique_ptr<MarkerDetector> Make(const std::string& family,
                                     const std::string& refinement = "") {
  MarkerDetectorOptions options;
  options.family = family;
  if (!refinement.empty()) options.aruco_corner_refinement = refinement;
  std::unique_ptr<MarkerDetector> detector;
  const Status status = CreateMarkerDetector(options, &detector);
  EXPECT_TRUE(status.ok()) << status.message();
  return detector;
}

// Corner RMS of the one detection of `id` (or -1 when it was not found
// exactly once with the right id).
double DetectRms(MarkerDetector* detector, const Camera& camera, const testing::PlacedMarker& m) {
  const auto dets = detector->Detect(testing::RenderMarkers(camera, {m}, 128, 4));
  if (dets.size() != 1 || dets[0].id != m.id) return -1.0;
  const auto truth = testing::TrueCorners(camera, m);
  double sum = 0.0;
  for (int i = 0; i < 4; ++i) sum += (dets[0].corners[i] - truth[i]).squaredNorm();
  return std::sqrt(sum / 4.0);
}

TEST(AprilTag, UprightAndRotatedTagsInKerfCornerOrderAndPixelConvention) {
  const Camera camera = testing::PinholeCamera1280();
  for (const char* family : {"apriltag-36h11", "apriltag-standard41h12", "apriltag-standard52h13",
                             "apriltag-circle49h12"}) {
    auto detector = Make(family);
    ASSERT_TRUE(detector) << family;
    for (int r = 0; r < 4; ++r) {
      testing::PlacedMarker m{
          family, 17 + r, 0.02,
          testing::MarkerPoseAt(0.2, 0.02, -0.03, r * std::numbers::pi / 2, 0.2, -0.1)};
      const double rms = DetectRms(detector.get(), camera, m);
      EXPECT_GE(rms, 0.0) << family << " rotation " << r << " not found";
      EXPECT_LT(rms, 0.35) << family << " rotation " << r;
    }
  }
}

TEST(AprilTag, BadFamilyIsAnError) {
  MarkerDetectorOptions options;
  options.family = "apriltag-16h5";
  std::unique_ptr<MarkerDetector> detector;
  const Status status = CreateMarkerDetector(options, &detector);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("apriltag-16h5"), std::string::npos);
}

TEST(Aruco, DictionariesInKerfCornerOrder) {
  const Camera camera = testing::PinholeCamera1280();
  for (const char* family : {"aruco-4x4_1000", "aruco-6x6_250", "aruco-original"}) {
    auto detector = Make(family);
    ASSERT_TRUE(detector);
    for (int r = 0; r < 4; ++r) {
      testing::PlacedMarker m{
          family, 5 + r, 0.02,
          testing::MarkerPoseAt(0.2, -0.05, 0.04, r * std::numbers::pi / 2, -0.2, 0.3)};
      const double rms = DetectRms(detector.get(), camera, m);
      EXPECT_GE(rms, 0.0) << family << " rotation " << r << " not found";
      EXPECT_LT(rms, 0.35) << family << " rotation " << r;
    }
  }
  MarkerDetectorOptions options;
  options.family = "aruco-4x4_1000";
  options.aruco_corner_refinement = "magic";
  std::unique_ptr<MarkerDetector> detector;
  EXPECT_FALSE(CreateMarkerDetector(options, &detector).ok());
}

// The measurement behind the default refinement (printed; the chosen one is
// asserted to be the best within noise).
TEST(Aruco, CornerRefinementMethodsMeasured) {
  const Camera camera = testing::PinholeCamera1280();
  double best_rms = 1e9;
  std::string best;
  double default_rms = 0.0;
  for (const char* method : {"none", "subpix", "contour", "apriltag", "lines"}) {
    auto detector = Make("aruco-4x4_1000", method);
    double sum = 0.0;
    int n = 0;
    for (int k = 0; k < 8; ++k) {
      testing::PlacedMarker m{
          "aruco-4x4_1000", 40 + k, 0.02,
          testing::MarkerPoseAt(0.12 + 0.05 * k, 0.1 * (k % 3) - 0.1, 0.05, 0.4 * k, 0.3, -0.2)};
      const double rms = DetectRms(detector.get(), camera, m);
      if (rms < 0) continue;
      sum += rms * rms;
      ++n;
    }
    const double rms = n ? std::sqrt(sum / n) : 1e9;
    std::printf("aruco refinement %-9s found %d/8 corner RMS %.3f px\n", method, n, rms);
    if (rms < best_rms) {
      best_rms = rms;
      best = method;
    }
    if (std::string(method) == MarkerDetectorOptions().aruco_corner_refinement) default_rms = rms;
  }
  EXPECT_LE(default_rms, best_rms + 0.03) << "best is " << best;
}

}  // namespace
}  // namespace kerf
