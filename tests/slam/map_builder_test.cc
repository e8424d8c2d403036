#include "server/slam/map_builder.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

#include "server/slam/map_evaluation.h"
#include "server/slam/synthetic_scene.h"
#include "tests/support/pose_error.h"

namespace kerf {
namespace {

Camera PinholeCamera() {
  return Camera::Pinhole(1280, 720, 900, 900, 639.5, 359.5, {-0.12, 0.03, 0.0005, -0.0003, 0});
}

struct RunResult {
  Status status;
  BeamMap map;
  MappingReport report;
  CornerErrorStats corners;
  TrajectoryErrorStats ate;
};

RunResult RunMapping(const Camera& camera, const std::vector<MapMarker>& truth,
                     const std::vector<SyntheticFrame>& frames, MapBuilderOptions options = {}) {
  RunResult r;
  MapBuilder builder(camera, options);
  for (const SyntheticFrame& f : frames)
    builder.AddFrame(f.frame_index, f.timestamp, f.observations);
  r.status = builder.Finish(&r.map, &r.report);
  if (!r.status.ok()) return r;
  EXPECT_TRUE(MarkerCornerError(r.map.markers, truth, &r.corners).ok());
  std::vector<StampedPose> est, gt;
  for (const TrajectoryPose& p : r.report.trajectory) est.push_back({p.timestamp, p.T_beam_camera});
  for (const SyntheticFrame& f : frames) gt.push_back({f.timestamp, f.T_beam_camera});
  EXPECT_TRUE(AbsoluteTrajectoryError(est, gt, 1e-3, &r.ate).ok());
  return r;
}

// Ground-truth markers seen in at least `min_views` frames (the others cannot
// be mapped).
std::vector<MapMarker> Mappable(const std::vector<MapMarker>& markers,
                                const std::vector<SyntheticFrame>& frames, int min_views = 3) {
  std::vector<MapMarker> out;
  for (const MapMarker& m : markers) {
    int views = 0;
    for (const SyntheticFrame& f : frames) {
      for (const MarkerObservation& o : f.observations) views += o.marker_id == m.id;
    }
    if (views >= min_views) out.push_back(m);
  }
  return out;
}

TEST(MapBuilder, MapsOneMetreBeamWithinGoal) {
  const Camera camera = PinholeCamera();
  SyntheticSweepOptions sweep;
  // 0.2 px per axis: what a sub-pixel corner refinement gives on sharp 20 mm
  // tags at 35 cm (about 50 px wide).
  sweep.pixel_noise = 0.2;
  const std::vector<SyntheticFrame> frames =
      SimulateSweep(sweep, camera, MakeSyntheticBeam(SyntheticBeamOptions()), 0.020);
  const std::vector<MapMarker> truth = Mappable(MakeSyntheticBeam(SyntheticBeamOptions()), frames);
  const RunResult r = RunMapping(camera, truth, frames);
  ASSERT_TRUE(r.status.ok()) << r.status.message();
  std::printf("%s\ncorners: %d markers RMS %.3f mm max %.3f mm; ATE %.3f mm over %d poses\n",
              r.report.Summary().c_str(), r.corners.markers, r.corners.rms * 1e3,
              r.corners.max * 1e3, r.ate.ate_rms * 1e3, r.ate.matched);
  EXPECT_GE(r.corners.markers, int(truth.size()) * 9 / 10);
  EXPECT_LT(r.corners.rms, 0.2e-3);
  EXPECT_LT(r.corners.max, 0.5e-3);
  EXPECT_LT(r.ate.ate_rms, 2e-3);
  EXPECT_GT(r.report.frames_tracked, int(frames.size()) * 9 / 10);
  // Keyframes grow with coverage, not with frames.
  EXPECT_LT(r.report.keyframes, int(frames.size()) / 2);
}

TEST(MapBuilder, FisheyeSweep) {
  const Camera camera =
      Camera::Fisheye(1280, 720, 620, 620, 639.5, 359.5, {0.05, -0.01, 0.002, -0.0005});
  SyntheticSweepOptions sweep;
  sweep.pixel_noise = 0.2;
  sweep.distance = 0.28;  // closer: the wide lens makes tags smaller
  const std::vector<SyntheticFrame> frames =
      SimulateSweep(sweep, camera, MakeSyntheticBeam(SyntheticBeamOptions()), 0.020);
  const std::vector<MapMarker> truth = Mappable(MakeSyntheticBeam(SyntheticBeamOptions()), frames);
  const RunResult r = RunMapping(camera, truth, frames);
  ASSERT_TRUE(r.status.ok()) << r.status.message();
  std::printf("fisheye: %s\ncorners: %d markers RMS %.3f mm max %.3f mm; ATE %.3f mm\n",
              r.report.Summary().c_str(), r.corners.markers, r.corners.rms * 1e3,
              r.corners.max * 1e3, r.ate.ate_rms * 1e3);
  EXPECT_GE(r.corners.markers, int(truth.size()) * 9 / 10);
  EXPECT_LT(r.corners.rms, 0.3e-3);
}

TEST(MapBuilder, RejectsAMarkerThatMovesAgainstTheBeam) {
  const Camera camera = PinholeCamera();
  SyntheticSweepOptions sweep;
  sweep.pixel_noise = 0.2;
  std::vector<SyntheticFrame> frames =
      SimulateSweep(sweep, camera, MakeSyntheticBeam(SyntheticBeamOptions()), 0.020);
  const std::vector<MapMarker> truth = Mappable(MakeSyntheticBeam(SyntheticBeamOptions()), frames);
  // A tag that moves with the camera (on the operator's sleeve, a trolley
  // pushed along): always in view, never still against the beam.
  const int kMoving = 500;
  int seen = 0;
  for (SyntheticFrame& f : frames) {
    Rigid3d T_camera_marker = Rigid3d::Identity();
    T_camera_marker.translation() =
        Eigen::Vector3d(0.08, -0.05, 0.25 + 0.01 * std::sin(0.1 * f.frame_index));
    T_camera_marker.linear() = (Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitX()) *
                                Eigen::AngleAxisd(0.6, Eigen::Vector3d::UnitY()))
                                   .toRotationMatrix();
    const Rigid3d T_beam_marker = f.T_beam_camera * T_camera_marker;
    MarkerObservation o;
    o.marker_id = kMoving;
    if (ProjectMarkerCorners(camera, f.T_beam_camera.inverse(), MarkerCorners(T_beam_marker, 0.020),
                             &o.corners)) {
      f.observations.push_back(o);
      ++seen;
    }
  }
  ASSERT_GT(seen, 200);
  const RunResult r = RunMapping(camera, truth, frames);
  ASSERT_TRUE(r.status.ok()) << r.status.message();
  for (const MapMarker& m : r.map.markers) EXPECT_NE(m.id, kMoving);
  EXPECT_GE(r.report.markers_rejected, 1);
  EXPECT_LT(r.corners.rms, 0.2e-3);
}

TEST(MapBuilder, KeepsOnlyTheBeamsIdRanges) {
  const Camera camera = PinholeCamera();
  SyntheticSweepOptions sweep;
  sweep.num_frames = 120;
  const std::vector<SyntheticFrame> frames =
      SimulateSweep(sweep, camera, MakeSyntheticBeam(SyntheticBeamOptions()), 0.020);
  MapBuilderOptions options;
  options.id_ranges = {{0, 9}, {24, 40}};
  MapBuilder builder(camera, options);
  for (const SyntheticFrame& f : frames)
    builder.AddFrame(f.frame_index, f.timestamp, f.observations);
  BeamMap map;
  ASSERT_TRUE(builder.Finish(&map, nullptr).ok());
  ASSERT_FALSE(map.markers.empty());
  for (const MapMarker& m : map.markers) {
    EXPECT_TRUE((m.id >= 0 && m.id <= 9) || (m.id >= 24 && m.id <= 40)) << m.id;
  }
  for (const Keyframe& kf : map.keyframes) {
    for (const MarkerObservation& o : kf.observations) {
      EXPECT_TRUE((o.marker_id >= 0 && o.marker_id <= 9) ||
                  (o.marker_id >= 24 && o.marker_id <= 40));
    }
  }
}

TEST(MapBuilder, FailsClearlyWhenItNeverInitializes) {
  MapBuilder builder(PinholeCamera(), MapBuilderOptions());
  for (int i = 0; i < 10; ++i) builder.AddFrame(i, i / 30.0, {});
  BeamMap map;
  const Status s = builder.Finish(&map, nullptr);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("never initialized"), std::string::npos) << s.message();
}

TEST(MapBuilder, MapIsInTheFirstMarkersFrameAndMetric) {
  const Camera camera = PinholeCamera();
  SyntheticSweepOptions sweep;
  sweep.num_frames = 120;
  sweep.pixel_noise = 0.2;
  const std::vector<MapMarker> all = MakeSyntheticBeam(SyntheticBeamOptions());
  const std::vector<SyntheticFrame> frames = SimulateSweep(sweep, camera, all, 0.020);
  MapBuilder builder(camera, MapBuilderOptions());
  for (const SyntheticFrame& f : frames)
    builder.AddFrame(f.frame_index, f.timestamp, f.observations);
  BeamMap map;
  ASSERT_TRUE(builder.Finish(&map, nullptr).ok());
  EXPECT_TRUE(map.markers.front().T_beam_marker.isApprox(Rigid3d::Identity(), 1e-12));
  // Metric: the distance between two far-apart markers matches the truth.
  const MapMarker& a = map.markers.front();
  const MapMarker* b = &map.markers.back();
  for (const MapMarker& m : map.markers) {
    if ((m.T_beam_marker.translation() - a.T_beam_marker.translation()).norm() >
        (b->T_beam_marker.translation() - a.T_beam_marker.translation()).norm()) {
      b = &m;
    }
  }
  auto truth_of = [&](int id) -> Eigen::Vector3d {
    for (const MapMarker& m : all) {
      if (m.id == id) return m.T_beam_marker.translation();
    }
    return Eigen::Vector3d(Eigen::Vector3d::Constant(1e9));
  };
  const double d_map = (b->T_beam_marker.translation() - a.T_beam_marker.translation()).norm();
  const double d_truth = (truth_of(b->id) - truth_of(a.id)).norm();
  EXPECT_GT(d_truth, 0.5);
  EXPECT_NEAR(d_map, d_truth, 0.5e-3);
}

// A tag whose face disagrees with its neighbours' (here physically tilted by
// 25 degrees, which is what a wrongly resolved ambiguity looks like) is
// dropped from the saved map and reported, never kept silently.
TEST(MapBuilder, DropsAndReportsAMarkerTiltedAgainstItsNeighbours) {
  const Camera camera = PinholeCamera();
  std::vector<MapMarker> truth = MakeSyntheticBeam(SyntheticBeamOptions());
  MapMarker& tilted = truth[5];
  tilted.T_beam_marker.linear() =
      tilted.T_beam_marker.linear() *
      Eigen::AngleAxisd(25 * std::numbers::pi / 180, Eigen::Vector3d::UnitX()).toRotationMatrix();
  tilted.corners = MarkerCorners(tilted.T_beam_marker, 0.020);
  SyntheticSweepOptions sweep;
  sweep.num_frames = 120;
  sweep.pixel_noise = 0.2;
  const std::vector<SyntheticFrame> frames = SimulateSweep(sweep, camera, truth, 0.020);
  MapBuilder builder(camera, MapBuilderOptions());
  for (const SyntheticFrame& f : frames)
    builder.AddFrame(f.frame_index, f.timestamp, f.observations);
  BeamMap map;
  MappingReport report;
  const Status s = builder.Finish(&map, &report);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(report.dropped_markers, std::vector<int>{tilted.id}) << report.Summary();
  for (const MapMarker& m : map.markers) EXPECT_NE(m.id, tilted.id);
  EXPECT_TRUE(report.quality.ok());
}

// SPM-SLAM's start from two views: the sweep starts far above the top face,
// looking straight down, where every tag is ambiguous (no single view
// reaches the IPPE ratio, so the one-view start never happens there); the
// two-view start picks, for one tag, the pair of hypotheses under which the
// other common tags agree. Then the sweep comes closer and maps the beam.
TEST(MapBuilder, InitializesFromTwoViewsOfFarFrontalMarkers) {
  const Camera camera = PinholeCamera();
  SyntheticSweepOptions far;
  far.num_frames = 60;
  far.passes = 1;
  far.distance = 0.9;  // metres from the axis: 20 mm tags are ~20 px wide
  far.arc_start_deg = 0;
  far.arc_end_deg = 8;
  far.x_begin = 0.25;
  far.x_end = 0.55;
  far.roll_deg = 5;
  far.pixel_noise = 0.3;
  const std::vector<MapMarker> all = MakeSyntheticBeam(SyntheticBeamOptions());
  std::vector<SyntheticFrame> frames = SimulateSweep(far, camera, all, 0.020);
  SyntheticSweepOptions near;
  near.num_frames = 160;
  near.pixel_noise = 0.3;
  near.start_time = frames.back().timestamp + 1.0 / 30;
  for (SyntheticFrame f : SimulateSweep(near, camera, all, 0.020)) {
    f.frame_index += far.num_frames;
    frames.push_back(f);
  }
  const std::vector<MapMarker> truth = Mappable(all, frames);
  // Precondition: no far view is unambiguous enough for the one-view start.
  MapBuilderOptions one_view;
  one_view.init_two_view = false;
  {
    MapBuilder builder(camera, one_view);
    for (int i = 0; i < far.num_frames; ++i) {
      EXPECT_FALSE(
          builder.AddFrame(frames[i].frame_index, frames[i].timestamp, frames[i].observations)
              .tracked);
    }
  }
  MapBuilder builder(camera, MapBuilderOptions());
  int started = -1;
  Rigid3d T_start = Rigid3d::Identity();
  for (size_t i = 0; i < frames.size(); ++i) {
    const MappingFrameResult r =
        builder.AddFrame(frames[i].frame_index, frames[i].timestamp, frames[i].observations);
    if (r.initialized_here) {
      started = int(i);
      T_start = r.T_beam_camera;
    }
  }
  ASSERT_GE(started, 0) << "the two-view start never happened";
  EXPECT_LT(started, far.num_frames);
  BeamMap map;
  MappingReport report;
  ASSERT_TRUE(builder.Finish(&map, &report).ok());
  // The starting camera against the truth, in the first marker's frame.
  const MapMarker* first = nullptr;
  for (const MapMarker& m : all) {
    if (m.id == map.markers.front().id) first = &m;
  }
  ASSERT_NE(first, nullptr);
  const Rigid3d T_truth = first->T_beam_marker.inverse() * frames[started].T_beam_camera;
  const double angle_deg = testing::RotationErrorDeg(T_truth, T_start);
  CornerErrorStats e;
  ASSERT_TRUE(MarkerCornerError(map.markers, truth, &e).ok());
  std::printf(
      "two-view start at frame %d (far, frontal): start camera off by %.2f deg, %.1f mm; final "
      "map %zu markers, corner RMS %.3f mm\n",
      started, angle_deg, (T_truth.translation() - T_start.translation()).norm() * 1e3,
      map.markers.size(), e.rms * 1e3);
  EXPECT_LT(angle_deg, 3.0);
  EXPECT_TRUE(report.quality.ok()) << report.quality.Summary();
  EXPECT_GE(map.markers.size(), truth.size() * 9 / 10);
  EXPECT_LT(e.rms, 0.5e-3);
}

}  // namespace
}  // namespace kerf
