#include "server/slam/map_quality.h"

#include <gtest/gtest.h>

#include <numbers>

#include "server/slam/synthetic_scene.h"

namespace kerf {
namespace {

BeamMap TruthMap() {
  BeamMap map;
  map.tag_size = 0.020;
  map.markers = MakeSyntheticBeam(SyntheticBeamOptions());
  return map;
}

TEST(MapQuality, CleanBeamHasNoFlags) {
  const MapQualityReport r = AssessMapQuality(MapQualityOptions(), TruthMap());
  EXPECT_TRUE(r.ok()) << r.Summary();
  ASSERT_FALSE(r.markers.empty());
  // Tags inside a stripe and across the beam's edge are parallel or square.
  for (const MarkerQuality& q : r.markers) EXPECT_LT(q.normal_deviation_deg, 1e-6);
}

TEST(MapQuality, FlagsAMarkerWithTheMirroredTilt) {
  BeamMap map = TruthMap();
  // The wrong IPPE solution: the face tilted by 25 degrees about its x axis.
  MapMarker& m = map.markers[5];
  m.T_beam_marker.linear() =
      m.T_beam_marker.linear() *
      Eigen::AngleAxisd(25 * std::numbers::pi / 180, Eigen::Vector3d::UnitX()).toRotationMatrix();
  m.corners = MarkerCorners(m.T_beam_marker, map.tag_size);
  const MapQualityReport r = AssessMapQuality(MapQualityOptions(), map);
  ASSERT_EQ(r.flagged_ids, std::vector<int>{m.id}) << r.Summary();
  EXPECT_NEAR(r.markers[5].normal_deviation_deg, 25.0, 0.5);
  EXPECT_NE(r.Summary().find("normal"), std::string::npos);
}

TEST(MapQuality, FlagsHighReprojectionError) {
  BeamMap map = TruthMap();
  map.camera = Camera::Pinhole(1280, 720, 900, 900, 639.5, 359.5);
  SyntheticSweepOptions sweep;
  sweep.pixel_noise = 0.0;
  sweep.num_frames = 40;
  for (const SyntheticFrame& f : SimulateSweep(sweep, map.camera, map.markers, map.tag_size)) {
    map.keyframes.push_back({f.frame_index, f.timestamp, f.T_beam_camera, f.observations, {}});
  }
  // Move one marker by 3 mm along its face: it no longer fits its views.
  const int id = map.keyframes[20].observations.front().marker_id;
  for (MapMarker& m : map.markers) {
    if (m.id != id) continue;
    m.T_beam_marker.translation() += m.T_beam_marker.linear().col(0) * 0.003;
    m.corners = MarkerCorners(m.T_beam_marker, map.tag_size);
  }
  const MapQualityReport r = AssessMapQuality(MapQualityOptions(), map);
  ASSERT_EQ(r.flagged_ids, std::vector<int>{id}) << r.Summary();
  EXPECT_NE(r.Summary().find("reprojection"), std::string::npos);
}

}  // namespace
}  // namespace kerf
