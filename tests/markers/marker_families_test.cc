// The list of family names maps are checked against (server/core/
// marker_families.h, layer 0) against the detectors (layer 1): every listed
// name creates a detector, so a valid map is never refused for its family.
#include "server/core/marker_families.h"

#include <gtest/gtest.h>

#include "server/markers/marker_detector.h"

namespace kerf {
namespace {

TEST(MarkerFamilies, EveryListedFamilyHasADetector) {
  ASSERT_EQ(KnownMarkerFamilies().size(), 7u + 4u + 21u);
  for (const std::string& family : KnownMarkerFamilies()) {
    MarkerDetectorOptions options;
    options.family = family;
    std::unique_ptr<MarkerDetector> detector;
    const Status s = CreateMarkerDetector(options, &detector);
    EXPECT_TRUE(s.ok()) << family << ": " << s.message();
  }
  for (const char* unknown : {"", "stag-hd12", "qr-code", "apriltag-16h5", "aruco-8x8_50"}) {
    EXPECT_FALSE(IsKnownMarkerFamily(unknown)) << unknown;
    MarkerDetectorOptions options;
    options.family = unknown;
    std::unique_ptr<MarkerDetector> detector;
    EXPECT_FALSE(CreateMarkerDetector(options, &detector).ok()) << unknown;
  }
}

}  // namespace
}  // namespace kerf
