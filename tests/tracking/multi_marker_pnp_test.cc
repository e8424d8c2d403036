#include "server/tracking/multi_marker_pnp.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "tests/tracking/tool_sequence.h"

namespace kerf {
namespace {

using testing::RunCamLikeCamera;
using testing::SimulateToolSequence;
using testing::SyntheticBeamMap;
using testing::ToolFrame;
using testing::ToolSequenceOptions;

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

double PositionErrorMm(const Rigid3d& a, const Rigid3d& b) {
  return 1000.0 * (a.translation() - b.translation()).norm();
}
double RotationErrorDeg(const Rigid3d& a, const Rigid3d& b) {
  return kRadToDeg * Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle();
}

std::vector<ToolFrame> Frames(int n, double noise, uint32_t seed = 3) {
  ToolSequenceOptions o;
  o.num_frames = n;
  o.pixel_noise = noise;
  o.dropout = 0.0;
  o.seed = seed;
  return SimulateToolSequence(o, RunCamLikeCamera(), SyntheticBeamMap().markers);
}

TEST(MultiMarkerPnp, ManyMarkersNoiseFreeIsExact) {
  const BeamMap map = SyntheticBeamMap();
  const Camera camera = RunCamLikeCamera();
  for (const ToolFrame& f : Frames(10, 0.0)) {
    const auto corr = MatchDetectionsToMap(map, f.detections);
    ASSERT_GE(corr.size(), 4u);
    MultiMarkerPnpResult r;
    ASSERT_TRUE(EstimateMultiMarkerPose({}, camera, corr, nullptr, &r).ok());
    EXPECT_LT(PositionErrorMm(r.T_beam_camera, f.T_beam_camera), 1e-3);
    EXPECT_LT(RotationErrorDeg(r.T_beam_camera, f.T_beam_camera), 1e-4);
    EXPECT_LT(r.rms_px, 1e-3);
    EXPECT_EQ(r.inlier_marker_ids.size(), corr.size());
    EXPECT_TRUE(r.outlier_marker_ids.empty());
  }
}

// With 0.3 px corner noise at ~15 cm the pose must be well below the paper's
// 1 mm / 0.1°, and the reported covariance must match the actual scatter
// (normalised estimation error squared ~ 6 for a 6-DoF pose).
TEST(MultiMarkerPnp, NoisyErrorAndCovarianceConsistency) {
  const BeamMap map = SyntheticBeamMap();
  const Camera camera = RunCamLikeCamera();
  const auto frames = Frames(200, 0.3, 11);
  double pos_sum = 0, rot_sum = 0, nees_sum = 0;
  int n = 0;
  for (const ToolFrame& f : frames) {
    MultiMarkerPnpResult r;
    ASSERT_TRUE(
        EstimateMultiMarkerPose({}, camera, MatchDetectionsToMap(map, f.detections), nullptr, &r)
            .ok());
    pos_sum += PositionErrorMm(r.T_beam_camera, f.T_beam_camera);
    rot_sum += RotationErrorDeg(r.T_beam_camera, f.T_beam_camera);
    // Error in the covariance's convention: (position, left rotation vector).
    Vector6d e;
    e.head<3>() = f.T_beam_camera.translation() - r.T_beam_camera.translation();
    e.tail<3>() =
        AngleAxisFromRotation(f.T_beam_camera.linear() * r.T_beam_camera.linear().transpose());
    nees_sum += e.dot(r.covariance.ldlt().solve(e));
    ++n;
  }
  EXPECT_LT(pos_sum / n, 0.2);   // mm
  EXPECT_LT(rot_sum / n, 0.05);  // deg
  const double nees = nees_sum / n;
  EXPECT_GT(nees, 3.0);
  EXPECT_LT(nees, 12.0);
}

TEST(MultiMarkerPnp, DisplacedAndForeignMarkersAreOutliers) {
  BeamMap map = SyntheticBeamMap();
  const Camera camera = RunCamLikeCamera();
  // Physical beam: three visible markers were peeled off and stuck back 8 mm
  // away; the map still has them where they were.
  const auto frames = Frames(1, 0.3);
  const ToolFrame& f = frames[0];
  ASSERT_GE(f.detections.size(), 6u);
  std::vector<MapMarker> physical = map.markers;
  std::vector<int> moved;
  for (int k = 0; k < 3; ++k) moved.push_back(f.detections[2 * k].id);
  for (MapMarker& m : physical) {
    if (std::find(moved.begin(), moved.end(), m.id) == moved.end()) continue;
    for (auto& c : m.corners) c += Eigen::Vector3d(0.008, 0.0, 0.0);
    m.T_beam_marker.translation() += Eigen::Vector3d(0.008, 0.0, 0.0);
  }
  ToolSequenceOptions o;
  o.num_frames = 1;
  o.dropout = 0.0;
  o.seed = 3;
  const auto moved_frames = SimulateToolSequence(o, camera, physical);
  MultiMarkerPnpResult r;
  ASSERT_TRUE(EstimateMultiMarkerPose(
                  {}, camera, MatchDetectionsToMap(map, moved_frames[0].detections), nullptr, &r)
                  .ok());
  std::sort(moved.begin(), moved.end());
  EXPECT_EQ(r.outlier_marker_ids, moved);
  EXPECT_LT(PositionErrorMm(r.T_beam_camera, f.T_beam_camera), 0.3);
}

// Many markers, 40 % of them garbage (random corners): RANSAC over markers
// still finds the pose, from the sampled subset.
TEST(MultiMarkerPnp, RansacWithManyOutliers) {
  const BeamMap map = SyntheticBeamMap();
  const Camera camera = RunCamLikeCamera();
  const auto frames = Frames(1, 0.3);
  auto corr = MatchDetectionsToMap(map, frames[0].detections);
  ASSERT_GE(corr.size(), 6u);
  // Add garbage: real map ids not in view, with corners of visible markers
  // shifted across the image (e.g. a second beam with the same ids).
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> shift(-300, 300);
  const size_t good = corr.size();
  std::vector<int> garbage_ids;
  for (const MapMarker& m : map.markers) {
    if (corr.size() >= good + good * 2 / 3) break;
    const bool used = std::any_of(corr.begin(), corr.end(), [&](const MarkerCorrespondence& c) {
      return c.marker_id == m.id;
    });
    if (used) continue;
    MarkerCorrespondence c;
    c.marker_id = m.id;
    c.corners_beam = m.corners;
    const Eigen::Vector2d d(shift(rng), shift(rng));
    for (int i = 0; i < 4; ++i)
      c.corners_pixel[i] = corr[garbage_ids.size() % good].corners_pixel[i] + d;
    garbage_ids.push_back(m.id);
    corr.push_back(c);
  }
  MultiMarkerPnpOptions options;
  options.max_exhaustive_markers = 6;  // force sampling
  options.ransac_markers = 8;
  MultiMarkerPnpResult r;
  ASSERT_TRUE(EstimateMultiMarkerPose(options, camera, corr, nullptr, &r).ok());
  EXPECT_EQ(r.inlier_marker_ids.size(), good);
  std::sort(garbage_ids.begin(), garbage_ids.end());
  EXPECT_EQ(r.outlier_marker_ids, garbage_ids);
  EXPECT_LT(PositionErrorMm(r.T_beam_camera, frames[0].T_beam_camera), 0.3);
}

// One marker seen obliquely and close is unambiguous; seen head-on from far
// away its two IPPE solutions are indistinguishable and only the prior can
// choose.
TEST(MultiMarkerPnp, SingleMarkerAmbiguity) {
  const Camera camera = RunCamLikeCamera();
  MapMarker marker;
  marker.id = 5;
  marker.corners = MarkerCorners(marker.T_beam_marker, 0.02);
  std::mt19937 rng(9);
  std::normal_distribution<double> noise(0.0, 0.3);
  auto observe = [&](const Rigid3d& T_beam_camera) {
    MarkerCorrespondence c;
    c.marker_id = marker.id;
    c.corners_beam = marker.corners;
    EXPECT_TRUE(
        testing::ProjectCorners(camera, T_beam_camera.inverse(), marker.corners, &c.corners_pixel));
    for (auto& p : c.corners_pixel) p += Eigen::Vector2d(noise(rng), noise(rng));
    return std::vector<MarkerCorrespondence>{c};
  };
  // Camera looking down at the marker from `distance`, tilted by `tilt`.
  auto pose = [](double distance, double tilt_deg) {
    Rigid3d T = Rigid3d::Identity();
    const double tilt = tilt_deg / kRadToDeg;
    // Camera z toward the marker (-z of the marker), rotated about x.
    T.linear() = Eigen::AngleAxisd(3.14159265358979323846 + tilt, Eigen::Vector3d::UnitX())
                     .toRotationMatrix();
    T.translation() = -distance * T.linear().col(2);
    return T;
  };
  {
    const Rigid3d gt = pose(0.10, 45.0);
    MultiMarkerPnpResult r;
    ASSERT_TRUE(EstimateMultiMarkerPose({}, camera, observe(gt), nullptr, &r).ok());
    EXPECT_LT(RotationErrorDeg(r.T_beam_camera, gt), 1.0);
    EXPECT_FALSE(r.used_prior);
  }
  {
    // At 25 cm and 15° the two solutions differ by ~30° but fit the noisy
    // corners about equally (0.23 vs 0.29 px RMS).
    const Rigid3d gt = pose(0.25, 15.0);
    MultiMarkerPnpResult r;
    const auto corr = observe(gt);
    const Status no_prior = EstimateMultiMarkerPose({}, camera, corr, nullptr, &r);
    EXPECT_FALSE(no_prior.ok());
    EXPECT_NE(no_prior.message().find("ambiguous"), std::string::npos) << no_prior.message();
    Rigid3d prior = gt;
    prior.translation() += Eigen::Vector3d(0.002, -0.001, 0.003);
    const Status with_prior = EstimateMultiMarkerPose({}, camera, corr, &prior, &r);
    ASSERT_TRUE(with_prior.ok()) << with_prior.message();
    EXPECT_TRUE(r.used_prior);
    EXPECT_LT(RotationErrorDeg(r.T_beam_camera, gt), 3.0);
    EXPECT_LT(PositionErrorMm(r.T_beam_camera, gt), 15.0);
  }
}

TEST(MultiMarkerPnp, BadInputFailsWithMessage) {
  const BeamMap map = SyntheticBeamMap();
  const Camera camera = RunCamLikeCamera();
  MultiMarkerPnpResult r;
  Status s = EstimateMultiMarkerPose({}, camera, {}, nullptr, &r);
  EXPECT_FALSE(s.ok());
  EXPECT_FALSE(s.message().empty());

  auto corr = MatchDetectionsToMap(map, Frames(1, 0.0)[0].detections);
  ASSERT_FALSE(corr.empty());
  for (auto& c : corr) c.corners_pixel[1].x() = std::numeric_limits<double>::quiet_NaN();
  s = EstimateMultiMarkerPose({}, camera, corr, nullptr, &r);
  EXPECT_FALSE(s.ok());

  Camera broken = camera;
  broken.params.resize(3);
  s = EstimateMultiMarkerPose({}, broken, MatchDetectionsToMap(map, Frames(1, 0.0)[0].detections),
                              nullptr, &r);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("parameters"), std::string::npos) << s.message();

  MultiMarkerPnpOptions bad;
  bad.inlier_threshold_px = -1;
  s = EstimateMultiMarkerPose(bad, camera, MatchDetectionsToMap(map, Frames(1, 0.0)[0].detections),
                              nullptr, &r);
  EXPECT_NE(s.message().find("inlier_threshold_px"), std::string::npos) << s.message();

  // Pixels all on one point: no pose explains them, and nothing crashes.
  corr = MatchDetectionsToMap(map, Frames(1, 0.0)[0].detections);
  for (auto& c : corr)
    for (auto& p : c.corners_pixel) p = Eigen::Vector2d(100, 100);
  s = EstimateMultiMarkerPose({}, camera, corr, nullptr, &r);
  EXPECT_FALSE(s.ok());
}

TEST(MultiMarkerPnp, FisheyeCamera) {
  const BeamMap map = SyntheticBeamMap();
  const Camera camera = testing::FisheyeCamera();
  ToolSequenceOptions o;
  o.num_frames = 20;
  o.dropout = 0.0;
  const auto frames = SimulateToolSequence(o, camera, map.markers);
  for (const ToolFrame& f : frames) {
    MultiMarkerPnpResult r;
    ASSERT_TRUE(
        EstimateMultiMarkerPose({}, camera, MatchDetectionsToMap(map, f.detections), nullptr, &r)
            .ok());
    EXPECT_LT(PositionErrorMm(r.T_beam_camera, f.T_beam_camera), 0.5);
    EXPECT_LT(RotationErrorDeg(r.T_beam_camera, f.T_beam_camera), 0.2);
  }
}

TEST(MultiMarkerPnp, MatchSkipsOtherFamiliesUnmappedAndDuplicates) {
  const BeamMap map = SyntheticBeamMap();
  std::vector<MarkerDetection> d(4);
  d[0].family = "stag-hd11";
  d[0].id = map.markers[0].id;
  d[1].family = "apriltag-36h11";
  d[1].id = map.markers[1].id;
  d[2].family = "stag-hd11";
  d[2].id = 100000;
  d[3] = d[0];
  std::vector<int> dup;
  const auto corr = MatchDetectionsToMap(map, d, &dup);
  ASSERT_EQ(corr.size(), 1u);
  EXPECT_EQ(corr[0].marker_id, map.markers[0].id);
  EXPECT_EQ(dup, std::vector<int>{map.markers[0].id});
}

}  // namespace
}  // namespace kerf
