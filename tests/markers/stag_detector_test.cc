#include "server/markers/stag_detector.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

#include <opencv2/imgproc.hpp>
#include "server/markers/marker_detector.h"
#include "server/markers/stag_code_matcher.h"
#include "server/markers/stag_codebook.h"
#include "server/markers/stag_geometry.h"
#include "tests/markers/marker_render.h"

namespace kerf {
namespace {

using testing::PlacedMarker;

std::unique_ptr<MarkerDetector> MakeStag(const std::string& family = "stag-hd11") {
  MarkerDetectorOptions options;
  options.family = family;
  std::unique_ptr<MarkerDetector> detector;
  const Status status = CreateMarkerDetector(options, &detector);
  EXPECT_TRUE(status.ok()) << status.message();
  return detector;
}

const MarkerDetection* Find(const std::vector<MarkerDetection>& dets, int id) {
  for (const MarkerDetection& d : dets) {
    if (d.id == id) return &d;
  }
  return nullptr;
}

double CornerRms(const MarkerDetection& d, const std::array<Eigen::Vector2d, 4>& truth) {
  double sum = 0.0;
  for (int i = 0; i < 4; ++i) sum += (d.corners[i] - truth[i]).squaredNorm();
  return std::sqrt(sum / 4.0);
}

TEST(StagDetector, UnknownFamilyAndMissingCodebookAreClearErrors) {
  MarkerDetectorOptions options;
  options.family = "stag-hd12";
  std::unique_ptr<MarkerDetector> detector;
  Status status = CreateMarkerDetector(options, &detector);
  EXPECT_FALSE(status.ok());
  options.family = "stag-hd11";
  options.stag_codebook_path = "/nonexistent/folder";
  status = CreateMarkerDetector(options, &detector);
  EXPECT_FALSE(status.ok());
  EXPECT_NE(status.message().find("/nonexistent/folder"), std::string::npos) << status.message();
}

// An upright frontal marker: corner 0 must be the printed top-left.
TEST(StagDetector, UprightMarkerCornerOrderAndSubpixelAccuracy) {
  const Camera camera = testing::PinholeCamera1280();
  auto detector = MakeStag();
  ASSERT_TRUE(detector);
  for (double distance : {0.12, 0.3}) {
    PlacedMarker m{"stag-hd11", 1234, 0.02, testing::MarkerPoseAt(distance, 0.03, -0.02, 0, 0, 0)};
    const cv::Mat image = testing::RenderMarkers(camera, {m});
    const auto dets = detector->Detect(image);
    ASSERT_EQ(dets.size(), 1u) << "distance " << distance;
    EXPECT_EQ(dets[0].id, 1234);
    EXPECT_EQ(dets[0].family, "stag-hd11");
    const auto truth = testing::TrueCorners(camera, m);
    EXPECT_LT(truth[0].x(), truth[1].x());  // TL left of TR
    EXPECT_LT(truth[0].y(), truth[3].y());  // TL above BL
    EXPECT_LT(CornerRms(dets[0], truth), 0.1) << "distance " << distance;
  }
}

// Every rotation and many slants, sharp: right id, right corner 0, <= 0.1 px RMS.
TEST(StagDetector, RotationsAndSlantsOnSharpViews) {
  const Camera camera = testing::PinholeCamera1280();
  auto detector = MakeStag();
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> tilt(-0.7, 0.7), off(-0.4, 0.4), dist(0.1, 0.45);
  std::uniform_int_distribution<int> id(0, 22308);
  double sum_sq = 0.0;
  int n = 0, found = 0;
  for (int trial = 0; trial < 24; ++trial) {
    PlacedMarker m{"stag-hd11", id(rng), 0.02,
                   testing::MarkerPoseAt(dist(rng), off(rng), off(rng),
                                         trial * std::numbers::pi / 2 + 0.1 * tilt(rng), tilt(rng),
                                         tilt(rng))};
    const cv::Mat image = testing::RenderMarkers(camera, {m});
    const auto dets = detector->Detect(image);
    for (const auto& d : dets) EXPECT_EQ(d.id, m.id) << "wrong id";
    const MarkerDetection* d = Find(dets, m.id);
    if (!d) continue;
    ++found;
    const double rms = CornerRms(*d, testing::TrueCorners(camera, m));
    EXPECT_LT(rms, 0.3) << "trial " << trial;
    sum_sq += rms * rms;
    ++n;
  }
  EXPECT_GE(found, 23);
  EXPECT_LT(std::sqrt(sum_sq / std::max(1, n)), 0.1);
}

// A stripe of 12 touching tags at 8..60 cm through the RunCam lens (strong
// barrel distortion), blurred, noisy, with sawdust: most found, none wrong.
TEST(StagDetector, StripeThroughDistortedLensUnderBlurAndDust) {
  const Camera camera = testing::RunCamLikeCamera();
  auto detector = MakeStag();
  std::mt19937 rng(5);
  int visible = 0, found = 0, wrong = 0;
  for (double distance : {0.08, 0.2, 0.4, 0.6}) {
    std::vector<PlacedMarker> stripe;
    const Rigid3d T_camera_stripe = testing::MarkerPoseAt(distance, -0.1, 0.05, 0.05, 0.3, 0.2);
    for (int k = 0; k < 12; ++k) {
      Rigid3d T = T_camera_stripe;
      T.translation() += T_camera_stripe.linear() * Eigen::Vector3d((k - 5.5) * 0.025, 0, 0);
      stripe.push_back({"stag-hd11", 470 + k, 0.02, T});
    }
    const cv::Mat sharp = testing::RenderMarkers(camera, stripe, 90, distance < 0.1 ? 2 : 3);
    for (double blur : {0.0, 0.7}) {
      cv::Mat image = sharp.clone();
      testing::Degrade(&image, blur, 2.0, 150, &rng);
      const auto dets = detector->Detect(image);
      for (const auto& m : stripe) {
        const auto truth = testing::TrueCorners(camera, m);
        bool inside = true;
        for (const auto& c : truth) inside = inside && camera.InImage(c, 3.0);
        if (!inside) continue;
        ++visible;
        if (Find(dets, m.id)) ++found;
      }
      for (const auto& d : dets) {
        if (d.id < 470 || d.id >= 482) ++wrong;
      }
    }
  }
  EXPECT_EQ(wrong, 0);
  EXPECT_GT(visible, 40);
  EXPECT_GE(found, visible * 9 / 10) << found << " of " << visible;
}

// Through the RunCam lens edges are curved: with the camera model the lines
// are fitted where they are straight. Corners at the periphery, sharp views.
TEST(StagDetector, CameraModelStraightensEdgesUnderDistortion) {
  const Camera camera = testing::RunCamLikeCamera();
  auto plain = MakeStag();
  MarkerDetectorOptions options;
  options.camera = camera;
  std::unique_ptr<MarkerDetector> with_camera;
  ASSERT_TRUE(CreateMarkerDetector(options, &with_camera).ok());
  double sq_plain = 0.0, sq_camera = 0.0;
  int n = 0;
  for (int k = 0; k < 6; ++k) {
    PlacedMarker m{"stag-hd11", 900 + k, 0.02,
                   testing::MarkerPoseAt(0.1 + 0.03 * k, k % 2 ? 0.7 : -0.7, k % 3 ? 0.35 : -0.3,
                                         0.5 * k, 0.3, -0.2)};
    const cv::Mat image = testing::RenderMarkers(camera, {m}, 100, 3);
    const auto truth = testing::TrueCorners(camera, m);
    const auto a = plain->Detect(image);
    const auto b = with_camera->Detect(image);
    ASSERT_EQ(a.size(), 1u);
    ASSERT_EQ(b.size(), 1u);
    ASSERT_EQ(b[0].id, m.id);
    sq_plain += std::pow(CornerRms(a[0], truth), 2);
    sq_camera += std::pow(CornerRms(b[0], truth), 2);
    ++n;
    // A view into the image (ROI) must give the same corners.
    const auto roi = with_camera->DetectInRegions(image, RegionsAroundQuads({truth}, image.size()));
    ASSERT_EQ(roi.size(), 1u);
    for (int i = 0; i < 4; ++i) EXPECT_LT((roi[0].corners[i] - b[0].corners[i]).norm(), 1e-6);
  }
  const double rms_plain = std::sqrt(sq_plain / n), rms_camera = std::sqrt(sq_camera / n);
  std::printf("corner RMS through the RunCam lens: plain %.3f px, with camera %.3f px\n", rms_plain,
              rms_camera);
  EXPECT_LT(rms_camera, 0.1);
  EXPECT_LT(rms_camera, rms_plain);
}

// Fake STags with random 48-bit codes (black square, white disc, dots; no
// codebook entry intended), blurred: the decoder must refuse them (a random
// code is within 5 bits of some HD11 entry with probability ~6e-4, and the
// margin and soft-decision rules must not raise that).
TEST(StagDetector, RefusesFakeMarkersWithRandomCodes) {
  auto detector = MakeStag();
  std::mt19937_64 rng(7);
  int fakes = 0, accepted = 0;
  for (int img = 0; img < 12; ++img) {
    constexpr int S = 2;  // drawn at 2x, area-downsampled
    cv::Mat big(720 * S, 1280 * S, CV_8UC1, cv::Scalar(110));
    for (int k = 0; k < 24; ++k) {
      const double side = (18 + static_cast<double>(rng() % 60)) * S;
      const double x = static_cast<double>(rng() % 1100) * S + side;
      const double y = static_cast<double>(rng() % 560) * S + side;
      if (x + 1.3 * side >= big.cols || y + 1.3 * side >= big.rows) continue;
      const uint64_t code = rng() & kStagCodeMask;
      cv::rectangle(big, cv::Rect2d(x - 0.125 * side, y - 0.125 * side, 1.25 * side, 1.25 * side),
                    cv::Scalar(250), cv::FILLED);
      cv::rectangle(big, cv::Rect2d(x, y, side, side), cv::Scalar(10), cv::FILLED);
      cv::circle(big, cv::Point2d(x + 0.5 * side, y + 0.5 * side), static_cast<int>(0.4 * side),
                 cv::Scalar(250), cv::FILLED, cv::LINE_AA);
      for (int b = 0; b < kStagNumBits; ++b) {
        if (((code >> b) & 1) == 0) continue;
        const auto c = StagDotCentre(b);
        cv::circle(big, cv::Point2d(x + c[0] * side, y + c[1] * side),
                   static_cast<int>(std::lround(0.044 * side)), cv::Scalar(10), cv::FILLED,
                   cv::LINE_AA);
      }
      ++fakes;
    }
    cv::Mat image;
    cv::resize(big, image, cv::Size(1280, 720), 0, 0, cv::INTER_AREA);
    cv::GaussianBlur(image, image, cv::Size(), 0.4 + 0.05 * img);
    accepted += static_cast<int>(detector->Detect(image).size());
  }
  EXPECT_GT(fakes, 200);
  EXPECT_EQ(accepted, 0) << "of " << fakes << " fakes";
}

// Draws an STag of `code` (upright) with its black square at (x, y), `side`
// pixels wide, over a grey background; 4x supersampled.
cv::Mat DrawStagCode(uint64_t code, double x, double y, double side) {
  constexpr int S = 4;
  cv::Mat big(240 * S, 320 * S, CV_8UC1, cv::Scalar(110));
  x *= S;
  y *= S;
  side *= S;
  cv::rectangle(big, cv::Rect2d(x - 0.125 * side, y - 0.125 * side, 1.25 * side, 1.25 * side),
                cv::Scalar(250), cv::FILLED);
  cv::rectangle(big, cv::Rect2d(x, y, side, side), cv::Scalar(10), cv::FILLED);
  cv::circle(big, cv::Point2d(x + 0.5 * side, y + 0.5 * side), static_cast<int>(0.4 * side),
             cv::Scalar(250), cv::FILLED, cv::LINE_AA);
  for (int b = 0; b < kStagNumBits; ++b) {
    if (((code >> b) & 1) == 0) continue;
    const auto c = StagDotCentre(b);
    cv::circle(big, cv::Point2d(x + c[0] * side, y + c[1] * side),
               static_cast<int>(std::lround(0.044 * side)), cv::Scalar(10), cv::FILLED,
               cv::LINE_AA);
  }
  cv::Mat image;
  cv::resize(big, image, cv::Size(320, 240), 0, 0, cv::INTER_AREA);
  return image;
}

// The default corrects at most 4 bits of HD11 (one below the code's
// guarantee: 5 gave wrong ids on workshop sequences); 5 when asked for.
// Printed codes with exactly k flipped dots, sharp and large (no read errors).
TEST(StagDetector, CorrectsFourBitsByDefaultFiveWhenAsked) {
  const StagCodebook* codebook = nullptr;
  ASSERT_TRUE(GetDefaultStagCodebook(11, &codebook).ok());
  const StagCodeMatcher matcher(*codebook);
  MarkerDetectorOptions five;
  five.stag_max_hamming = 5;
  std::unique_ptr<StagDetector> by_default, up_to_five;
  ASSERT_TRUE(StagDetector::Create(MarkerDetectorOptions(), &by_default).ok());
  ASSERT_TRUE(StagDetector::Create(five, &up_to_five).ok());
  std::mt19937 rng(11);
  int tested[6] = {0, 0, 0, 0, 0, 0};
  for (int trial = 0; trial < 200 && (tested[4] < 3 || tested[5] < 3); ++trial) {
    const int id = static_cast<int>(rng() % codebook->codes.size());
    const int k = 4 + static_cast<int>(trial % 2);
    uint64_t code = codebook->codes[id];
    std::vector<int> bits(kStagNumBits);
    for (int b = 0; b < kStagNumBits; ++b) bits[b] = b;
    std::shuffle(bits.begin(), bits.end(), rng);
    for (int j = 0; j < k; ++j) code ^= uint64_t{1} << bits[j];
    // Only codes the margin rule accepts (runner-up >= k + 3 bits away).
    const StagCodeMatch m = matcher.MatchBruteForce(code);
    if (m.id != id || m.distance != k || m.runner_up < k + 3) continue;
    ++tested[k];
    const cv::Mat image = DrawStagCode(code, 120, 70, 80);
    const auto d4 = by_default->Detect(image);
    const auto d5 = up_to_five->Detect(image);
    if (k == 4) {
      ASSERT_EQ(d4.size(), 1u) << "id " << id;
      EXPECT_EQ(d4[0].id, id);
      EXPECT_EQ(d4[0].hamming, 4);
    } else {
      EXPECT_TRUE(d4.empty()) << "5 errors accepted by default, id " << id;
      ASSERT_EQ(d5.size(), 1u) << "id " << id;
      EXPECT_EQ(d5[0].id, id);
      EXPECT_EQ(d5[0].hamming, 5);
    }
  }
  EXPECT_GE(tested[4], 3);
  EXPECT_GE(tested[5], 3);
}

// Tags under 12 px get one corrected bit less: a code with 4 flipped dots
// at 11.5 px is refused by default (limit 3 there), read with
// stag_max_hamming = 5 (limit 4 there: most), and read by default at 60 px. Only
// ids whose clean 11.5 px rendering reads without errors count.
TEST(StagDetector, SmallTagsGetOneCorrectedBitLess) {
  const StagCodebook* codebook = nullptr;
  ASSERT_TRUE(GetDefaultStagCodebook(11, &codebook).ok());
  const StagCodeMatcher matcher(*codebook);
  MarkerDetectorOptions five;
  five.stag_max_hamming = 5;
  std::unique_ptr<StagDetector> detector, up_to_five;
  ASSERT_TRUE(StagDetector::Create(MarkerDetectorOptions(), &detector).ok());
  ASSERT_TRUE(StagDetector::Create(five, &up_to_five).ok());
  std::mt19937 rng(13);
  int n = 0, small5_found = 0;
  for (int trial = 0; trial < 400 && n < 6; ++trial) {
    const int id = static_cast<int>(rng() % codebook->codes.size());
    const auto clean = detector->Detect(DrawStagCode(codebook->codes[id], 150, 110, 11.5));
    if (clean.size() != 1 || clean[0].id != id || clean[0].hamming != 0) continue;
    uint64_t code = codebook->codes[id];
    for (int j = 0; j < 4; ++j) code ^= uint64_t{1} << (rng() % kStagNumBits);
    const StagCodeMatch m = matcher.MatchBruteForce(code);
    if (m.id != id || m.distance != 4 || m.runner_up < 7) continue;
    ++n;
    const cv::Mat small = DrawStagCode(code, 150, 110, 11.5);
    EXPECT_TRUE(detector->Detect(small).empty()) << "id " << id;
    for (const auto& d : up_to_five->Detect(small)) {
      EXPECT_EQ(d.id, id) << "wrong id";
      ++small5_found;
    }
    const auto large = detector->Detect(DrawStagCode(code, 130, 80, 60));
    ASSERT_EQ(large.size(), 1u) << "id " << id;
    EXPECT_EQ(large[0].id, id);
  }
  EXPECT_EQ(n, 6);
  // Flipped dots also disturb their neighbours' reads at this size: most,
  // not all, stay within 4 bits.
  EXPECT_GE(small5_found, n / 2);
}

// A true fisheye (Kannala-Brandt, ~120 degrees): tags across the view.
TEST(StagDetector, FisheyeLensWithCameraModel) {
  const Camera camera = testing::FisheyeCamera1280();
  MarkerDetectorOptions options;
  options.camera = camera;
  std::unique_ptr<MarkerDetector> detector;
  ASSERT_TRUE(CreateMarkerDetector(options, &detector).ok());
  double sq = 0.0;
  int n = 0;
  for (int k = 0; k < 5; ++k) {
    PlacedMarker m{"stag-hd11", 2000 + k, 0.02,
                   testing::MarkerPoseAt(0.1 + 0.02 * k, -0.8 + 0.4 * k, 0.2, 0.4 * k, 0.3, 0.2)};
    const auto dets = detector->Detect(testing::RenderMarkers(camera, {m}, 100, 3));
    ASSERT_EQ(dets.size(), 1u) << "k " << k;
    EXPECT_EQ(dets[0].id, m.id);
    sq += std::pow(CornerRms(dets[0], testing::TrueCorners(camera, m)), 2);
    ++n;
  }
  EXPECT_LT(std::sqrt(sq / n), 0.1);
}

TEST(StagDetector, NoDetectionsOnNoiseOrEmptyImages) {
  auto detector = MakeStag();
  std::mt19937 rng(9);
  cv::Mat noise(720, 1280, CV_8UC1);
  cv::randu(noise, 0, 255);
  EXPECT_TRUE(detector->Detect(noise).empty());
  EXPECT_TRUE(detector->Detect(cv::Mat()).empty());
  EXPECT_TRUE(detector->Detect(cv::Mat(4, 4, CV_8UC1, cv::Scalar(0))).empty());
  EXPECT_TRUE(detector->Detect(cv::Mat(720, 1280, CV_8UC1, cv::Scalar(128))).empty());
}

// Candidates centred inside an accepted marker (its code blobs, the disc's
// outline) are skipped before refinement; touching neighbours on a stripe
// are not inside each other, so every tag is still found, exactly.
TEST(StagDetector, SkipsBlobsInsideAcceptedMarkersButFindsNeighbours) {
  const Camera camera = testing::PinholeCamera1280();
  MarkerDetectorOptions options;
  std::unique_ptr<StagDetector> detector;
  ASSERT_TRUE(StagDetector::Create(options, &detector).ok());
  std::vector<PlacedMarker> stripe;
  const Rigid3d T_stripe = testing::MarkerPoseAt(0.15, 0.0, 0.0, 0.1, 0.3, 0.1);
  for (int k = 0; k < 6; ++k) {
    Rigid3d T = T_stripe;
    T.translation() += T_stripe.linear() * Eigen::Vector3d((k - 2.5) * 0.025, 0, 0);
    stripe.push_back({"stag-hd11", 300 + k, 0.02, T});
  }
  const cv::Mat image = testing::RenderMarkers(camera, stripe, 90, 3);
  const auto dets = detector->Detect(image);
  ASSERT_EQ(dets.size(), stripe.size());
  for (const auto& m : stripe) {
    const MarkerDetection* d = Find(dets, m.id);
    ASSERT_TRUE(d) << m.id;
    EXPECT_LT(CornerRms(*d, testing::TrueCorners(camera, m)), 0.15) << m.id;
  }
  const StagDetector::Counts& counts = detector->last_counts();
  EXPECT_GT(counts.skipped_inside, 0) << "inner blobs not skipped";
  EXPECT_LE(counts.refined + counts.skipped_inside, counts.candidates);
}

TEST(StagDetector, RegionsFindTheSameMarkers) {
  const Camera camera = testing::PinholeCamera1280();
  auto detector = MakeStag();
  std::vector<PlacedMarker> markers;
  for (int k = 0; k < 4; ++k) {
    markers.push_back(
        {"stag-hd11", 100 + k, 0.02,
         testing::MarkerPoseAt(0.25, -0.3 + 0.2 * k, 0.1 * k - 0.15, 0.3 * k, 0.2, 0)});
  }
  const cv::Mat image = testing::RenderMarkers(camera, markers);
  const auto full = detector->Detect(image);
  ASSERT_EQ(full.size(), 4u);
  std::vector<std::array<Eigen::Vector2d, 4>> predicted;
  for (int k = 0; k < 3; ++k) {
    auto q = testing::TrueCorners(camera, markers[k]);
    for (auto& c : q) c += Eigen::Vector2d(3.0, -2.0);  // the prediction is a bit off
    predicted.push_back(q);
  }
  const auto roi = detector->DetectInRegions(image, RegionsAroundQuads(predicted, image.size()));
  ASSERT_EQ(roi.size(), 3u);
  for (const auto& d : roi) {
    const MarkerDetection* f = Find(full, d.id);
    ASSERT_TRUE(f);
    for (int i = 0; i < 4; ++i) EXPECT_LT((f->corners[i] - d.corners[i]).norm(), 1e-6);
  }
}

TEST(StagDetector, OtherLibrariesDecode) {
  const Camera camera = testing::PinholeCamera1280();
  for (const char* family : {"stag-hd13", "stag-hd17", "stag-hd23"}) {
    auto detector = MakeStag(family);
    ASSERT_TRUE(detector);
    PlacedMarker m{family, 3, 0.02, testing::MarkerPoseAt(0.2, 0.0, 0.0, 2.0, 0.3, 0.1)};
    const auto dets = detector->Detect(testing::RenderMarkers(camera, {m}));
    ASSERT_EQ(dets.size(), 1u) << family;
    EXPECT_EQ(dets[0].id, 3) << family;
  }
}

}  // namespace
}  // namespace kerf
