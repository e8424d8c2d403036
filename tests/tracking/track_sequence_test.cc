// TrackSequence (server/tracking/track_sequence.h), the loop of `kerf track`,
// `kerf bench track` and bench/tracking, and `kerf track` as a function
// (RunTrackImpl) on a short rendered drill clip against the scene's exact tag
// map.
#include "server/tracking/track_sequence.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "mapstore/map_file.h"
#include "server/core/calibration_io.h"
#include "server/core/tum_trajectory.h"
#include "tests/support/pose_error.h"
#include "tests/support/test_env.h"
#include "tools/kerf/cmd_track.h"
#include "tools/synth/ground_truth_map.h"
#include "tools/synth/scene.h"
#include "tools/synth/scene_renderer.h"

namespace kerf {
namespace {

namespace fs = std::filesystem;

struct Clip {
  Camera camera;
  std::shared_ptr<const BeamMap> map;
  std::vector<Frame> frames;  // index 0.., stamped with the scene's times
  std::vector<Rigid3d> T_beam_camera;
  std::string family;
};

// Six frames of the built-in drill approach, rendered once.
const Clip& DrillClip() {
  static const Clip clip = [] {
    Clip c;
    synth::Scene scene;
    EXPECT_TRUE(synth::BuiltinScene("drill", &scene).ok());
    scene.effects.supersampling = 2;  // faster; corners stay area-sampled
    synth::SceneRenderer renderer;
    EXPECT_TRUE(renderer.Init(scene).ok());
    c.camera = renderer.camera();
    c.map = std::make_shared<BeamMap>(synth::GroundTruthBeamMap(renderer));
    c.family = scene.tags.family;
    for (int i = 0; i < 6; ++i) {
      synth::RenderedFrame r;
      EXPECT_TRUE(renderer.Render(100 + i, &r).ok());
      c.frames.push_back({i, r.gt.timestamp, r.image, ""});
      c.T_beam_camera.push_back(r.gt.T_beam_camera);
    }
    return c;
  }();
  return clip;
}

std::unique_ptr<Tracker> MakeTracker(const Clip& clip, const Camera& camera) {
  MarkerDetectorOptions o;
  o.family = clip.family;
  std::unique_ptr<MarkerDetector> detector;
  EXPECT_TRUE(CreateMarkerDetector(o, &detector).ok());
  return std::make_unique<Tracker>(clip.map, camera, TrackerOptions{}, std::move(detector));
}

std::unique_ptr<ImageSource> Memory(const Clip& clip) {
  return MakeMemoryImageSource(std::make_shared<const std::vector<Frame>>(clip.frames), "clip");
}

TEST(TrackSequence, TracksEveryFrameAndCountsStatesAndTimes) {
  const Clip& clip = DrillClip();
  ASSERT_EQ(clip.frames.size(), 6u);
  auto tracker = MakeTracker(clip, clip.camera);
  auto source = Memory(clip);
  std::vector<double> seen;
  TrackSequenceSummary summary;
  const Status s = TrackSequence(
      {}, tracker.get(), source.get(),
      [&](const Frame& frame, const TrackingResult& r) {
        seen.push_back(frame.timestamp);
        EXPECT_TRUE(r.has_pose()) << "frame " << frame.index << ": " << r.message;
        if (r.has_pose()) {
          EXPECT_LT(testing::PositionErrorMm(r.T_beam_camera, clip.T_beam_camera[frame.index]),
                    1.0);
          EXPECT_LT(testing::RotationErrorDeg(r.T_beam_camera, clip.T_beam_camera[frame.index]),
                    0.2);
        }
        return Status::Ok();
      },
      &summary);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(summary.frames, 6);
  EXPECT_EQ(summary.relocalized, 1);  // the first frame: no motion yet
  EXPECT_EQ(summary.tracking, 5);
  EXPECT_EQ(summary.lost, 0);
  EXPECT_DOUBLE_EQ(summary.coverage_percent(), 100.0);
  EXPECT_GT(summary.mean_markers_used(), 4.0);
  EXPECT_GE(summary.full_frame_searches, 1);
  ASSERT_EQ(summary.cpu_ms.size(), 6u);
  ASSERT_EQ(summary.detect_and_pose_ms.size(), 6u);
  for (size_t i = 0; i < 6; ++i) {
    EXPECT_GT(summary.cpu_ms[i], 0.0);
    EXPECT_DOUBLE_EQ(summary.detect_and_pose_ms[i], summary.detect_ms[i] + summary.pose_ms[i]);
    EXPECT_DOUBLE_EQ(seen[i], clip.frames[i].timestamp);
  }
}

TEST(TrackSequence, StopsAtMaxFramesAndTakesGivenTimestamps) {
  const Clip& clip = DrillClip();
  auto tracker = MakeTracker(clip, clip.camera);
  auto source = Memory(clip);
  TrackSequenceOptions options;
  options.max_frames = 3;
  options.timestamps = {50.0, 50.1, 50.2, 50.3, 50.4, 50.5};
  std::vector<double> seen;
  TrackSequenceSummary summary;
  ASSERT_TRUE(TrackSequence(
                  options, tracker.get(), source.get(),
                  [&](const Frame&, const TrackingResult& r) {
                    seen.push_back(r.timestamp);
                    return Status::Ok();
                  },
                  &summary)
                  .ok());
  EXPECT_EQ(summary.frames, 3);
  EXPECT_EQ(seen, (std::vector<double>{50.0, 50.1, 50.2}));
}

TEST(TrackSequence, ErrorsNameTheInputAndKeepWhatWasTracked) {
  const Clip& clip = DrillClip();
  {
    // Too few timestamps: the frames before the first without one are tracked.
    auto tracker = MakeTracker(clip, clip.camera);
    auto source = Memory(clip);
    TrackSequenceOptions options;
    options.timestamps = {1.0, 1.1};
    options.timestamps_name = "gt.tum";
    TrackSequenceSummary summary;
    const Status s = TrackSequence(options, tracker.get(), source.get(), nullptr, &summary);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message().find("gt.tum: has 2 lines"), std::string::npos) << s.message();
    EXPECT_EQ(summary.frames, 2);
  }
  {
    // A calibration for another size: refused before any frame is tracked.
    Camera other = clip.camera;
    other.width /= 2;
    auto tracker = MakeTracker(clip, other);
    auto source = Memory(clip);
    TrackSequenceOptions options;
    options.input_name = "frames/";
    options.calibration_name = "half.yml";
    TrackSequenceSummary summary;
    const Status s = TrackSequence(options, tracker.get(), source.get(), nullptr, &summary);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message().find("frames/: frame 0 is"), std::string::npos) << s.message();
    EXPECT_NE(s.message().find("half.yml is for"), std::string::npos) << s.message();
    EXPECT_EQ(summary.frames, 0);
  }
  {
    // The caller's error stops the sequence after that frame.
    auto tracker = MakeTracker(clip, clip.camera);
    auto source = Memory(clip);
    TrackSequenceSummary summary;
    const Status s = TrackSequence(
        {}, tracker.get(), source.get(),
        [](const Frame& frame, const TrackingResult&) {
          return frame.index == 1 ? Status::Error("disk full") : Status::Ok();
        },
        &summary);
    EXPECT_EQ(s.message(), "disk full");
    EXPECT_EQ(summary.frames, 2);
  }
}

// `kerf track` end to end as a function: a PNG folder, the map file, the
// calibration and the ground-truth stamps in; poses, stats and the frame log
// out.
TEST(TrackCommand, WritesPosesStatsAndFrameLog) {
  const Clip& clip = DrillClip();
  const fs::path dir = testing::TempDir();
  fs::create_directories(dir / "frames");
  std::vector<TumPose> stamps;
  for (const Frame& f : clip.frames) {
    char name[32];
    std::snprintf(name, sizeof(name), "%03lld.png", static_cast<long long>(f.index));
    ASSERT_TRUE(cv::imwrite((dir / "frames" / name).string(), f.image));
    TumPose p;
    p.timestamp = f.timestamp;
    p.T = clip.T_beam_camera[f.index];
    stamps.push_back(p);
  }
  ASSERT_TRUE(WriteMapFile((dir / "beam.kmap").string(), *clip.map).ok());
  ASSERT_TRUE(WriteCalibration((dir / "calib.yml").string(), clip.camera).ok());
  ASSERT_TRUE(WriteTumTrajectory((dir / "gt.tum").string(), stamps).ok());

  cli::TrackCommandOptions o;
  o.map_path = (dir / "beam.kmap").string();
  o.input = (dir / "frames").string();
  o.calib_path = (dir / "calib.yml").string();
  o.out_path = (dir / "poses.tum").string();
  o.stats_path = (dir / "stats.json").string();
  o.frame_log_path = (dir / "frames.jsonl").string();
  o.timestamps_path = (dir / "gt.tum").string();
  o.quiet = true;
  ASSERT_EQ(cli::RunTrackImpl(o), 0);

  std::vector<TumPose> poses;
  ASSERT_TRUE(ReadTumTrajectory(o.out_path, &poses).ok());
  std::vector<std::string> columns;
  bool sidecar = false;
  ASSERT_TRUE(ReadTumSidecar(o.out_path, &poses, &columns, &sidecar).ok());
  EXPECT_TRUE(sidecar);
  EXPECT_EQ(columns, TrackingTumColumnNames());
  ASSERT_EQ(poses.size(), 6u);
  for (size_t i = 0; i < poses.size(); ++i) {
    EXPECT_DOUBLE_EQ(poses[i].timestamp, stamps[i].timestamp);
    EXPECT_LT(testing::PositionErrorMm(poses[i].T, stamps[i].T), 1.0);
    ASSERT_EQ(poses[i].extra.size(), 3u);  // markers_used rms_px state
    EXPECT_TRUE(poses[i].extra[2] == "tracking" || poses[i].extra[2] == "relocalized");
  }
  nlohmann::json stats;
  std::ifstream(o.stats_path) >> stats;
  EXPECT_EQ(stats["frames"], 6);
  EXPECT_EQ(stats["tracking"].get<int>() + stats["relocalized"].get<int>(), 6);
  EXPECT_DOUBLE_EQ(stats["coverage_percent"].get<double>(), 100.0);
  for (const char* key : {"count", "mean", "median", "p90", "p99", "max"}) {
    EXPECT_TRUE(stats["latency_ms"]["detect_and_pose"].contains(key)) << key;
  }
  EXPECT_EQ(stats["latency_ms"]["detect"]["count"], 6);
  std::ifstream log(o.frame_log_path);
  int lines = 0;
  for (std::string line; std::getline(log, line); ++lines) {
    EXPECT_EQ(nlohmann::json::parse(line)["frame"], lines);
  }
  EXPECT_EQ(lines, 6);

  // Options that cannot work are refused before anything is read or written.
  cli::TrackCommandOptions bad = o;
  bad.out_path = (dir / "bad.tum").string();
  bad.tracker.max_rms_px = 0;
  EXPECT_EQ(cli::RunTrackImpl(bad), 1);
  EXPECT_FALSE(fs::exists(dir / "bad.tum"));
}

}  // namespace
}  // namespace kerf
