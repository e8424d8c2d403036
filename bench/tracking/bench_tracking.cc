// Tracking latency per frame at 1280x720: detection + pose, ROI tracking
// against full-frame search, and the pose solve alone, on rendered fabrication
// frames (tools/synth "drill" unless KERF_TRACKING_SCENE names another
// built-in scene). Frames are rendered once at start-up (KERF_TRACKING_FRAMES,
// default 16). Per-frame thread-CPU percentiles are reported as counters
// (median_ms, p99_ms), so a loaded machine still gives one-core figures; the
// "cameras_at_30fps_per_core" counter is 1000 / (30 * mean CPU ms).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdlib>
#include <ctime>
#include <memory>
#include <string>
#include <vector>

#include "bench/tracking/rendered_clip.h"
#include "server/core/sample_stats.h"
#include "server/markers/marker_detector.h"
#include "server/markers/stag_detector.h"
#include "server/tracking/multi_marker_pnp.h"
#include "server/tracking/tracker.h"

namespace kerf {
namespace {

double ThreadCpuMs() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

struct Clip : bench::RenderedClip {
  std::string error;
};

const Clip& GetClip() {
  static const Clip clip = [] {
    Clip c;
    const char* scene_env = std::getenv("KERF_TRACKING_SCENE");
    const char* frames_env = std::getenv("KERF_TRACKING_FRAMES");
    const std::string name = scene_env && *scene_env ? scene_env : "drill";
    const int frames = frames_env && *frames_env ? std::max(2, std::atoi(frames_env)) : 16;
    const Status s = bench::RenderClip(name, frames, &c);
    if (!s.ok()) c.error = s.message();
    return c;
  }();
  return clip;
}

// KERF_TRACKING_DETECTOR_CAMERA=1: the detector gets the lens (as in kerfd).
std::unique_ptr<MarkerDetector> Detector(const Clip& clip) {
  const char* env = std::getenv("KERF_TRACKING_DETECTOR_CAMERA");
  std::unique_ptr<MarkerDetector> d;
  if (!bench::MakeDetector(clip, env && std::atoi(env) != 0, &d).ok()) return nullptr;
  return d;
}

// Plays the clip forward and backward (ping-pong keeps the motion continuous
// for the ROI path); time runs on so the prediction stays meaningful.
void RunTracker(benchmark::State& state, int full_search_interval, int max_roi_markers = 0) {
  const Clip& clip = GetClip();
  if (!clip.error.empty() || clip.images.size() < 2) {
    state.SkipWithError(("no clip: " + clip.error).c_str());
    return;
  }
  TrackerOptions options;
  options.full_search_interval = full_search_interval;
  options.max_roi_markers = max_roi_markers;
  Tracker tracker(clip.map, clip.camera, options, Detector(clip));
  const int n = static_cast<int>(clip.images.size());
  std::vector<double> cpu_ms;
  int64_t frame = 0, tracked = 0, markers = 0, full = 0;
  double t = clip.timestamps.front();
  const double dt = clip.timestamps[1] - clip.timestamps[0];
  for (auto _ : state) {
    const int index = bench::PingPongIndex(frame, n);
    const double start = ThreadCpuMs();
    const TrackingResult r = tracker.ProcessImage(clip.images[index], t);
    cpu_ms.push_back(ThreadCpuMs() - start);
    benchmark::DoNotOptimize(r.T_beam_camera);
    tracked += r.has_pose() ? 1 : 0;
    markers += r.markers_used();
    full += r.full_frame_search ? 1 : 0;
    ++frame;
    t += dt;
  }
  double mean = 0;
  for (double x : cpu_ms) mean += x;
  mean /= std::max<size_t>(1, cpu_ms.size());
  state.counters["median_ms"] = Percentile(cpu_ms, 0.5);
  state.counters["p99_ms"] = Percentile(cpu_ms, 0.99);
  state.counters["cameras_at_30fps_per_core"] = mean > 0 ? 1000.0 / (30.0 * mean) : 0.0;
  state.counters["tracked_pct"] = 100.0 * tracked / std::max<int64_t>(1, frame);
  state.counters["tags"] = double(markers) / std::max<int64_t>(1, frame);
  state.counters["full_search_pct"] = 100.0 * full / std::max<int64_t>(1, frame);
}

// The tracker's defaults (ROI tracking, full-frame search every
// TrackerOptions::full_search_interval frames).
void BM_TrackRoi(benchmark::State& state) {
  RunTracker(state, TrackerOptions{}.full_search_interval);
}
// Full-frame search every range(0) frames.
void BM_TrackRoiInterval(benchmark::State& state) {
  RunTracker(state, static_cast<int>(state.range(0)));
}
void BM_TrackFullFrame(benchmark::State& state) { RunTracker(state, 1); }
// ROI limited to the 12 largest predicted tags.
void BM_TrackRoi12(benchmark::State& state) {
  RunTracker(state, TrackerOptions{}.full_search_interval, 12);
}

// Where the ROI detection time goes: for each clip frame the tracker's ROI
// plan (margin = range(0) / 100 of the tag side), then the STag detector on
// each region (merged when the box is at most range(1) / 100 times the area
// covered), counting regions, searched area, quad candidates, refined
// candidates (the per-candidate edge fit dominates) and decoded tags.
void BM_RoiAnatomy(benchmark::State& state) {
  const Clip& clip = GetClip();
  if (!clip.error.empty()) {
    state.SkipWithError("no clip");
    return;
  }
  MarkerDetectorOptions o;
  o.family = clip.map->family;
  std::unique_ptr<StagDetector> stag;
  if (!StagDetector::Create(o, &stag).ok()) {
    state.SkipWithError("no STag detector");
    return;
  }
  TrackerOptions options;
  options.roi_margin = state.range(0) / 100.0;
  options.roi_merge_max_waste = state.range(1) / 100.0;
  Tracker tracker(clip.map, clip.camera, options, Detector(clip));
  const int n = static_cast<int>(clip.images.size());
  const double dt = clip.timestamps[1] - clip.timestamps[0];
  double t = clip.timestamps.front();
  int64_t frames = 0, regions = 0, candidates = 0, refined = 0, decoded = 0, predicted = 0;
  double area = 0.0, cpu = 0.0, plan_cpu = 0.0;
  for (auto _ : state) {
    const int index = bench::PingPongIndex(frames, n);
    std::vector<cv::Rect> plan;
    std::vector<int> ids;
    const double plan_start = ThreadCpuMs();
    const bool planned = tracker.PlanRegions(t, &plan, &ids);
    plan_cpu += ThreadCpuMs() - plan_start;
    if (planned) {
      const double start = ThreadCpuMs();
      for (const cv::Rect& r : plan) {
        benchmark::DoNotOptimize(stag->Detect(clip.images[index](r)));
        candidates += stag->last_counts().candidates;
        refined += stag->last_counts().refined;
        decoded += stag->last_counts().decoded;
        area += r.area();
      }
      cpu += ThreadCpuMs() - start;
      regions += static_cast<int64_t>(plan.size());
      predicted += static_cast<int64_t>(ids.size());
    }
    tracker.ProcessImage(clip.images[index], t);  // keeps the motion model going
    ++frames;
    t += dt;
  }
  const double f = static_cast<double>(std::max<int64_t>(1, frames));
  state.counters["roi_ms"] = cpu / f;
  state.counters["plan_ms"] = plan_cpu / f;
  state.counters["regions"] = regions / f;
  state.counters["predicted"] = predicted / f;
  state.counters["area_pct"] = 100.0 * area / f / (clip.camera.width * clip.camera.height);
  state.counters["candidates"] = candidates / f;
  state.counters["refined"] = refined / f;
  state.counters["decoded"] = decoded / f;
}

void BM_DetectFullFrame(benchmark::State& state) {
  const Clip& clip = GetClip();
  auto detector = clip.error.empty() ? Detector(clip) : nullptr;
  if (!detector) {
    state.SkipWithError("no clip or detector");
    return;
  }
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(detector->Detect(clip.images[i++ % clip.images.size()]));
  }
}

// The pose solve alone on the clip's detections, with and without a prior
// (relocalization tries every marker's two IPPE solutions).
void BM_MultiMarkerPose(benchmark::State& state) {
  const Clip& clip = GetClip();
  auto detector = clip.error.empty() ? Detector(clip) : nullptr;
  if (!detector) {
    state.SkipWithError("no clip or detector");
    return;
  }
  std::vector<std::vector<MarkerCorrespondence>> corr;
  std::vector<Rigid3d> poses;
  for (const cv::Mat& image : clip.images) {
    corr.push_back(MatchDetectionsToMap(*clip.map, detector->Detect(image)));
    MultiMarkerPnpResult r;
    if (!EstimateMultiMarkerPose({}, clip.camera, corr.back(), nullptr, &r).ok()) {
      state.SkipWithError("a clip frame has no pose");
      return;
    }
    poses.push_back(r.T_beam_camera);
  }
  const bool with_prior = state.range(0) != 0;
  size_t i = 0;
  int64_t markers = 0;
  for (auto _ : state) {
    const size_t k = i++ % corr.size();
    MultiMarkerPnpResult r;
    benchmark::DoNotOptimize(
        EstimateMultiMarkerPose({}, clip.camera, corr[k], with_prior ? &poses[k] : nullptr, &r));
    markers += static_cast<int64_t>(corr[k].size());
  }
  state.counters["tags"] = double(markers) / std::max<int64_t>(1, state.iterations());
}

BENCHMARK(BM_TrackRoi)->Unit(benchmark::kMillisecond)->Iterations(240);
BENCHMARK(BM_TrackRoiInterval)
    ->Arg(15)
    ->Arg(60)
    ->Arg(120)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(240);
BENCHMARK(BM_TrackRoi12)->Unit(benchmark::kMillisecond)->Iterations(120);
BENCHMARK(BM_TrackFullFrame)->Unit(benchmark::kMillisecond)->Iterations(60);
BENCHMARK(BM_RoiAnatomy)
    ->Args({30, 125})
    ->Args({10, 125})
    ->Args({30, 100})
    ->Args({15, 100})
    ->Args({30, 300})
    ->Iterations(120)
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_DetectFullFrame)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_MultiMarkerPose)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace kerf

BENCHMARK_MAIN();
