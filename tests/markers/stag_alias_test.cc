// TSLAM's decoder took the first codebook entry within 7 bits, so rotated
// tags were read as other ids; its real maps hold such aliases (stag.md).
// Kerf takes the best match over all ids x rotations with a margin: render
// the true tag of each pair in every rotation and prove it reads as itself.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>

#include "server/markers/marker_detector.h"
#include "server/markers/stag_code_matcher.h"
#include "tests/markers/marker_render.h"
#include "tests/support/test_env.h"

namespace kerf {
namespace {

struct AliasPair {
  int true_id;
  int tslam_id;
};
constexpr AliasPair kPairs[] = {{575, 11615}, {439, 975}, {776, 4520}, {136, 2424}, {987, 6463}};

// Why TSLAM failed: each alias is within TSLAM's 7-bit window of a rotation
// of the true code, and the pair is far closer than the library's HD 11.
TEST(StagAlias, PairsAreCloseAcrossRotations) {
  const StagCodebook* cb = nullptr;
  ASSERT_TRUE(GetDefaultStagCodebook(11, &cb).ok());
  for (const AliasPair& p : kPairs) {
    int closest = 48;
    for (int r = 0; r < 4; ++r) {
      closest = std::min(closest, StagHammingDistance(RotateStagCode(cb->codes[p.true_id], r),
                                                      cb->codes[p.tslam_id]));
    }
    EXPECT_LE(closest, 7) << p.true_id << " vs " << p.tslam_id;
  }
}

// The alias ids really are in TSLAM's real maps (the data the test is about).
TEST(StagAlias, AliasIdsOccurInTslamRealMaps) {
  const std::filesystem::path dir = testing::SharedDataDir() / "tslam-scans" / "real";
  ASSERT_TRUE(std::filesystem::is_directory(dir)) << dir;
  std::string all;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    std::ifstream in(entry.path());
    std::stringstream ss;
    ss << in.rdbuf();
    all += ss.str();
  }
  int present = 0;
  for (const AliasPair& p : kPairs) {
    if (all.find("id:" + std::to_string(p.tslam_id) + ",") != std::string::npos) ++present;
  }
  EXPECT_GE(present, 3);
}

TEST(StagAlias, KerfReadsEachTrueTagAsItselfInEveryRotation) {
  MarkerDetectorOptions options;
  options.family = "stag-hd11";
  std::unique_ptr<MarkerDetector> detector;
  ASSERT_TRUE(CreateMarkerDetector(options, &detector).ok());
  const Camera camera = testing::PinholeCamera1280();
  int views = 0;
  for (const AliasPair& p : kPairs) {
    for (int id : {p.true_id, p.tslam_id}) {
      for (int r = 0; r < 4; ++r) {
        for (double distance : {0.2}) {
          const double roll = r * std::numbers::pi / 2 + 0.05;
          testing::PlacedMarker m{"stag-hd11", id, 0.02,
                                  testing::MarkerPoseAt(distance, 0.05, 0.02, roll, 0.35, -0.2)};
          const auto dets = detector->Detect(testing::RenderMarkers(camera, {m}, 120, 3));
          ASSERT_EQ(dets.size(), 1u) << "id " << id << " rotation " << r << " at " << distance;
          EXPECT_EQ(dets[0].id, id) << "rotation " << r << " at " << distance;
          EXPECT_EQ(dets[0].hamming, 0);
          // Corner 0 must be the printed top-left, whatever the rotation.
          const auto truth = testing::TrueCorners(camera, m);
          EXPECT_LT((dets[0].corners[0] - truth[0]).norm(), 0.5);
          ++views;
        }
      }
    }
  }
  EXPECT_EQ(views, 40);
}

}  // namespace
}  // namespace kerf
