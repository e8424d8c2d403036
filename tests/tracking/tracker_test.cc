#include "server/tracking/tracker.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <thread>

#include "tests/tracking/tool_sequence.h"

namespace kerf {
namespace {

using testing::RunCamLikeCamera;
using testing::SimulateToolSequence;
using testing::SyntheticBeamMap;
using testing::ToolFrame;
using testing::ToolSequenceOptions;

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

struct RunStats {
  int frames = 0, with_pose = 0, relocalized = 0;
  double pos_sum_mm = 0, rot_sum_deg = 0, pos_max_mm = 0, rot_max_deg = 0;
  double mean_pos() const { return with_pose ? pos_sum_mm / with_pose : 1e9; }
  double mean_rot() const { return with_pose ? rot_sum_deg / with_pose : 1e9; }
  double coverage() const { return frames ? double(with_pose) / frames : 0; }
};

void Accumulate(const TrackingResult& r, const ToolFrame& f, RunStats* s) {
  ++s->frames;
  if (!r.has_pose()) return;
  ++s->with_pose;
  if (r.state == TrackingState::kRelocalized) ++s->relocalized;
  const double p = 1000.0 * (r.T_beam_camera.translation() - f.T_beam_camera.translation()).norm();
  const double q =
      kRadToDeg * RotationAngleBetween(r.T_beam_camera.linear(), f.T_beam_camera.linear());
  s->pos_sum_mm += p;
  s->rot_sum_deg += q;
  s->pos_max_mm = std::max(s->pos_max_mm, p);
  s->rot_max_deg = std::max(s->rot_max_deg, q);
}

std::shared_ptr<const BeamMap> Map() { return std::make_shared<const BeamMap>(SyntheticBeamMap()); }

TEST(Tracker, NominalSequenceErrorAndCoverage) {
  const auto map = Map();
  const Camera camera = RunCamLikeCamera();
  ToolSequenceOptions o;  // 240 frames, 0.3 px noise, 5 % dropouts, vibration
  const auto frames = SimulateToolSequence(o, camera, map->markers);
  Tracker tracker(map, camera);
  RunStats s;
  std::vector<TrackingState> states;
  for (const ToolFrame& f : frames) {
    const TrackingResult r = tracker.ProcessDetections(f.detections, f.timestamp);
    Accumulate(r, f, &s);
    states.push_back(r.state);
    EXPECT_TRUE(r.outlier_marker_ids.empty()) << "frame " << f.frame_index;
    EXPECT_GE(r.markers_used(), 3);
  }
  EXPECT_EQ(s.coverage(), 1.0);
  EXPECT_EQ(states.front(), TrackingState::kRelocalized);
  EXPECT_EQ(s.relocalized, 1);  // only the first frame
  // With 0.3 px corner noise (the estimator is at its information limit, see
  // MultiMarkerPnp.NoisyErrorAndCovarianceConsistency) the mean error must
  // stay at the position goal and at half the paper's ~1 mm / 0.1°.
  EXPECT_LT(s.mean_pos(), 0.2);
  EXPECT_LT(s.mean_rot(), 0.05);
  EXPECT_LT(s.pos_max_mm, 1.0);
}

TEST(Tracker, RelocalizesAfterLoss) {
  const auto map = Map();
  const Camera camera = RunCamLikeCamera();
  ToolSequenceOptions o;
  auto frames = SimulateToolSequence(o, camera, map->markers);
  // The tool head covers the lens for 30 frames (1 s).
  for (int i = 100; i < 130; ++i) frames[i].detections.clear();
  Tracker tracker(map, camera);
  RunStats s;
  for (const ToolFrame& f : frames) {
    const TrackingResult r = tracker.ProcessDetections(f.detections, f.timestamp);
    if (f.frame_index >= 100 && f.frame_index < 130) {
      EXPECT_EQ(r.state, TrackingState::kLost) << f.frame_index;
      EXPECT_FALSE(r.message.empty());
      continue;
    }
    if (f.frame_index == 130) {
      // The last good pose is a second old: no prediction, a relocalization.
      EXPECT_EQ(r.state, TrackingState::kRelocalized);
    }
    if (f.frame_index == 131) {
      EXPECT_EQ(r.state, TrackingState::kTracking);
    }
    Accumulate(r, f, &s);
  }
  EXPECT_EQ(s.coverage(), 1.0);
  EXPECT_LT(s.mean_pos(), 0.2);
  EXPECT_LT(s.pos_max_mm, 1.0);
}

TEST(Tracker, HalfTheTagsCutAway) {
  const auto map = Map();
  const Camera camera = RunCamLikeCamera();
  ToolSequenceOptions o;
  const auto full = SimulateToolSequence(o, camera, map->markers);
  // From frame 80 on, every other tag is gone (sawn off, planed away); the
  // map still has them.
  std::vector<MapMarker> remaining;
  for (const MapMarker& m : map->markers) {
    if (m.id % 2 == 0) remaining.push_back(m);
  }
  const auto cut = SimulateToolSequence(o, camera, remaining);
  Tracker tracker(map, camera);
  RunStats before, after;
  double tags_before = 0, tags_after = 0;
  for (size_t i = 0; i < full.size(); ++i) {
    const ToolFrame& f = i < 80 ? full[i] : cut[i];
    const TrackingResult r = tracker.ProcessDetections(f.detections, f.timestamp);
    Accumulate(r, f, i < 80 ? &before : &after);
    (i < 80 ? tags_before : tags_after) += r.markers_used();
    if (i >= 80) {
      for (int id : r.inlier_marker_ids) EXPECT_EQ(id % 2, 0);
    }
  }
  EXPECT_EQ(after.coverage(), 1.0);
  EXPECT_EQ(after.relocalized, 0);  // cutting tags does not break tracking
  EXPECT_LT(tags_after / after.frames, 0.7 * tags_before / before.frames);
  EXPECT_LT(after.mean_pos(), 0.3);
  EXPECT_LT(after.mean_rot(), 0.08);
}

TEST(Tracker, BeamMovedMidSequence) {
  const auto map = Map();
  const Camera camera = RunCamLikeCamera();
  ToolSequenceOptions o;
  // At frame 120 the beam is pushed 3 cm along and turned by 8°: the camera's
  // pose in the beam frame jumps.
  o.beam_move_frame = 120;
  o.beam_moved.linear() =
      Eigen::AngleAxisd(8.0 / kRadToDeg, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  o.beam_moved.translation() = Eigen::Vector3d(0.03, 0.01, 0.0);
  const auto frames = SimulateToolSequence(o, camera, map->markers);
  Tracker tracker(map, camera);
  RunStats s;
  for (const ToolFrame& f : frames) {
    const TrackingResult r = tracker.ProcessDetections(f.detections, f.timestamp);
    Accumulate(r, f, &s);
    if (f.frame_index == 120) {
      EXPECT_EQ(r.state, TrackingState::kRelocalized);
    } else if (f.frame_index > 120) {
      EXPECT_EQ(r.state, TrackingState::kTracking) << f.frame_index;
    }
    if (f.frame_index >= 120 && r.has_pose()) {
      EXPECT_LT((r.T_beam_camera.translation() - f.T_beam_camera.translation()).norm(), 1e-3);
    }
  }
  EXPECT_EQ(s.coverage(), 1.0);
  EXPECT_LT(s.mean_pos(), 0.2);
}

// A single tag whose corners put the camera far from the live prediction
// (a smeared or misread tag, as on the rendered saber saw) must not be
// reported as a relocalization: the frame is lost, and tracking continues
// from the motion model on the next frame.
TEST(Tracker, OneTagDoesNotOverrideTheMotionPrediction) {
  const auto map = Map();
  const Camera camera = RunCamLikeCamera();
  ToolSequenceOptions o;
  o.num_frames = 60;
  o.dropout = 0.0;
  auto frames = SimulateToolSequence(o, camera, map->markers);
  // Frame 40: one tag only (the one nearest the image centre), its corners as
  // seen from 2.5 cm and 6 degrees off.
  ToolFrame& f = frames[40];
  ASSERT_FALSE(f.detections.empty());
  const Eigen::Vector2d centre(camera.width / 2.0, camera.height / 2.0);
  auto distance = [&](const MarkerDetection& m) {
    return (0.25 * (m.corners[0] + m.corners[1] + m.corners[2] + m.corners[3]) - centre).norm();
  };
  MarkerDetection d = *std::min_element(f.detections.begin(), f.detections.end(),
                                        [&](const MarkerDetection& a, const MarkerDetection& b) {
                                          return distance(a) < distance(b);
                                        });
  Rigid3d offset = Rigid3d::Identity();
  offset.linear() =
      Eigen::AngleAxisd(6.0 / kRadToDeg, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix();
  offset.translation() = Eigen::Vector3d(0.02, -0.015, 0.0);
  const Rigid3d T_wrong = f.T_beam_camera * offset;
  const auto it = std::find_if(map->markers.begin(), map->markers.end(),
                               [&](const MapMarker& m) { return m.id == d.id; });
  ASSERT_NE(it, map->markers.end());
  ASSERT_TRUE(testing::ProjectCorners(camera, T_wrong.inverse(), it->corners, &d.corners))
      << "tag " << d.id << " at " << distance(d) << " px from the centre, camera at "
      << (T_wrong.inverse() * it->corners[0]).transpose();
  f.detections = {d};
  // Without the motion prior the tag alone gives a confident, wrong pose:
  // the case is not rejected by the estimator itself.
  {
    Tracker fresh(map, camera);
    const TrackingResult alone = fresh.ProcessDetections(f.detections, f.timestamp);
    ASSERT_TRUE(alone.has_pose()) << alone.message;
    EXPECT_GT((alone.T_beam_camera.translation() - f.T_beam_camera.translation()).norm(), 0.02);
  }
  Tracker tracker(map, camera);
  for (const ToolFrame& g : frames) {
    const TrackingResult r = tracker.ProcessDetections(g.detections, g.timestamp);
    if (g.frame_index == 40) {
      EXPECT_EQ(r.state, TrackingState::kLost);
      EXPECT_NE(r.message.find("motion prediction"), std::string::npos) << r.message;
    } else if (g.frame_index > 0) {
      EXPECT_EQ(r.state, TrackingState::kTracking) << g.frame_index << ": " << r.message;
      EXPECT_LT((r.T_beam_camera.translation() - g.T_beam_camera.translation()).norm(), 1e-3)
          << g.frame_index;
    }
  }
}

TEST(Tracker, MovedTagsAreRejectedAndReported) {
  const auto map = Map();
  const Camera camera = RunCamLikeCamera();
  // Four tags near the work area were peeled off and stuck back 6 mm away.
  std::vector<MapMarker> physical = map->markers;
  std::vector<int> moved;
  ToolSequenceOptions o;
  const auto probe = SimulateToolSequence(o, camera, map->markers);
  for (size_t k = 0; k < 4 && k < probe[120].detections.size(); ++k) {
    moved.push_back(probe[120].detections[k].id);
  }
  for (MapMarker& m : physical) {
    if (std::find(moved.begin(), moved.end(), m.id) == moved.end()) continue;
    for (auto& c : m.corners) c.x() += 0.006;
    m.T_beam_marker.translation().x() += 0.006;
  }
  const auto frames = SimulateToolSequence(o, camera, physical);
  Tracker tracker(map, camera);
  RunStats s;
  int reported = 0;
  for (const ToolFrame& f : frames) {
    const TrackingResult r = tracker.ProcessDetections(f.detections, f.timestamp);
    Accumulate(r, f, &s);
    for (int id : r.inlier_marker_ids) {
      EXPECT_EQ(std::count(moved.begin(), moved.end(), id), 0) << "moved tag " << id << " used";
    }
    for (const MarkerDetection& d : f.detections) {
      if (std::count(moved.begin(), moved.end(), d.id)) {
        EXPECT_EQ(std::count(r.outlier_marker_ids.begin(), r.outlier_marker_ids.end(), d.id), 1);
        ++reported;
      }
    }
  }
  EXPECT_GT(reported, 100);
  EXPECT_EQ(s.coverage(), 1.0);
  EXPECT_LT(s.mean_pos(), 0.2);
}

// ROI planning: every tag the camera really sees lies inside a planned region.
TEST(Tracker, PlannedRegionsCoverTheVisibleTags) {
  const auto map = Map();
  const Camera camera = RunCamLikeCamera();
  ToolSequenceOptions o;
  o.dropout = 0.0;
  const auto frames = SimulateToolSequence(o, camera, map->markers);
  Tracker tracker(map, camera);
  std::vector<cv::Rect> regions;
  EXPECT_FALSE(tracker.PlanRegions(frames[0].timestamp, &regions));  // nothing to predict from
  int checked = 0;
  for (size_t i = 0; i + 1 < frames.size(); ++i) {
    tracker.ProcessDetections(frames[i].detections, frames[i].timestamp);
    std::vector<int> ids;
    ASSERT_TRUE(tracker.PlanRegions(frames[i + 1].timestamp, &regions, &ids));
    cv::Mat mask = cv::Mat::zeros(camera.height, camera.width, CV_8UC1);
    for (const cv::Rect& r : regions) mask(r).setTo(1);
    const double roi_area = cv::countNonZero(mask);
    EXPECT_LT(roi_area, 0.5 * camera.width * camera.height);
    for (const MarkerDetection& d : frames[i + 1].detections) {
      // Tags touching the border may be predicted just outside: the periodic
      // full-frame search finds those.
      bool interior = true;
      for (const auto& c : d.corners) interior = interior && camera.InImage(c, 20.0);
      if (!interior) continue;
      for (const auto& c : d.corners) {
        const cv::Point2d p(c.x(), c.y());
        const bool inside = std::any_of(regions.begin(), regions.end(), [&](const cv::Rect& r) {
          return p.x >= r.x && p.y >= r.y && p.x < r.x + r.width && p.y < r.y + r.height;
        });
        EXPECT_TRUE(inside) << "frame " << i + 1 << " tag " << d.id;
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 1000);
}

// One read-only map, several trackers on several threads: the same results as
// one after the other.
TEST(Tracker, TrackersShareOneMapAcrossThreads) {
  const auto map = Map();
  const Camera camera = RunCamLikeCamera();
  std::vector<std::vector<ToolFrame>> sequences;
  for (uint32_t seed = 1; seed <= 4; ++seed) {
    ToolSequenceOptions o;
    o.num_frames = 90;
    o.seed = seed;
    o.x_start = 0.1 + 0.15 * seed;
    o.x_end = o.x_start + 0.1;
    sequences.push_back(SimulateToolSequence(o, camera, map->markers));
  }
  auto run = [&](const std::vector<ToolFrame>& frames, std::vector<Rigid3d>* out) {
    Tracker tracker(map, camera);
    for (const ToolFrame& f : frames) {
      out->push_back(tracker.ProcessDetections(f.detections, f.timestamp).T_beam_camera);
    }
  };
  std::vector<std::vector<Rigid3d>> sequential(4), parallel(4);
  for (int k = 0; k < 4; ++k) run(sequences[k], &sequential[k]);
  std::vector<std::thread> threads;
  for (int k = 0; k < 4; ++k) threads.emplace_back(run, std::cref(sequences[k]), &parallel[k]);
  for (auto& t : threads) t.join();
  for (int k = 0; k < 4; ++k) {
    ASSERT_EQ(sequential[k].size(), parallel[k].size());
    for (size_t i = 0; i < sequential[k].size(); ++i) {
      EXPECT_TRUE(sequential[k][i].isApprox(parallel[k][i], 1e-12));
    }
  }
}

TEST(Tracker, InvalidOptionsReportEveryFrameLost) {
  TrackerOptions options;
  options.full_search_interval = 0;
  Tracker tracker(Map(), RunCamLikeCamera(), options);
  ToolSequenceOptions o;
  o.num_frames = 2;
  const auto frames = SimulateToolSequence(o, RunCamLikeCamera(), SyntheticBeamMap().markers);
  const TrackingResult r = tracker.ProcessDetections(frames[0].detections, frames[0].timestamp);
  EXPECT_EQ(r.state, TrackingState::kLost);
  EXPECT_NE(r.message.find("full_search_interval"), std::string::npos) << r.message;
  // No detector: ProcessImage says so.
  Tracker no_detector(Map(), RunCamLikeCamera());
  const TrackingResult q = no_detector.ProcessImage(cv::Mat::zeros(720, 1280, CV_8UC1), 1.0);
  EXPECT_EQ(q.state, TrackingState::kLost);
  EXPECT_NE(q.message.find("detector"), std::string::npos);
}

TEST(Tracker, StateNames) {
  for (TrackingState s :
       {TrackingState::kTracking, TrackingState::kRelocalized, TrackingState::kLost}) {
    TrackingState back;
    ASSERT_TRUE(TrackingStateFromString(ToString(s), &back));
    EXPECT_EQ(back, s);
  }
  TrackingState unused;
  EXPECT_FALSE(TrackingStateFromString("tracked", &unused));
}

}  // namespace
}  // namespace kerf
