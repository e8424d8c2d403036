// The hybrid bundle adjustment of a saved map (map format 1.1): keypoint
// observations kept per keyframe let a reloaded or merged map correct
// keyframes that only keypoints constrain. Exact projections of a known
// scene: tags near one end of a 1 m strip, ORB-like points along all of it.
#include "server/slam/map_keypoint_bundle.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <numbers>
#include <random>

#include "mapstore/map_file.h"
#include "server/slam/map_merge.h"

namespace kerf {
namespace {

Camera TestCamera() {
  return Camera::Pinhole(1280, 720, 900, 900, 639.5, 359.5, {-0.1, 0.02, 0, 0, 0});
}

// Camera 0.3 m above the strip (z = 0), looking down at x.
Rigid3d CameraAbove(double x) {
  Rigid3d T = Rigid3d::Identity();
  T.linear() = Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitX()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(x, 0.0, 0.3);
  return T;
}

struct Scene {
  BeamMap map;                          // exact
  std::vector<Eigen::Vector3d> points;  // exact keypoints
};

// Tags at x = 0 ... 0.15 (seen by the first keyframes only), keypoints on a
// grid over x in [-0.1, 1.1], keyframes every 0.1 m from x = 0 to 0.9.
Scene MakeScene() {
  Scene s;
  BeamMap& map = s.map;
  map.beam_id = "strip";
  map.tag_size = 0.02;
  map.camera = TestCamera();
  for (int i = 0; i < 4; ++i) {
    MapMarker m;
    m.id = i;
    m.T_beam_marker = Rigid3d::Identity();
    m.T_beam_marker.translation() = Eigen::Vector3d(0.05 * i, 0.02 * (i % 2), 0.0);
    m.corners = MarkerCorners(m.T_beam_marker, map.tag_size);
    map.markers.push_back(m);
  }
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> jitter(-0.004, 0.004);
  for (double x = -0.1; x <= 1.1; x += 0.02) {
    for (double y = -0.1; y <= 0.1; y += 0.04) {
      s.points.emplace_back(x + jitter(rng), y + jitter(rng), 0.01 * std::sin(40 * x + 9 * y));
      Keypoint k;
      k.position_beam = s.points.back();
      k.descriptor.assign(32, 0);
      map.keypoints.push_back(k);
    }
  }
  for (int k = 0; k < 10; ++k) {
    Keyframe kf;
    kf.frame_index = k;
    kf.timestamp = 1.7e9 + k;
    kf.T_beam_camera = CameraAbove(0.1 * k);
    const Rigid3d T_camera_beam = kf.T_beam_camera.inverse();
    for (const MapMarker& m : map.markers) {
      MarkerObservation o;
      o.marker_id = m.id;
      bool seen = true;
      for (int c = 0; c < 4; ++c)
        seen &= map.camera.Project(T_camera_beam * m.corners[c], &o.corners[c]);
      for (const Eigen::Vector2d& px : o.corners)
        seen &= px.x() >= 0 && px.y() >= 0 && px.x() < 1280 && px.y() < 720;
      if (seen) kf.observations.push_back(o);
    }
    for (size_t p = 0; p < s.points.size(); ++p) {
      Eigen::Vector2d px;
      if (!map.camera.Project(T_camera_beam * s.points[p], &px)) continue;
      if (px.x() < 0 || px.y() < 0 || px.x() >= 1280 || px.y() >= 720) continue;
      kf.keypoint_observations.push_back({int(p), px, int(p % 3)});
    }
    map.keyframes.push_back(kf);
  }
  return s;
}

int MarkersSeen(const Keyframe& kf) { return int(kf.observations.size()); }

// Keyframes that see no tag move 4 mm and turn 0.3 degrees; keypoints that
// no tag-seeing keyframe observes (the ones the adjustment may move) shift.
BeamMap Perturbed(const Scene& s) {
  BeamMap map = s.map;
  std::vector<bool> anchored(map.keypoints.size(), false);
  for (const Keyframe& kf : map.keyframes) {
    if (MarkersSeen(kf) < 3) continue;
    for (const KeypointObservation& o : kf.keypoint_observations) anchored[o.keypoint] = true;
  }
  for (Keyframe& kf : map.keyframes) {
    if (MarkersSeen(kf) > 0) continue;
    kf.T_beam_camera.translation() += Eigen::Vector3d(0.004, -0.003, 0.002);
    kf.T_beam_camera.linear() =
        kf.T_beam_camera.linear() *
        Eigen::AngleAxisd(0.3 * std::numbers::pi / 180, Eigen::Vector3d(1, 2, 3).normalized())
            .toRotationMatrix();
  }
  for (size_t p = 0; p < map.keypoints.size(); ++p) {
    if (!anchored[p]) map.keypoints[p].position_beam += Eigen::Vector3d(0.002, 0.001, -0.002);
  }
  return map;
}

double WorstKeyframeError(const BeamMap& a, const BeamMap& b) {
  double worst = 0;
  for (size_t k = 0; k < a.keyframes.size(); ++k) {
    worst = std::max(worst, (a.keyframes[k].T_beam_camera.translation() -
                             b.keyframes[k].T_beam_camera.translation())
                                .norm());
  }
  return worst;
}

TEST(MapKeypointBundle, SceneHasKeyframesOnlyKeypointsConstrain) {
  const Scene s = MakeScene();
  int tagless = 0;
  for (const Keyframe& kf : s.map.keyframes) {
    tagless += MarkersSeen(kf) == 0;
    EXPECT_GT(kf.keypoint_observations.size(), 40u);
  }
  EXPECT_GE(tagless, 6);
  EXPECT_GE(MarkersSeen(s.map.keyframes[0]), 3);
}

TEST(MapKeypointBundle, ReloadedMapIsCorrectedByItsKeypoints) {
  const Scene s = MakeScene();
  const BeamMap perturbed = Perturbed(s);
  ASSERT_GT(WorstKeyframeError(perturbed, s.map), 0.004);

  // Through the file: the observations survive the round trip.
  const std::string path = (std::filesystem::path(testing::TempDir()) / "strip.kmap").string();
  ASSERT_TRUE(WriteMapFile(path, perturbed).ok());
  BeamMap loaded;
  ASSERT_TRUE(ReadMapFile(path, &loaded).ok());

  BundleAdjustmentSummary summary;
  const Status status =
      BundleAdjustMap(BundleAdjustmentOptions(), KeypointOptions(), &loaded, &summary);
  ASSERT_TRUE(status.ok()) << status.message();
  EXPECT_GT(summary.num_keypoint_observations, 300) << summary.BriefReport();
  EXPECT_EQ(summary.num_keypoint_outliers, 0) << summary.BriefReport();
  // Exact data: back to the truth well below a tenth of a millimetre.
  EXPECT_LT(WorstKeyframeError(loaded, s.map), 1e-4) << summary.BriefReport();
  // Points seen twice or more are adjusted (min_observations); the rest keep
  // their perturbed start.
  std::vector<int> seen(s.points.size(), 0);
  for (const Keyframe& kf : s.map.keyframes)
    for (const KeypointObservation& o : kf.keypoint_observations) ++seen[o.keypoint];
  double worst_point = 0;
  int adjusted = 0;
  for (size_t p = 0; p < s.points.size(); ++p) {
    if (seen[p] < 2) continue;
    ++adjusted;
    worst_point = std::max(worst_point, (loaded.keypoints[p].position_beam - s.points[p]).norm());
  }
  EXPECT_GT(adjusted, 200);
  EXPECT_LT(worst_point, 2e-4);

  // Without its keypoint observations (a format 1.0 map) nothing ties the
  // tagless keyframes down: they stay where they were.
  BeamMap markers_only = perturbed;
  for (Keyframe& kf : markers_only.keyframes) kf.keypoint_observations.clear();
  ASSERT_TRUE(
      BundleAdjustMap(BundleAdjustmentOptions(), KeypointOptions(), &markers_only, &summary).ok());
  EXPECT_GT(WorstKeyframeError(markers_only, s.map), 0.004);
}

TEST(MapKeypointBundle, OutlyingObservationsAreDroppedFromTheMap) {
  const Scene s = MakeScene();
  BeamMap map = s.map;
  Keyframe& kf = map.keyframes[6];
  ASSERT_GT(kf.keypoint_observations.size(), 10u);
  const int bad_point = kf.keypoint_observations[5].keypoint;
  kf.keypoint_observations[5].pixel += Eigen::Vector2d(25, -18);  // a wrong match
  const size_t before = kf.keypoint_observations.size();
  BundleAdjustmentSummary summary;
  ASSERT_TRUE(BundleAdjustMap(BundleAdjustmentOptions(), KeypointOptions(), &map, &summary).ok());
  EXPECT_GE(summary.num_keypoint_outliers, 1) << summary.BriefReport();
  EXPECT_EQ(map.keyframes[6].keypoint_observations.size(), before - 1);
  for (const KeypointObservation& o : map.keyframes[6].keypoint_observations)
    EXPECT_NE(o.keypoint, bad_point);
  EXPECT_LT(WorstKeyframeError(map, s.map), 1e-4);
}

// B in its own frame; the merge must re-index B's keypoint observations
// after A's keypoints, or B's keyframes would observe A's points.
TEST(MapKeypointBundle, MergeKeepsEveryKeypointObservationOnItsPoint) {
  const Scene s = MakeScene();
  BeamMap a = s.map, b = s.map;
  a.keyframes.resize(6);
  b.keyframes.erase(b.keyframes.begin(), b.keyframes.begin() + 4);
  // B numbers its keypoints the other way round, as an independent pass would.
  const int n = int(b.keypoints.size());
  std::reverse(b.keypoints.begin(), b.keypoints.end());
  for (Keyframe& kf : b.keyframes)
    for (KeypointObservation& o : kf.keypoint_observations) o.keypoint = n - 1 - o.keypoint;
  Rigid3d T_b_a = Rigid3d::Identity();
  T_b_a.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T_b_a.translation() = Eigen::Vector3d(0.3, -0.2, 0.1);
  TransformMap(T_b_a, &b);

  BeamMap merged;
  MapMergeReport report;
  const Status status = MergeMaps(MapMergeOptions(), a, b, &merged, &report);
  ASSERT_TRUE(status.ok()) << status.message();
  ASSERT_EQ(merged.keypoints.size(), a.keypoints.size() + b.keypoints.size());
  ASSERT_EQ(merged.keyframes.size(), 12u);
  double worst_px = 0;
  for (const Keyframe& kf : merged.keyframes) {
    ASSERT_FALSE(kf.keypoint_observations.empty());
    for (const KeypointObservation& o : kf.keypoint_observations) {
      Eigen::Vector2d px;
      ASSERT_TRUE(merged.camera.Project(
          kf.T_beam_camera.inverse() * merged.keypoints[o.keypoint].position_beam, &px));
      worst_px = std::max(worst_px, (px - o.pixel).norm());
    }
  }
  EXPECT_LT(worst_px, 0.01) << report.Summary();
}

}  // namespace
}  // namespace kerf
