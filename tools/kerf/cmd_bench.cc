// `kerf bench`: how fast Kerf runs on THIS machine with THESE frames - the
// question a workshop asks before buying a second PC for more tool cameras.
//
//   kerf bench detect --input SRC [--family F]...      detection, full frame and ROI
//   kerf bench track  --map M --input SRC --calib C    detection + pose per frame
//
// Frames are decoded into memory first, so the figures are Kerf's cost, not
// the image decoder's. Times are per thread CPU time (what one core can do) and
// wall time; the Google Benchmark programs in bench/ are the reference
// measurements recorded in docs/benchmarks.md.
#include <time.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "mapstore/map_file.h"
#include "server/core/atomic_file.h"
#include "server/core/calibration_io.h"
#include "server/core/image_source.h"
#include "server/core/sample_stats.h"
#include "server/markers/marker_detector.h"
#include "server/tracking/tracker.h"
#include "tools/kerf/commands.h"

namespace kerf::cli {
namespace {

// Wall and this thread's CPU time of one call, milliseconds.
struct Stopwatch {
  Stopwatch() { Restart(); }
  void Restart() {
    wall = std::chrono::steady_clock::now();
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &cpu);
  }
  double WallMs() const {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - wall)
        .count();
  }
  double CpuMs() const {
    timespec now;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &now);
    return (now.tv_sec - cpu.tv_sec) * 1e3 + (now.tv_nsec - cpu.tv_nsec) * 1e-6;
  }
  std::chrono::steady_clock::time_point wall;
  timespec cpu;
};

struct Timings {
  std::vector<double> wall_ms, cpu_ms;
  void Add(const Stopwatch& w) {
    // Read CPU first: it is the figure the table leads with.
    cpu_ms.push_back(w.CpuMs());
    wall_ms.push_back(w.WallMs());
  }
};

nlohmann::json SummaryJson(const std::vector<double>& v) {
  const SampleSummary s = Summarize(v);
  return {{"count", s.count}, {"mean", s.mean}, {"median", s.median},
          {"p95", s.p95},     {"p99", s.p99},   {"max", s.max}};
}

nlohmann::json TimingsJson(const Timings& t) {
  return {{"cpu_ms", SummaryJson(t.cpu_ms)}, {"wall_ms", SummaryJson(t.wall_ms)}};
}

// Frames of `input` as 8-bit grey, in memory, at most `max_frames`.
Status LoadFrames(const std::string& input, int max_frames, std::vector<Frame>* frames) {
  ImageSourceOptions options;
  options.grayscale = true;
  std::unique_ptr<ImageSource> source;
  KERF_RETURN_IF_ERROR(OpenImageSource(input, options, &source));
  const int64_t expected = source->FrameCount();
  while (static_cast<int>(frames->size()) < max_frames) {
    Frame frame;
    bool end = false;
    KERF_RETURN_IF_ERROR(source->Next(&frame, &end));
    if (end) break;
    frame.image = ToGray8(frame.image);
    frames->push_back(std::move(frame));
    if (frames->size() % 25 == 0) {
      std::fprintf(stderr, "\rkerf bench: loaded %zu%s frames", frames->size(),
                   expected > 0 ? (" of " + std::to_string(expected)).c_str() : "");
    }
  }
  std::fprintf(stderr, "\rkerf bench: loaded %zu frames from %s\n", frames->size(), input.c_str());
  if (frames->empty()) return Status::Error(input + ": no frames");
  return Status::Ok();
}

// The options every `kerf bench` command has: where the frames come from, how
// many to time, the STag codebook and the JSON output. Declared once so the
// commands cannot drift apart.
struct FrameOptions {
  std::string input, codebook, json_path;
  int max_frames = 0;  // the command's default, set before AddFrameOptions
};

void AddFrameOptions(CLI::App& app, FrameOptions* o) {
  app.add_option("--input", o->input,
                 "frames: image folder, video file, v4l2:/dev/videoN, synthetic:builtin:NAME")
      ->required();
  app.add_option("--frames", o->max_frames, "frames to load and time")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--stag-codebook", o->codebook, "STag codebook file or folder");
  app.add_option("--json", o->json_path, "also write the figures as JSON");
}

Status WriteJson(const std::string& path, const nlohmann::json& j) {
  if (path.empty()) return Status::Ok();
  return WriteFileAtomically(path, j.dump(2) + "\n");
}

void PrintRow(const char* label, const Timings& t, double per_frame) {
  const SampleSummary cpu = Summarize(t.cpu_ms), wall = Summarize(t.wall_ms);
  std::printf("| %-34s | %7.2f | %7.2f | %7.2f | %8.2f | %6.1f |\n", label, cpu.median, cpu.p95,
              cpu.p99, wall.median, per_frame);
}

void PrintHeader(const char* last_column) {
  std::printf("| %-34s | cpu p50 | cpu p95 | cpu p99 | wall p50 | %-6s |\n", "ms per frame",
              last_column);
  std::printf("|%s|---------|---------|---------|----------|--------|\n",
              std::string(36, '-').c_str());
}

int RunBenchDetect(int argc, char** argv) {
  CLI::App app{
      "Time marker detection per frame on your frames: full frame, and ROI mode (search only "
      "around the previous frame's markers, as the tracker does).",
      "kerf bench detect"};
  FrameOptions io;
  io.max_frames = 100;
  std::vector<std::string> families = {"stag-hd11"};
  double roi_margin = 0.3;
  AddFrameOptions(app, &io);
  app.add_option("--family", families, "marker families to time (repeat; the first leads)")
      ->capture_default_str();
  app.add_option("--roi-margin", roi_margin, "ROI growth around each previous quad (x its side)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  // Every family is checked before the (possibly slow) frames are loaded.
  std::vector<std::unique_ptr<MarkerDetector>> detectors;
  for (const std::string& family : families) {
    MarkerDetectorOptions options;
    options.family = family;
    options.stag_codebook_path = io.codebook;
    std::unique_ptr<MarkerDetector> detector;
    if (Status s = CreateMarkerDetector(options, &detector); !s.ok()) {
      std::fprintf(stderr, "kerf bench detect: --family %s: %s\n", family.c_str(),
                   s.message().c_str());
      return 1;
    }
    detectors.push_back(std::move(detector));
  }
  std::vector<Frame> frames;
  if (Status s = LoadFrames(io.input, io.max_frames, &frames); !s.ok()) {
    std::fprintf(stderr, "kerf bench detect: %s\n", s.message().c_str());
    return 1;
  }
  nlohmann::json out = {{"input", io.input}, {"frames", frames.size()}, {"families", {}}};
  std::printf("\n%zu frames of %dx%d from %s\n\n", frames.size(), frames[0].image.cols,
              frames[0].image.rows, io.input.c_str());
  PrintHeader("tags");
  for (size_t f = 0; f < families.size(); ++f) {
    const std::string& family = families[f];
    MarkerDetector* detector = detectors[f].get();
    Timings full, roi;
    size_t found_full = 0, found_roi = 0;
    std::vector<MarkerDetection> previous;
    for (size_t i = 0; i < frames.size(); ++i) {
      const cv::Mat& image = frames[i].image;
      Stopwatch w;
      std::vector<MarkerDetection> markers = detector->Detect(image);
      full.Add(w);
      found_full += markers.size();
      // ROI around the previous frame's full-frame result: the tracker's
      // prediction is at least as good as "where it was last frame".
      if (i > 0 && !previous.empty()) {
        std::vector<std::array<Eigen::Vector2d, 4>> quads;
        for (const MarkerDetection& m : previous) quads.push_back(m.corners);
        w.Restart();
        const std::vector<cv::Rect> regions = RegionsAroundQuads(quads, image.size(), roi_margin);
        found_roi += detector->DetectInRegions(image, regions).size();
        roi.Add(w);
      }
      previous = std::move(markers);
      std::fprintf(stderr, "\r  %s: frame %zu/%zu", family.c_str(), i + 1, frames.size());
    }
    std::fprintf(stderr, "\r%60s\r", "");
    const double n = static_cast<double>(frames.size());
    PrintRow((family + ", full frame").c_str(), full, found_full / n);
    if (!roi.cpu_ms.empty()) {
      PrintRow((family + ", ROI").c_str(), roi, found_roi / static_cast<double>(roi.cpu_ms.size()));
    }
    out["families"][family] = {
        {"full_frame", TimingsJson(full)},
        {"roi", TimingsJson(roi)},
        {"tags_per_frame_full", found_full / n},
        {"tags_per_frame_roi", roi.cpu_ms.empty() ? 0.0 : found_roi / double(roi.cpu_ms.size())}};
  }
  if (Status s = WriteJson(io.json_path, out); !s.ok()) {
    std::fprintf(stderr, "kerf bench detect: %s\n", s.message().c_str());
    return 1;
  }
  return 0;
}

int RunBenchTrack(int argc, char** argv) {
  CLI::App app{
      "Time tracking (detection + pose) per frame against a stored beam map on your frames, and "
      "say how many cameras at a given rate one core sustains.",
      "kerf bench track"};
  std::string map_path, calib_path;
  FrameOptions io;
  io.max_frames = 150;
  double fps = 30.0;
  bool no_roi = false;
  app.add_option("--map", map_path, "beam map (.kmap)")->required();
  app.add_option("--calib", calib_path, "camera calibration (OpenCV YAML)")->required();
  AddFrameOptions(app, &io);
  app.add_option("--fps", fps, "camera rate for the cameras-per-core estimate and timestamps")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_flag("--no-roi", no_roi, "detect over the full frame every frame");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  auto fail = [](const Status& s) {
    std::fprintf(stderr, "kerf bench track: %s\n", s.message().c_str());
    return 1;
  };
  auto map = std::make_shared<BeamMap>();
  if (Status s = ReadMapFile(map_path, map.get()); !s.ok()) return fail(s);
  Camera camera;
  CalibrationSource calibration;
  if (Status s = ReadCalibration(calib_path, &camera, &calibration); !s.ok()) return fail(s);
  std::fprintf(stderr, "%s\n", DescribeCalibration(camera, calibration).c_str());
  std::vector<Frame> frames;
  if (Status s = LoadFrames(io.input, io.max_frames, &frames); !s.ok()) return fail(s);
  if (frames[0].image.cols != camera.width || frames[0].image.rows != camera.height) {
    return fail(Status::Error(io.input + ": frames are " + std::to_string(frames[0].image.cols) +
                              "x" + std::to_string(frames[0].image.rows) + " but " + calib_path +
                              " is for " + std::to_string(camera.width) + "x" +
                              std::to_string(camera.height)));
  }
  MarkerDetectorOptions detector_options;
  detector_options.family = map->family;
  detector_options.stag_codebook_path = io.codebook;
  std::unique_ptr<MarkerDetector> detector;
  if (Status s = CreateMarkerDetector(detector_options, &detector); !s.ok()) {
    return fail(s.WithContext("marker family '" + map->family + "' of " + map_path));
  }
  TrackerOptions options;
  if (no_roi) options.full_search_interval = 1;
  Tracker tracker(map, camera, options, std::move(detector));
  Timings total;
  std::vector<double> detect_ms, pose_ms;
  size_t tracked = 0;
  for (size_t i = 0; i < frames.size(); ++i) {
    // Timestamps at the camera rate: the motion model sees real frame gaps.
    const double t = static_cast<double>(i) / fps;
    Stopwatch w;
    const TrackingResult r = tracker.ProcessImage(frames[i].image, t);
    total.Add(w);
    detect_ms.push_back(r.detect_ms);
    pose_ms.push_back(r.pose_ms);
    if (r.has_pose()) ++tracked;
    std::fprintf(stderr, "\r  frame %zu/%zu", i + 1, frames.size());
  }
  std::fprintf(stderr, "\r%40s\r", "");
  const SampleSummary cpu = Summarize(total.cpu_ms);
  // A camera at `fps` needs fps * mean CPU ms per second of one core.
  const double cameras_per_core = cpu.mean > 0 ? 1000.0 / (fps * cpu.mean) : 0.0;
  std::printf("\n%zu frames of %dx%d from %s, map %s (%zu markers), %s\n\n", frames.size(),
              camera.width, camera.height, io.input.c_str(), map_path.c_str(), map->markers.size(),
              no_roi ? "full-frame detection" : "ROI tracking");
  PrintHeader("track%");
  PrintRow("detection + pose", total, 100.0 * tracked / frames.size());
  std::printf(
      "\ndetection p50 %.2f ms, pose p50 %.2f ms (wall); one core sustains ~%.1f cameras "
      "at %.0f fps (from the mean CPU time; a live run also pays capture and DDS)\n",
      Percentile(detect_ms, 0.5), Percentile(pose_ms, 0.5), cameras_per_core, fps);
  const nlohmann::json out = {{"input", io.input},
                              {"map", map_path},
                              {"frames", frames.size()},
                              {"roi", !no_roi},
                              {"tracked_fraction", double(tracked) / frames.size()},
                              {"per_frame", TimingsJson(total)},
                              {"detect_wall_ms", SummaryJson(detect_ms)},
                              {"pose_wall_ms", SummaryJson(pose_ms)},
                              {"cameras_per_core_at_fps", cameras_per_core},
                              {"fps", fps}};
  if (Status s = WriteJson(io.json_path, out); !s.ok()) return fail(s);
  return 0;
}

}  // namespace

int RunBench(int argc, char** argv) {
  const std::string usage =
      "usage: kerf bench detect --input SRC [--family F]... [--frames N] [--json FILE]\n"
      "       kerf bench track --map M.kmap --input SRC --calib C.yml [--frames N] [--json FILE]\n"
      "Times Kerf on this machine's cores with your frames (decoded into memory first).\n"
      "Run `kerf bench detect --help` or `kerf bench track --help` for the options.\n";
  if (argc < 2 || std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h") {
    std::fputs(usage.c_str(), argc < 2 ? stderr : stdout);
    return argc < 2 ? 2 : 0;
  }
  const std::string what = argv[1];
  if (what == "detect") return RunBenchDetect(argc - 1, argv + 1);
  if (what == "track") return RunBenchTrack(argc - 1, argv + 1);
  std::fprintf(stderr, "kerf bench: unknown benchmark '%s'\n%s", what.c_str(), usage.c_str());
  return 2;
}

}  // namespace kerf::cli
