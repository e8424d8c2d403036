// Mapping on rendered sweeps (tools/synth): every configuration of issue 4's
// "Measure and record" is rendered with the synthetic workshop renderer,
// mapped with Kerf's own pipeline (STag detector + SegmentedMapBuilder through
// MapFromImages, what `kerf map` and kerfd run) and evaluated against the
// renderer's gt_markers.yml and gt_poses.tum:
//   - marker-corner RMS / max after a rigid alignment (map_evaluation.h);
//   - ATE RMS of every frame localized in the final map;
//   - CPU time per frame of detection and of mapping (one thread: OpenCV's
//     thread pool is off, Ceres runs single-threaded), and of Finish();
//   - merge: the first and second halves of a sweep mapped separately and
//     merged (map_merge.h), against ground truth and the single-pass map;
//   - rolling shutter: fast sweeps with a global shutter and with ~30 us per
//     row on a 1 m and a 3 m beam; "bend" = the largest distance of a mapped
//     tag centre from its true position across the beam axis (y, z) after the
//     rigid alignment.
// Renders are cached as `kerf synth` output folders (frames/*.png,
// gt_poses.tum, gt_markers.yml, ...) under --cache, keyed by the scene JSON,
// so re-runs only map. Prints markdown tables.
//
//   bench_mapping_rendered [--cache DIR] [--only SUBSTRING] [--no-rs] [--no-merge]
//   (--kf-fraction, --kf-gap (tag-rich), --lba-every, --tag-rich MARKERS
//   (1000000: the old policy everywhere), --local-window, --local-iterations
//   override the mapping defaults, for keyframe-policy experiments)
#include <sys/resource.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <set>
#include <string>
#include <vector>

#include "bench/support/bench_clock.h"
#include "server/core/tum_trajectory.h"
#include "server/markers/marker_detector.h"
#include "server/slam/bundle_adjustment.h"
#include "server/slam/map_builder.h"
#include "server/slam/map_evaluation.h"
#include "server/slam/map_from_images.h"
#include "server/slam/map_merge.h"
#include "tools/synth/scene.h"
#include "tools/synth/scene_renderer.h"
#include "tools/synth/sequence.h"

namespace kerf {
namespace {

namespace fs = std::filesystem;

using bench::LoadAverage;
using bench::ProcessCpuSeconds;
using bench::ThreadCpuSeconds;

// One rendered sequence: a scene and which of its frames are used.
struct Config {
  std::string name;  // also names the render cache folder
  synth::Scene scene;
  int every = 1;      // render every k-th frame of the trajectory
  std::string label;  // printed instead of `name` when set
  const std::string& Label() const { return label.empty() ? name : label; }
};

struct Sequence {
  Camera camera;
  std::string family;
  double tag_size = 0.0;
  double beam_length = 0.0;
  std::vector<cv::Mat> images;
  std::vector<TumPose> poses;     // gt_poses.tum, one per image
  std::vector<MapMarker> truth;   // gt_markers.yml
  int mappable = 0;               // tags fully in view (>= 90 %) in >= 3 used frames
  double render_cpu_seconds = 0;  // 0 when read from the cache
};

synth::Scene Builtin(const std::string& name) {
  synth::Scene s;
  const Status st = synth::BuiltinScene(name, &s);
  if (!st.ok()) {
    std::fprintf(stderr, "%s\n", st.message().c_str());
    std::exit(2);
  }
  return s;
}

// Renders into the cache folder unless a complete render of the same scene
// is there (gt_corners.jsonl is written last), then reads it back.
Status LoadOrRender(const Config& config, const std::string& cache_root, Sequence* out) {
  const std::string json = synth::SceneToJson(config.scene);
  char key[32];
  std::snprintf(key, sizeof(key), "%016zx-e%d", std::hash<std::string>()(json), config.every);
  std::string slug = config.name;
  for (char& c : slug) {
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  }
  fs::path dir = fs::path(cache_root) / (slug + "-" + key);
  Sequence seq;
  synth::SequenceOptions options;
  options.every = config.every;
  if (!fs::exists(dir / "gt_corners.jsonl")) {
    // A render by an older renderer whose scene JSON lacked fields added
    // since (with their defaults) is the same scene: reuse it. (The cache
    // does not track renderer changes; delete it after changing the renderer.)
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(cache_root, ec)) {
      const std::string n = e.path().filename().string();
      const std::string suffix = "-e" + std::to_string(config.every);
      if (n.rfind(slug + "-", 0) != 0 || n.size() < suffix.size() ||
          n.compare(n.size() - suffix.size(), suffix.size(), suffix) != 0 ||
          !fs::exists(e.path() / "gt_corners.jsonl")) {
        continue;
      }
      synth::Scene cached;
      if (synth::ReadScene((e.path() / "scene.json").string(), &cached).ok() &&
          synth::SceneToJson(cached) == json) {
        dir = e.path();
        break;
      }
    }
  }
  if (!fs::exists(dir / "gt_corners.jsonl")) {
    std::error_code ec;
    fs::remove_all(dir, ec);
    std::fprintf(stderr, "rendering %s into %s ...\n", config.name.c_str(), dir.c_str());
    const double t0 = ProcessCpuSeconds();
    KERF_RETURN_IF_ERROR(synth::WriteSequence(config.scene, dir.string(), options));
    seq.render_cpu_seconds = ProcessCpuSeconds() - t0;
  }
  KERF_RETURN_IF_ERROR(ReadGroundTruthMarkers((dir / "gt_markers.yml").string(), &seq.truth));
  KERF_RETURN_IF_ERROR(ReadTumTrajectory((dir / "gt_poses.tum").string(), &seq.poses));
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(dir / "frames")) {
    if (e.path().extension() == ".png") files.push_back(e.path().string());
  }
  std::sort(files.begin(), files.end());  // %06d names
  if (files.size() != seq.poses.size()) {
    return Status::Error(dir.string() + ": " + std::to_string(files.size()) + " frames but " +
                         std::to_string(seq.poses.size()) + " poses");
  }
  for (const std::string& f : files) {
    cv::Mat image = cv::imread(f, cv::IMREAD_GRAYSCALE);
    if (image.empty()) return Status::Error(f + ": cannot read");
    seq.images.push_back(image);
  }
  seq.camera = config.scene.camera;
  seq.family = config.scene.tags.family;
  seq.tag_size = config.scene.tags.size;
  seq.beam_length = config.scene.beam_size.x();
  // Ground truth visibility of the used frames (cheap: no images).
  synth::SceneRenderer renderer;
  KERF_RETURN_IF_ERROR(renderer.Init(config.scene));
  std::map<int, int> views;
  for (int index : synth::SelectedFrames(renderer.num_frames(), options)) {
    synth::FrameGroundTruth gt;
    KERF_RETURN_IF_ERROR(renderer.GroundTruth(index, &gt));
    for (const synth::TagGroundTruth& t : gt.tags) {
      if (t.corners_in_image && t.visible_fraction >= 0.9) ++views[t.id];
    }
  }
  for (const auto& [id, n] : views) seq.mappable += n >= 3;
  *out = std::move(seq);
  return Status::Ok();
}

// The sequence's frames [begin, end) from memory.
class MemorySource : public ImageSource {
 public:
  MemorySource(const Sequence& seq, size_t begin, size_t end)
      : seq_(seq), next_(begin), end_(std::min(end, seq.images.size())), begin_(begin) {}
  Status Next(Frame* frame, bool* end_of_stream) override {
    const double t0 = ThreadCpuSeconds();
    *end_of_stream = next_ >= end_;
    if (!*end_of_stream) {
      frame->index = int64_t(next_ - begin_);
      frame->timestamp = seq_.poses[next_].timestamp;
      frame->image = seq_.images[next_];
      frame->name.clear();
      ++next_;
    }
    cpu_seconds += ThreadCpuSeconds() - t0;
    return Status::Ok();
  }
  std::string Description() const override { return "rendered sequence in memory"; }
  int64_t FrameCount() const override { return int64_t(end_ - begin_); }
  double cpu_seconds = 0.0;

 private:
  const Sequence& seq_;
  size_t next_, end_, begin_;
};

// Times the detector on the calling thread and keeps what it found (for the
// global BA replay below).
class TimedDetector : public MarkerDetector {
 public:
  explicit TimedDetector(std::unique_ptr<MarkerDetector> inner) : inner_(std::move(inner)) {}
  const std::string& family() const override { return inner_->family(); }
  std::vector<MarkerDetection> Detect(const cv::Mat& image) override {
    const double t0 = ThreadCpuSeconds();
    std::vector<MarkerDetection> d = inner_->Detect(image);
    cpu_seconds += ThreadCpuSeconds() - t0;
    std::vector<MarkerObservation> obs;
    for (const MarkerDetection& m : d) {
      if (m.family.empty() || m.family == family()) obs.push_back({m.id, m.corners});
    }
    observations.push_back(std::move(obs));
    return d;
  }
  double cpu_seconds = 0.0;
  std::vector<std::vector<MarkerObservation>> observations;  // per Detect call

 private:
  std::unique_ptr<MarkerDetector> inner_;
};

// Mapping options changed from the command line (policy experiments).
struct OptionOverrides {
  double kf_fraction = -1, tag_rich = -1;
  int kf_gap = -1, local_window = -1, local_iterations = -1, lba_every = -1;
  void Apply(MapBuilderOptions* o) const {
    if (kf_fraction >= 0) o->keyframe_new_view_fraction = kf_fraction;
    if (kf_gap >= 0) o->keyframe_min_frame_gap_tag_rich = kf_gap;
    if (tag_rich >= 0) o->tag_rich_markers = int(tag_rich);
    if (lba_every > 0) o->local_ba_every_keyframes_tag_rich = lba_every;
    if (local_window > 0) o->local_ba_window = local_window;
    if (local_iterations > 0) o->local_ba.max_iterations = local_iterations;
  }
};
OptionOverrides g_overrides;

struct MapRun {
  Status status;
  BeamMap map;
  SegmentedMappingReport report;
  int frames = 0;
  double detect_cpu = 0, track_cpu = 0, finish_cpu = 0;  // seconds, this thread
  double process_cpu = 0;                                // whole process, same span
  double thread_cpu = 0;
  // The global BA alone, in CPU time: Finish() also re-runs it after a
  // repair, checks quality and re-localizes every frame, and the BA's own
  // `seconds` is wall time on a loaded machine. Replayed on a plain
  // MapBuilder fed the same detections; < 0 when that did not initialize.
  double global_ba_cpu = -1;
  BundleAdjustmentSummary global_ba;
};

void ReplayGlobalBundleAdjustment(const Sequence& seq, size_t begin,
                                  const std::vector<std::vector<MarkerObservation>>& observations,
                                  const MapBuilderOptions& options, MapRun* run) {
  MapBuilder builder(seq.camera, options);
  for (size_t i = 0; i < observations.size() && begin + i < seq.poses.size(); ++i) {
    builder.AddFrame(int64_t(i), seq.poses[begin + i].timestamp, observations[i]);
  }
  if (!builder.initialized() || builder.map().markers.empty()) return;
  BeamMap map = builder.map();
  BundleAdjustmentOptions global = options.global_ba;
  global.gauge_marker_id = map.markers.front().id;
  const double t0 = ThreadCpuSeconds();
  if (BundleAdjust(global, &map, &run->global_ba).ok())
    run->global_ba_cpu = ThreadCpuSeconds() - t0;
}

MapRun RunMapping(const Sequence& seq, size_t begin, size_t end, bool replay_ba = true,
                  bool keep_warped = false) {
  MapRun run;
  MarkerDetectorOptions detector_options;
  detector_options.family = seq.family;
  detector_options.camera = seq.camera;  // as kerfd's mapping sessions do
  std::unique_ptr<MarkerDetector> inner;
  run.status = CreateMarkerDetector(detector_options, &inner);
  if (!run.status.ok()) return run;
  TimedDetector detector(std::move(inner));
  MemorySource source(seq, begin, end);
  MapFromImagesOptions options;
  options.mapping.builder.family = seq.family;
  options.mapping.builder.tag_size = seq.tag_size;
  options.mapping.builder.keep_warped_map = keep_warped;
  g_overrides.Apply(&options.mapping.builder);
  double last_progress = 0.0;
  const double t0 = ThreadCpuSeconds(), p0 = ProcessCpuSeconds();
  MapFromImagesTimings timings;
  run.status = MapFromImages(
      options, seq.camera, &source, &detector,
      [&](int64_t, int64_t, const MappingFrameResult&) { last_progress = ThreadCpuSeconds(); },
      &run.map, &run.report, &timings);
  const double t1 = ThreadCpuSeconds();
  run.process_cpu = ProcessCpuSeconds() - p0;
  run.thread_cpu = t1 - t0;
  run.frames = int(timings.frames ? timings.frames : int64_t(end - begin));
  run.detect_cpu = detector.cpu_seconds;
  run.finish_cpu = last_progress > 0 ? t1 - last_progress : 0.0;
  run.track_cpu = run.thread_cpu - run.finish_cpu - run.detect_cpu - source.cpu_seconds;
  if (replay_ba)
    ReplayGlobalBundleAdjustment(seq, begin, detector.observations, options.mapping.builder, &run);
  return run;
}

struct Accuracy {
  bool corners_ok = false, ate_ok = false;
  CornerErrorStats corners;
  TrajectoryErrorStats ate;
  double bend = 0.0;          // metres: max |(y, z)| error of a tag centre after alignment
  double length_error = 0.0;  // metres: error of the distance between the outermost tags
};

Eigen::Vector3d Centre(const MapMarker& m) {
  return 0.25 * (m.corners[0] + m.corners[1] + m.corners[2] + m.corners[3]);
}

Accuracy Evaluate(const Sequence& seq, const MapRun& run, size_t begin = 0) {
  Accuracy a;
  a.corners_ok = MarkerCornerError(run.map.markers, seq.truth, &a.corners).ok();
  if (a.corners_ok) {
    std::map<int, const MapMarker*> truth;
    for (const MapMarker& m : seq.truth) truth[m.id] = &m;
    const MapMarker *lo = nullptr, *hi = nullptr;
    for (const MapMarker& m : run.map.markers) {
      auto it = truth.find(m.id);
      if (it == truth.end()) continue;
      const Eigen::Vector3d e = a.corners.T_truth_map * Centre(m) - Centre(*it->second);
      a.bend = std::max(a.bend, std::hypot(e.y(), e.z()));
      const double x = Centre(*it->second).x();
      if (!lo || x < Centre(*truth[lo->id]).x()) lo = &m;
      if (!hi || x > Centre(*truth[hi->id]).x()) hi = &m;
    }
    if (lo && hi && lo != hi) {
      a.length_error = (Centre(*hi) - Centre(*lo)).norm() -
                       (Centre(*truth[hi->id]) - Centre(*truth[lo->id])).norm();
    }
  }
  std::vector<StampedPose> est, gt;
  for (const TrajectoryPose& p : run.report.trajectory)
    est.push_back({p.timestamp, p.T_beam_camera});
  for (size_t i = begin; i < seq.poses.size(); ++i)
    gt.push_back({seq.poses[i].timestamp, seq.poses[i].T});
  a.ate_ok = AbsoluteTrajectoryError(est, gt, 1e-4, &a.ate).ok();
  return a;
}

std::string Mm(bool ok, double metres, int decimals = 3) {
  if (!ok) return "–";
  char b[32];
  std::snprintf(b, sizeof(b), "%.*f", decimals, metres * 1e3);
  return b;
}
std::string Num(double v, int decimals) {
  char b[32];
  std::snprintf(b, sizeof(b), "%.*f", decimals, v);
  return b;
}

void PrintMatrixHeader() {
  std::printf(
      "| configuration | frames used | tags mapped / mappable / total | corner RMS (mm) | corner "
      "max (mm) | ATE RMS (mm) | frames localized | segments merged / started | detect (ms/frame "
      "CPU) | mapping (ms/frame CPU) | detect + map (frames/s, one core) | Finish (s CPU) | "
      "global BA (s CPU) | BA problem (keyframes / tags / observations) | keyframes | map RMS / "
      "keyframe median (px) |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
}

void PrintMatrixRow(const Config& c, const Sequence& seq, const MapRun& run) {
  if (!run.status.ok()) {
    std::printf("| %s | %d | mapping failed: %s |||||||||||\n", c.name.c_str(), run.frames,
                run.status.message().c_str());
    std::fflush(stdout);
    return;
  }
  const Accuracy a = Evaluate(seq, run);
  const double per_frame = (run.detect_cpu + run.track_cpu) / std::max(1, run.frames);
  std::printf(
      "| %s | %d | %zu / %d / %zu | %s | %s | %s | %.0f %% | %d / %d | %.1f | %.1f | %.1f | %.2f | "
      "%s | %d / %d / %d | %d | %.2f / %.2f |\n",
      c.name.c_str(), run.frames, run.map.markers.size(), seq.mappable, seq.truth.size(),
      Mm(a.corners_ok, a.corners.rms).c_str(), Mm(a.corners_ok, a.corners.max).c_str(),
      Mm(a.ate_ok, a.ate.ate_rms, 2).c_str(),
      100.0 * run.report.trajectory.size() / std::max(1, run.frames), run.report.segments_merged,
      run.report.segments, 1e3 * run.detect_cpu / std::max(1, run.frames),
      1e3 * run.track_cpu / std::max(1, run.frames), per_frame > 0 ? 1.0 / per_frame : 0.0,
      run.finish_cpu, run.global_ba_cpu < 0 ? "–" : Num(run.global_ba_cpu, 2).c_str(),
      run.global_ba.num_keyframes, run.global_ba.num_markers, run.global_ba.num_observations,
      run.report.keyframes, run.report.base.quality.residuals.rms_px,
      run.report.base.quality.residuals.median_keyframe_rms_px);
  std::fflush(stdout);
  std::fprintf(stderr, "  %s: %s; process CPU %.2f s vs thread CPU %.2f s\n", c.name.c_str(),
               run.report.Summary().c_str(), run.process_cpu, run.thread_cpu);
}

std::vector<Config> MatrixConfigs() {
  std::vector<Config> rows;
  auto add = [&](const std::string& name, const std::string& builtin,
                 const std::function<void(synth::Scene*)>& edit, int every) {
    Config c{name, Builtin(builtin), every, ""};
    if (edit) edit(&c.scene);
    rows.push_back(c);
  };
  auto density = [](const char* d) { return [d](synth::Scene* s) { s->tags.density = d; }; };
  // 300-frame sweeps (10 s, 3 passes) used at every 2nd frame: 150 frames,
  // 15 frames/s, keeps renders and runs bounded.
  add("1 m stripe high, pinhole", "workshop-mapping", nullptr, 2);
  // Every frame at 30 frames/s: the throughput goal's setting (fewer
  // keyframes, so fewer local BAs, per frame than at every 2nd frame).
  add("1 m stripe high, pinhole, all 300 frames", "workshop-mapping", nullptr, 1);
  add("1 m stripe low, pinhole", "workshop-mapping", density("low"), 2);
  add("1 m stripe high, fisheye", "workshop-mapping-fisheye", density("high"), 2);
  add("1 m stripe low, fisheye", "workshop-mapping-fisheye", nullptr, 2);
  add("1 m ring high, pinhole", "ring-mapping", density("high"), 2);
  add("1 m ring low, pinhole", "ring-mapping", nullptr, 2);
  add(
      "1 m ring low, fisheye", "ring-mapping",
      [](synth::Scene* s) { s->camera = synth::DefaultFisheyeCamera(); }, 2);
  add("1 m joints, stripe low, pinhole", "joints-mapping", nullptr, 2);
  add("1 m joints, stripe high, pinhole", "joints-mapping", density("high"), 2);
  // 600 frames (20 s, 2 passes) at every 2nd frame.
  add("3 m tags only at the ends, pinhole", "sparse-3m-mapping", nullptr, 2);
  // Every frame: keypoints are matched frame to frame, so they get their
  // best chance at the full 30 frames/s.
  add("3 m tags only at the ends, pinhole, all 600 frames", "sparse-3m-mapping", nullptr, 1);
  return rows;
}

// Fast sweeps (the default path in a third of the time: up to ~1.2 m/s along
// the beam) with a global shutter and with a rolling shutter; every frame.
std::vector<Config> RollingShutterConfigs(double line_s) {
  std::vector<Config> rows;
  for (const double rs : {0.0, line_s}) {
    const std::string shutter =
        rs > 0 ? "rolling " + Num(rs * 1e6, 0) + " us/row" : std::string("global");
    Config one{"1 m stripe high, fast, " + shutter, Builtin("workshop-mapping"), 1, ""};
    one.scene.trajectory.frames = 100;
    one.scene.effects.rolling_shutter_line_s = rs;
    rows.push_back(one);
    Config three{"3 m stripe high, fast, " + shutter, Builtin("workshop-mapping"), 1, ""};
    three.scene.beam_size = Eigen::Vector3d(3.0, 0.14, 0.14);
    three.scene.trajectory.frames = 200;
    three.scene.trajectory.passes = 2;
    three.scene.effects.rolling_shutter_line_s = rs;
    rows.push_back(three);
  }
  // The 1 m sweep at its normal speed (up to ~0.4 m/s, every 2nd frame):
  // the matrix's first row (same render) and the same with a rolling shutter.
  Config normal = MatrixConfigs().front();
  normal.label = normal.name + ", normal speed, global";
  rows.push_back(normal);
  normal.name += ", rolling " + Num(line_s * 1e6, 0) + " us/row";
  normal.label.clear();
  normal.scene.effects.rolling_shutter_line_s = line_s;
  rows.push_back(normal);
  return rows;
}

}  // namespace
}  // namespace kerf

int main(int argc, char** argv) {
  using namespace kerf;
  std::string cache = "/tmp/kerf_mapeval_renders";
  std::string only;
  bool rs = true, merge = true, matrix = true;
  double rs_line_s = 30e-6;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--cache" && i + 1 < argc) {
      cache = argv[++i];
    } else if (a == "--only" && i + 1 < argc) {
      only = argv[++i];
    } else if (a == "--no-rs") {
      rs = false;
    } else if (a == "--no-merge") {
      merge = false;
    } else if (a == "--no-matrix") {
      matrix = false;
    } else if (a == "--kf-fraction" && i + 1 < argc) {
      g_overrides.kf_fraction = std::atof(argv[++i]);
    } else if (a == "--tag-rich" && i + 1 < argc) {
      g_overrides.tag_rich = std::atof(argv[++i]);
    } else if (a == "--lba-every" && i + 1 < argc) {
      g_overrides.lba_every = std::atoi(argv[++i]);
    } else if (a == "--kf-gap" && i + 1 < argc) {
      g_overrides.kf_gap = std::atoi(argv[++i]);
    } else if (a == "--local-window" && i + 1 < argc) {
      g_overrides.local_window = std::atoi(argv[++i]);
    } else if (a == "--local-iterations" && i + 1 < argc) {
      g_overrides.local_iterations = std::atoi(argv[++i]);
    } else if (a == "--rs-line-us" && i + 1 < argc) {
      rs_line_s = std::atof(argv[++i]) * 1e-6;
    } else if (a.rfind("--benchmark_", 0) == 0) {
      // bench/run-benchmarks.sh passes Google Benchmark flags to every bench_*.
    } else {
      std::fprintf(stderr,
                   "usage: %s [--cache DIR] [--only SUBSTRING] [--no-matrix] [--no-merge] "
                   "[--no-rs] [--rs-line-us US] [--kf-fraction F] [--kf-gap N] [--lba-every N] "
                   "[--tag-rich N] "
                   "[--local-window N] [--local-iterations N]\n",
                   argv[0]);
      return 2;
    }
  }
  cv::setNumThreads(0);  // OpenCV runs on the calling thread: one core
  auto wanted = [&](const Config& c) {
    return only.empty() || c.name.find(only) != std::string::npos;
  };
  auto load = [&](const Config& c, Sequence* seq) {
    const Status s = LoadOrRender(c, cache, seq);
    if (!s.ok()) std::fprintf(stderr, "%s: %s\n", c.name.c_str(), s.message().c_str());
    return s.ok();
  };
  std::printf("load average at start: %s\n\n", LoadAverage().c_str());

  if (matrix) {
    std::printf("## Rendered mapping sweeps\n\n");
    PrintMatrixHeader();
    for (const Config& c : MatrixConfigs()) {
      if (!wanted(c)) continue;
      Sequence seq;
      if (!load(c, &seq)) continue;
      const MapRun run = RunMapping(seq, 0, seq.images.size());
      PrintMatrixRow(c, seq, run);
    }
    std::printf("\nload average: %s\n\n", LoadAverage().c_str());
  }

  if (merge) {
    const Config c = MatrixConfigs().front();
    Sequence seq;
    if ((only.empty() || c.name.find(only) != std::string::npos || only == "merge") &&
        load(c, &seq)) {
      const size_t n = seq.images.size(), half = n / 2;
      const MapRun full = RunMapping(seq, 0, n, false);
      const MapRun a = RunMapping(seq, 0, half, false);
      const MapRun b = RunMapping(seq, half, n, false);
      std::printf("## Merge: %s, frames [0, %zu) and [%zu, %zu)\n\n", c.name.c_str(), half, half,
                  n);
      std::printf(
          "| map | tags | corner RMS vs GT (mm) | corner max vs GT (mm) |\n|---|---|---|---|\n");
      for (const auto& [name, run] : {std::pair<const char*, const MapRun*>{"first half", &a},
                                      {"second half", &b},
                                      {"single pass", &full}}) {
        const Accuracy acc = Evaluate(seq, *run, name == std::string("second half") ? half : 0);
        std::printf("| %s | %zu | %s | %s |\n", name, run->map.markers.size(),
                    run->status.ok() ? Mm(acc.corners_ok, acc.corners.rms).c_str()
                                     : run->status.message().c_str(),
                    Mm(acc.corners_ok, acc.corners.max).c_str());
      }
      if (a.status.ok() && b.status.ok()) {
        BeamMap merged;
        MapMergeReport report;
        const double t0 = ThreadCpuSeconds();
        const Status s = MergeMaps(MapMergeOptions(), a.map, b.map, &merged, &report);
        const double merge_cpu = ThreadCpuSeconds() - t0;
        if (!s.ok()) {
          std::printf("| merged | merge failed: %s | | |\n", s.message().c_str());
        } else {
          CornerErrorStats gt, vs_single;
          const bool gt_ok = MarkerCornerError(merged.markers, seq.truth, &gt).ok();
          const bool single_ok =
              full.status.ok() &&
              MarkerCornerError(merged.markers, full.map.markers, &vs_single).ok();
          std::printf("| merged | %zu | %s | %s |\n\n", merged.markers.size(),
                      Mm(gt_ok, gt.rms).c_str(), Mm(gt_ok, gt.max).c_str());
          std::printf(
              "merge: %s; merge + BA %.2f s CPU; merged vs single-pass map: %d common tags, "
              "corner RMS %s mm, max %s mm\n\n",
              report.Summary().c_str(), merge_cpu, vs_single.markers,
              Mm(single_ok, vs_single.rms).c_str(), Mm(single_ok, vs_single.max).c_str());
        }
      }
      std::printf("load average: %s\n\n", LoadAverage().c_str());
    }
  }

  if (rs) {
    std::printf("## Rolling shutter on fast sweeps\n\n");
    std::printf(
        "| configuration | frames | tags mapped / total | corner RMS (mm) | corner max (mm) | "
        "bend: "
        "max tag-centre error across the axis (mm) | length error, outermost tags (mm) | ATE "
        "RMS (mm) | frames localized | segments merged / started | BA RMS (px) | map RMS / "
        "keyframe median (px) | saved by default? |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for (const Config& c : RollingShutterConfigs(rs_line_s)) {
      if (!wanted(c)) continue;
      Sequence seq;
      if (!load(c, &seq)) continue;
      // As kerf map / kerfd run it; a refused map is mapped again with
      // keep_warped_map (kerf map --allow-warped) to show what was refused.
      MapRun run = RunMapping(seq, 0, seq.images.size(), false);
      std::string verdict = "saved";
      if (!run.status.ok()) {
        std::fprintf(stderr, "  %s refused: %s\n", c.Label().c_str(), run.status.message().c_str());
        verdict = "**refused**";
        run = RunMapping(seq, 0, seq.images.size(), false, true);
      }
      if (!run.status.ok()) {
        std::printf("| %s | %d | mapping failed: %s |||||||||||\n", c.Label().c_str(), run.frames,
                    run.status.message().c_str());
        std::fflush(stdout);
        continue;
      }
      const Accuracy a = Evaluate(seq, run);
      std::printf(
          "| %s | %d | %zu / %zu | %s | %s | %s | %s | %s | %.0f %% | %d / %d | %.2f | %.2f / "
          "%.2f | %s |\n",
          c.Label().c_str(), run.frames, run.map.markers.size(), seq.truth.size(),
          Mm(a.corners_ok, a.corners.rms).c_str(), Mm(a.corners_ok, a.corners.max).c_str(),
          Mm(a.corners_ok, a.bend).c_str(), Mm(a.corners_ok, a.length_error).c_str(),
          Mm(a.ate_ok, a.ate.ate_rms, 2).c_str(),
          100.0 * run.report.trajectory.size() / std::max(1, run.frames),
          run.report.segments_merged, run.report.segments, run.report.base.global_ba.final_rms_px,
          run.report.base.quality.residuals.rms_px,
          run.report.base.quality.residuals.median_keyframe_rms_px, verdict.c_str());
      std::fflush(stdout);
      std::fprintf(stderr, "  %s: %s\n", c.Label().c_str(), run.report.Summary().c_str());
    }
    std::printf("\nload average at the end: %s\n", LoadAverage().c_str());
  }
  return 0;
}
