// Hybrid keypoints against rendered ground truth (tools/synth): frames are
// rendered in memory, tags detected by the real STag detector, and the map
// built with and without images (keypoints on / off).
//
// The builtin `sparse-3m-mapping` scene is mapped as rendered: the wood has
// knots, flecks and uneven growth rings (tools/synth/procedural.h), ~800 ORB
// corners per 1280x720 frame on the tag-free middle of the beam. (Before,
// the grain was lines only, ~5 corners a frame, and this test textured the
// middle with foreign STag patches instead.)
#include <gtest/gtest.h>

#include <sys/resource.h>
#include <Eigen/Geometry>

#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <vector>

#include "server/markers/marker_detector.h"
#include "server/slam/map_evaluation.h"
#include "server/slam/segmented_map_builder.h"
#include "tools/synth/ground_truth_map.h"
#include "tools/synth/scene.h"
#include "tools/synth/scene_renderer.h"

namespace kerf {
namespace {

struct RenderedRun {
  Camera camera;
  std::vector<MapMarker> truth;  // every tag of the scene
  std::vector<int64_t> index;
  std::vector<double> timestamp;
  std::vector<Rigid3d> T_beam_camera;
  std::vector<cv::Mat> images;
  std::vector<std::vector<MarkerObservation>> observations;  // all detected ids
};

// A 640x360 camera (the default pinhole scaled by 1/2) keeps rendering cheap.
Camera HalfCamera() {
  const Camera full = synth::DefaultPinholeCamera();
  std::vector<double> distortion(full.params.begin() + 4,
                                 full.params.begin() + 4 + full.num_distortion);
  return Camera::Pinhole(full.width / 2, full.height / 2, full.fx() / 2, full.fy() / 2,
                         (full.cx() + 0.5) / 2 - 0.5, (full.cy() + 0.5) / 2 - 0.5, distortion);
}

void Render(const synth::Scene& scene, int first, int last, int every, RenderedRun* run) {
  synth::SceneRenderer renderer;
  ASSERT_TRUE(renderer.Init(scene).ok());
  std::unique_ptr<MarkerDetector> detector;
  ASSERT_TRUE(CreateMarkerDetector(MarkerDetectorOptions(), &detector).ok());
  run->camera = scene.camera;
  run->truth = synth::GroundTruthBeamMap(renderer).markers;
  for (int i = first; i <= last; i += every) {
    synth::RenderedFrame frame;
    ASSERT_TRUE(renderer.Render(i, &frame).ok());
    std::vector<MarkerObservation> obs;
    for (const MarkerDetection& d : detector->Detect(frame.image)) obs.push_back({d.id, d.corners});
    run->index.push_back(i);
    run->timestamp.push_back(frame.gt.timestamp);
    run->T_beam_camera.push_back(frame.gt.T_beam_camera);
    run->images.push_back(frame.image);
    run->observations.push_back(std::move(obs));
  }
}

bool InRanges(int id, const std::vector<std::pair<int, int>>& ranges) {
  for (const auto& r : ranges) {
    if (id >= r.first && id <= r.second) return true;
  }
  return ranges.empty();
}

struct RunResult {
  Status status;
  BeamMap map;
  SegmentedMappingReport report;
  double add_frame_cpu_ms = 0.0;  // per frame, CPU (mapping only: detection excluded)
  double finish_cpu_s = 0.0;      // global BA, quality check, trajectory
};

double CpuSeconds() {
  rusage u;
  getrusage(RUSAGE_THREAD, &u);
  return u.ru_utime.tv_sec + u.ru_stime.tv_sec + 1e-6 * (u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

RunResult Map(const RenderedRun& run, const MapBuilderOptions& builder, bool images) {
  const double cpu0 = CpuSeconds();
  SegmentedMapBuilderOptions options;
  options.builder = builder;
  SegmentedMapBuilder mapper(run.camera, options);
  for (size_t f = 0; f < run.index.size(); ++f) {
    mapper.AddFrame(run.index[f], run.timestamp[f], run.observations[f],
                    images ? run.images[f] : cv::Mat());
  }
  RunResult r;
  r.add_frame_cpu_ms = 1e3 * (CpuSeconds() - cpu0) / double(run.index.size());
  const double cpu1 = CpuSeconds();
  r.status = mapper.Finish(&r.map, &r.report);
  r.finish_cpu_s = CpuSeconds() - cpu1;
  return r;
}

// Markers of the beam detected in at least 3 frames: what a map can hold.
std::vector<MapMarker> Mappable(const RenderedRun& run,
                                const std::vector<std::pair<int, int>>& ranges) {
  std::map<int, int> seen;
  for (const auto& obs : run.observations) {
    for (const MarkerObservation& o : obs) ++seen[o.marker_id];
  }
  std::vector<MapMarker> out;
  for (const MapMarker& m : run.truth) {
    if (InRanges(m.id, ranges) && seen[m.id] >= 3) out.push_back(m);
  }
  return out;
}

double AteMm(const RunResult& r, const RenderedRun& run) {
  std::vector<StampedPose> est, gt;
  for (const TrajectoryPose& p : r.report.trajectory) est.push_back({p.timestamp, p.T_beam_camera});
  for (size_t f = 0; f < run.index.size(); ++f)
    gt.push_back({run.timestamp[f], run.T_beam_camera[f]});
  TrajectoryErrorStats ate;
  if (!AbsoluteTrajectoryError(est, gt, 1e-3, &ate).ok()) return -1;
  return ate.ate_rms * 1e3;
}

Eigen::Vector3d Centre(const MapMarker& m) {
  return 0.25 * (m.corners[0] + m.corners[1] + m.corners[2] + m.corners[3]);
}

// The paper's Fig. 7 case, the builtin scene `sparse-3m-mapping` as is (3 m
// beam, tags only within 0.3 m of each end, 1280x720): its first end-to-end
// pass (frames 0..299 of 600) at 15 frames/s. Marker-only mapping loses track
// in the untagged 2.4 m and keeps one end; with keypoints one map holds both
// ends, each end as accurate as a marker-only map, their relative placement
// carrying the drift of 2.4 m of keypoint tracking (bench/bridging measures
// the whole sweep; docs/benchmarks/mapping.md, "Bridging a 3 m beam").
TEST(KeypointMapping, BridgesTheTagFreeMiddleOfTheBuiltin3mBeam) {
  synth::Scene scene;
  ASSERT_TRUE(synth::BuiltinScene("sparse-3m-mapping", &scene).ok());
  RenderedRun run;
  Render(scene, 0, 299, 2, &run);
  if (HasFatalFailure()) return;
  const std::vector<MapMarker> mappable = Mappable(run, {});
  std::map<int, const MapMarker*> truth;
  int mappable_low = 0, mappable_high = 0;
  std::vector<MapMarker> low, high;
  for (const MapMarker& m : mappable) {
    truth[m.id] = &m;
    (Centre(m).x() < 0 ? low : high).push_back(m);
  }
  mappable_low = int(low.size());
  mappable_high = int(high.size());
  ASSERT_GT(mappable_low, 10);
  ASSERT_GT(mappable_high, 10);
  auto ends_of = [&](const BeamMap& map, int* n_low, int* n_high) {
    *n_low = *n_high = 0;
    for (const MapMarker& m : map.markers) {
      auto it = truth.find(m.id);
      if (it != truth.end()) (Centre(*it->second).x() < 0 ? *n_low : *n_high)++;
    }
  };

  const RunResult off = Map(run, MapBuilderOptions(), /*images=*/false);
  ASSERT_TRUE(off.status.ok()) << off.status.message();
  int off_low = 0, off_high = 0;
  ends_of(off.map, &off_low, &off_high);

  const RunResult on = Map(run, MapBuilderOptions(), /*images=*/true);
  ASSERT_TRUE(on.status.ok()) << on.status.message();
  int on_low = 0, on_high = 0;
  ends_of(on.map, &on_low, &on_high);
  CornerErrorStats e, e_low, e_high;
  ASSERT_TRUE(MarkerCornerError(on.map.markers, mappable, &e).ok());
  ASSERT_TRUE(MarkerCornerError(on.map.markers, low, &e_low).ok());
  ASSERT_TRUE(MarkerCornerError(on.map.markers, high, &e_high).ok());
  // Length: the two mapped tags farthest apart along the beam, one per end.
  const MapMarker *lo = nullptr, *hi = nullptr;
  for (const MapMarker& m : on.map.markers) {
    auto it = truth.find(m.id);
    if (it == truth.end()) continue;
    if (!lo || Centre(*it->second).x() < Centre(*truth[lo->id]).x()) lo = &m;
    if (!hi || Centre(*it->second).x() > Centre(*truth[hi->id]).x()) hi = &m;
  }
  ASSERT_TRUE(lo && hi);
  const double true_length = (Centre(*truth[hi->id]) - Centre(*truth[lo->id])).norm();
  const double length_error = (Centre(*hi) - Centre(*lo)).norm() - true_length;
  std::printf(
      "  CPU per frame (AddFrame, detection excluded): %.2f ms markers only, %.2f ms "
      "keypoints; Finish %.2f s / %.2f s\n",
      off.add_frame_cpu_ms, on.add_frame_cpu_ms, off.finish_cpu_s, on.finish_cpu_s);
  std::printf(
      "builtin 3 m beam, first pass, %zu frames: mappable %d + %d\n"
      "  markers only: %d + %d mapped, %d segments (%d merged)\n"
      "  keypoints:    %d + %d mapped, %d segments (%d merged), %d frames from keypoints, "
      "corner RMS %.2f mm max %.2f mm, each end %.3f / %.3f mm, length error %.2f mm over "
      "%.3f m, ATE %.1f mm\n",
      run.index.size(), mappable_low, mappable_high, off_low, off_high, off.report.segments,
      off.report.segments_merged, on_low, on_high, on.report.segments, on.report.segments_merged,
      on.report.base.frames_tracked_by_keypoints, e.rms * 1e3, e.max * 1e3, e_low.rms * 1e3,
      e_high.rms * 1e3, length_error * 1e3, true_length, AteMm(on, run));

  // Markers only: one end is missing (the far end cannot be merged).
  EXPECT_TRUE(off_low == 0 || off_high == 0);
  // Keypoints: both ends in one map, nearly every mappable marker of them
  // (measured 15 + 14 of 15 + 14, 98 of 150 frames tracked from keypoints).
  EXPECT_GE(on_low, int(0.8 * mappable_low));
  EXPECT_GE(on_high, int(0.8 * mappable_high));
  EXPECT_GT(on.report.base.frames_tracked_by_keypoints, 50);
  // Each end is as accurate as a marker-only map (0.02-0.05 mm measured).
  EXPECT_LT(e_low.rms, 0.3e-3);
  EXPECT_LT(e_high.rms, 0.3e-3);
  // The gap: the drift of 2.4 m of keypoint tracking is mostly scale (bend
  // 0.5-1.4 mm), set by the few frames leaving the last tags and carried
  // across. Measured at the defaults: length error -1.2 mm (corner RMS
  // 0.7 mm), +1.9 mm (1.1 mm) under a pending keyframe-policy change; but
  // 5-50 mm with small changes of the options (features, parallax, marker
  // weight, keyframe gap; 9 of 18 variants above 10 mm, see
  // docs/benchmarks/mapping.md "Bridging a 3 m beam"). 10 mm (0.37 % of
  // 2.7 m) keeps the bridge in the good regime; RMS is about half of it.
  EXPECT_LT(std::abs(length_error), 10e-3);
  EXPECT_LT(e.rms, 5e-3);
}

// Background keypoints (the workshop floor and walls behind a tag-rich
// beam) must not change the map: with >= tau_m tags in view their weight is
// 0, and the depth test keeps floor points out of the landmarks.
TEST(KeypointMapping, BackgroundKeypointsDoNotChangeATagRichMap) {
  synth::Scene scene;
  ASSERT_TRUE(synth::BuiltinScene("workshop-mapping", &scene).ok());
  ASSERT_EQ(scene.background, "workshop");
  scene.camera = HalfCamera();
  scene.effects.supersampling = 1;
  RenderedRun run;
  Render(scene, 0, 299, 4, &run);
  if (HasFatalFailure()) return;
  const std::vector<MapMarker> mappable = Mappable(run, {});
  const RunResult off = Map(run, MapBuilderOptions(), /*images=*/false);
  ASSERT_TRUE(off.status.ok()) << off.status.message();
  CornerErrorStats e_off;
  ASSERT_TRUE(MarkerCornerError(off.map.markers, mappable, &e_off).ok());
  // tau_m = 3 (default): every keyframe sees >= 3 tags, keypoints weigh 0
  // and the map is the marker-only map. tau_m = 12: keyframes with fewer
  // than 12 tags give keypoints (background included) some weight.
  for (double tau_m : {3.0, 12.0}) {
    SCOPED_TRACE(tau_m);
    MapBuilderOptions options;
    options.keypoints.tau_m = tau_m;
    const RunResult on = Map(run, options, /*images=*/true);
    ASSERT_TRUE(on.status.ok()) << on.status.message();
    CornerErrorStats e_on;
    ASSERT_TRUE(MarkerCornerError(on.map.markers, mappable, &e_on).ok());
    // Same first marker, same frame: compare the two maps corner by corner.
    std::map<int, const MapMarker*> by_id;
    for (const MapMarker& m : off.map.markers) by_id[m.id] = &m;
    double max_shift = 0.0;
    int common = 0;
    for (const MapMarker& m : on.map.markers) {
      auto it = by_id.find(m.id);
      if (it == by_id.end()) continue;
      ++common;
      for (int c = 0; c < 4; ++c)
        max_shift = std::max(max_shift, (m.corners[c] - it->second->corners[c]).norm());
    }
    // Keypoints in the beam's box (ground-truth frame, rigid fit on the corners).
    Eigen::Matrix3Xd src(3, 4 * on.map.markers.size()), dst(3, 4 * on.map.markers.size());
    int n = 0;
    for (const MapMarker& m : on.map.markers) {
      for (const MapMarker& t : run.truth) {
        if (t.id != m.id) continue;
        for (int c = 0; c < 4; ++c, ++n) {
          src.col(n) = m.corners[c];
          dst.col(n) = t.corners[c];
        }
      }
    }
    const Eigen::Matrix4d T = Eigen::umeyama(src.leftCols(n), dst.leftCols(n), false);
    const Eigen::Vector3d half = scene.beam_size / 2 + Eigen::Vector3d::Constant(0.01);
    int inside = 0;
    for (const Keypoint& k : on.map.keypoints) {
      const Eigen::Vector3d p = (T * k.position_beam.homogeneous()).head<3>();
      inside += (p.array().abs() <= half.array()).all();
    }
    std::printf(
        "tag-rich 1 m beam, %zu frames, tau_m %.0f: markers %zu (off) / %zu (on), corner RMS "
        "%.3f / %.3f mm, max corner shift between the maps %.3f mm, %zu keypoints, %d within "
        "1 cm of the beam, %d keypoint residuals in the global BA\n",
        run.index.size(), tau_m, off.map.markers.size(), on.map.markers.size(), e_off.rms * 1e3,
        e_on.rms * 1e3, max_shift * 1e3, on.map.keypoints.size(), inside,
        on.report.base.global_ba.num_keypoint_observations);
    std::printf("  CPU per frame (AddFrame): %.2f ms markers only, %.2f ms keypoints\n",
                off.add_frame_cpu_ms, on.add_frame_cpu_ms);
    EXPECT_EQ(common, int(off.map.markers.size()));
    EXPECT_LT(max_shift, tau_m == 3.0 ? 1e-6 : 0.2e-3);  // measured 0 / 0.06 mm
    EXPECT_LT(e_on.rms, e_off.rms + 0.02e-3);
    EXPECT_GE(inside, 0.9 * on.map.keypoints.size());
  }
}

}  // namespace
}  // namespace kerf
