// The map-level residual check (CheckMapResiduals, map_quality.h) on maps
// built from the true beam and simulated observations, where the residual is
// known by construction: corner noise at the detector's level passes, a
// residual spread evenly over every keyframe (what a rolling shutter or a
// wrong calibration leaves after the BA) is refused, and a few grossly wrong
// keyframes do not condemn a map whose bulk fits (the median).
#include <gtest/gtest.h>

#include <random>

#include "server/slam/map_quality.h"
#include "server/slam/synthetic_scene.h"

namespace kerf {
namespace {

BeamMap SweptMap(double pixel_noise) {
  BeamMap map;
  map.tag_size = 0.020;
  map.markers = MakeSyntheticBeam(SyntheticBeamOptions());
  map.camera = Camera::Pinhole(1280, 720, 900, 900, 639.5, 359.5);
  SyntheticSweepOptions sweep;
  sweep.pixel_noise = pixel_noise;
  sweep.num_frames = 60;
  for (const SyntheticFrame& f : SimulateSweep(sweep, map.camera, map.markers, map.tag_size)) {
    if (f.observations.empty()) continue;
    Keyframe kf;
    kf.frame_index = f.frame_index;
    kf.timestamp = f.timestamp;
    kf.T_beam_camera = f.T_beam_camera;
    kf.observations = f.observations;
    map.keyframes.push_back(kf);
  }
  return map;
}

// Every corner of keyframe k moved by `px` pixels in a direction that turns
// from keyframe to keyframe: a per-frame systematic error, as a rolling
// shutter's motion-dependent skew.
void ShiftKeyframe(Keyframe* kf, double px, double angle) {
  const Eigen::Vector2d d(std::cos(angle), std::sin(angle));
  for (MarkerObservation& o : kf->observations) {
    for (Eigen::Vector2d& c : o.corners) c += px * d;
  }
}

TEST(WarpedMapResiduals, DetectorNoisePasses) {
  // sigma 0.4 px per axis: ~0.57 px per corner, more than the renders give.
  const BeamMap map = SweptMap(0.4);
  const MapResidualCheck c = CheckMapResiduals(MapQualityOptions(), map);
  EXPECT_FALSE(c.warped) << c.message;
  EXPECT_EQ(c.keyframes, int(map.keyframes.size()));
  EXPECT_NEAR(c.rms_px, 0.4 * std::sqrt(2.0), 0.05);
  EXPECT_TRUE(c.message.empty());
  // An imported map (no keyframes, no calibration) has nothing to check.
  BeamMap imported;
  imported.markers = map.markers;
  EXPECT_FALSE(CheckMapResiduals(MapQualityOptions(), imported).warped);
}

TEST(WarpedMapResiduals, ResidualSpreadOverEveryKeyframeIsRefused) {
  BeamMap map = SweptMap(0.2);
  for (size_t k = 0; k < map.keyframes.size(); ++k) ShiftKeyframe(&map.keyframes[k], 1.2, 0.3 * k);
  const MapResidualCheck c = CheckMapResiduals(MapQualityOptions(), map);
  ASSERT_TRUE(c.warped);
  EXPECT_NEAR(c.rms_px, std::hypot(1.2, 0.2 * std::sqrt(2.0)), 0.05);
  EXPECT_GT(c.median_keyframe_rms_px, 1.1);
  EXPECT_NE(c.message.find("limit 0.8 px"), std::string::npos) << c.message;
  EXPECT_NE(c.message.find("rolling-shutter"), std::string::npos) << c.message;
  // The per-marker checks alone would let it through: every tag at ~1.2 px.
  const MapQualityReport q = AssessMapQuality(MapQualityOptions(), map);
  EXPECT_TRUE(q.ok()) << q.Summary();
  EXPECT_TRUE(q.warped());
  EXPECT_NE(q.Summary().find("WARPED"), std::string::npos);
  // A limit set above the residual lets it pass.
  MapQualityOptions lenient;
  lenient.max_map_rms_px = lenient.max_median_keyframe_rms_px = 1.5;
  EXPECT_FALSE(CheckMapResiduals(lenient, map).warped);
}

TEST(WarpedMapResiduals, AFewBadKeyframesDoNotCondemnTheMap) {
  BeamMap map = SweptMap(0.2);
  // 10 % of the keyframes 5 px off: the map-wide RMS exceeds the limit, the
  // median keyframe does not.
  for (size_t k = 0; k < map.keyframes.size(); k += 10) ShiftKeyframe(&map.keyframes[k], 5.0, 1.0);
  const MapResidualCheck c = CheckMapResiduals(MapQualityOptions(), map);
  EXPECT_GT(c.rms_px, MapQualityOptions().max_map_rms_px);
  EXPECT_LT(c.median_keyframe_rms_px, 0.5);
  EXPECT_GT(c.max_keyframe_rms_px, 4.0);
  EXPECT_FALSE(c.warped) << c.message;
}

}  // namespace
}  // namespace kerf
