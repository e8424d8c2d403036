// Helpers for the store tests: small synthetic maps and a consistency check
// that every test (crash, concurrency, bad input) asserts after the fact.
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "mapstore/beam_map.h"
#include "mapstore/store/map_store.h"

namespace kerf::testing {

// A beam map with markers `first_id` .. first_id + count - 1 along x, 30 mm
// apart, and one keyframe observing them; `stamp` ends up in created_unix so
// versions are distinguishable.
inline BeamMap MakeStoreMap(int first_id, int count, int64_t stamp = 1765500000) {
  BeamMap map;
  map.family = "stag-hd11";
  map.tag_size = 0.02;
  Keyframe kf;
  kf.T_beam_camera.translation() = Eigen::Vector3d(0, 0, 0.4);
  for (int i = 0; i < count; ++i) {
    MapMarker m;
    m.id = first_id + i;
    m.T_beam_marker.translation() = Eigen::Vector3d(0.03 * i, 0.0, 0.0);
    m.corners = MarkerCorners(m.T_beam_marker, map.tag_size);
    map.markers.push_back(m);
    MarkerObservation o;
    o.marker_id = m.id;
    for (int c = 0; c < 4; ++c) o.corners[c] = Eigen::Vector2d(10.0 * i + c, 20.0 + c);
    kf.observations.push_back(o);
  }
  map.keyframes.push_back(kf);
  map.created_unix = stamp;
  return map;
}

// The store is consistent: check finds no problem, and every beam's current
// map loads with as many markers as the catalogue says. After a crash,
// `allow_orphans` tolerates the leftovers a killed writer legitimately leaves
// behind (uncommitted folders, which nothing reads, the next add removes
// and check --repair removes); otherwise there must be none either.
inline void ExpectConsistent(MapStore* store, const std::string& when, bool allow_orphans = false) {
  CheckReport report;
  const Status status = store->Check(/*repair=*/false, &report);
  ASSERT_TRUE(status.ok()) << when << ": " << status.message();
  std::string problems;
  for (const std::string& p : report.problems) problems += "\n  " + p;
  if (!allow_orphans) {
    for (const std::string& p : report.leftovers) problems += "\n  leftover: " + p;
  }
  EXPECT_TRUE(problems.empty()) << when << ":" << problems;
  std::vector<BeamInfo> beams;
  ASSERT_TRUE(store->ListBeams(&beams).ok());
  for (const BeamInfo& b : beams) {
    BeamMap map;
    const Status load = store->LoadMap(b.beam_id, 0, &map);
    ASSERT_TRUE(load.ok()) << when << ": " << load.message();
    EXPECT_EQ(static_cast<int>(map.markers.size()), b.num_markers) << when;
    EXPECT_EQ(map.beam_id, b.beam_id) << when;
  }
}

}  // namespace kerf::testing
