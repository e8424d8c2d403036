// How many 30 fps tool cameras one machine sustains: N tracker threads (one
// Tracker and detector per camera, all sharing one read-only map, as kerfd
// runs them), each fed a rendered fabrication clip on a fixed 30 fps
// schedule, with real STag detection (ROI tracking) and pose.
//
// Each camera behaves like kerfd's tool session (server/service/tool_session.h):
// frames arrive at t0 + phase + k/30 s into a drop-oldest queue of
// KERF_MC_QUEUE frames (default 2, kerfd's default); the tracker thread takes
// the oldest waiting frame whenever it is free. A frame is
//   dropped  when it was pushed out of the full queue before it was taken
//            (the camera outran the tracker),
//   late     when its pose came out after the next frame's slot (latency >
//            one frame period).
// Latency is arrival to pose (queue wait + detection + pose). Cameras are
// not synchronised: their phases are spread evenly over one frame period.
//
// One benchmark run per N (1, 2, 4, 6, 8, 10, 12), each KERF_MC_SECONDS long
// (default 10 s). Scene: KERF_TRACKING_SCENE (default "drill"), KERF_MC_FRAMES
// frames around its middle (default 24, played forward and backward; camera c
// starts c * 7 frames later). The detector gets the lens, as in kerfd
// (KERF_MC_DETECTOR_CAMERA=0: without). At the end the largest N with no
// dropped frame is printed with the load average: on a shared machine the
// answer measures the machine's spare capacity, not the tracker alone.
#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include "bench/tracking/rendered_clip.h"
#include "server/core/sample_stats.h"
#include "server/tracking/tracker.h"

namespace kerf::bench {
namespace {

using Clock = std::chrono::steady_clock;
constexpr double kFps = 30.0;

int EnvInt(const char* name, int fallback) {
  const char* v = std::getenv(name);
  return v && *v ? std::atoi(v) : fallback;
}

double ThreadCpuMs() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

double ProcessCpuS() {
  rusage u;
  getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + u.ru_stime.tv_sec + 1e-6 * (u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

std::string LoadAverage() {
  std::ifstream f("/proc/loadavg");
  double a = 0, b = 0, c = 0;
  f >> a >> b >> c;
  char text[64];
  std::snprintf(text, sizeof(text), "%.2f %.2f %.2f", a, b, c);
  return text;
}

double Load1() {
  std::ifstream f("/proc/loadavg");
  double a = 0;
  f >> a;
  return a;
}

}  // namespace

const RenderedClip& Clip(std::string* error) {
  static std::string clip_error;
  static const RenderedClip clip = [] {
    RenderedClip c;
    const char* scene = std::getenv("KERF_TRACKING_SCENE");
    const Status s = RenderClip(scene && *scene ? scene : "drill",
                                std::max(2, EnvInt("KERF_MC_FRAMES", 24)), &c);
    if (!s.ok()) clip_error = s.message();
    return c;
  }();
  *error = clip_error;
  return clip;
}

namespace {

struct CameraStats {
  int64_t offered = 0, processed = 0, dropped = 0, late = 0, tracked = 0;
  std::vector<double> latency_ms, cpu_ms;
  std::string error;
};

// One tool camera: the 30 fps schedule, the drop-oldest queue and the tracker.
void RunCamera(const RenderedClip& clip, int camera_index, int cameras, Clock::time_point t0,
               double seconds, int queue, bool detector_camera, CameraStats* out) {
  std::unique_ptr<MarkerDetector> detector;
  const Status s = MakeDetector(clip, detector_camera, &detector);
  if (!s.ok()) {
    out->error = s.message();
    return;
  }
  Tracker tracker(clip.map, clip.camera, TrackerOptions{}, std::move(detector));
  const double period = 1.0 / kFps;
  const double phase = period * camera_index / cameras;
  const int64_t total = static_cast<int64_t>(seconds * kFps);
  const int n = static_cast<int>(clip.images.size());
  auto arrival = [&](int64_t k) {
    return t0 + std::chrono::duration_cast<Clock::duration>(
                    std::chrono::duration<double>(phase + k * period));
  };
  out->offered = total;
  int64_t next = 0;  // oldest frame not yet taken or dropped
  while (next < total) {
    const Clock::time_point now = Clock::now();
    // Frames that have arrived by now: k with arrival(k) <= now.
    const double since = std::chrono::duration<double>(now - t0).count() - phase;
    const int64_t arrived = since < 0 ? 0 : std::min<int64_t>(total, int64_t(since / period) + 1);
    if (arrived <= next) {
      std::this_thread::sleep_until(arrival(next));
      continue;
    }
    if (arrived - next > queue) {  // the queue overflowed while we were busy
      out->dropped += arrived - next - queue;
      next = arrived - queue;
    }
    const int64_t k = next++;
    const cv::Mat& image = clip.images[PingPongIndex(k + 7 * camera_index, n)];
    const double timestamp = clip.timestamps.front() + k * period;
    const double cpu0 = ThreadCpuMs();
    const TrackingResult r = tracker.ProcessImage(image, timestamp);
    const double cpu = ThreadCpuMs() - cpu0;
    const double latency =
        std::chrono::duration<double, std::milli>(Clock::now() - arrival(k)).count();
    ++out->processed;
    out->tracked += r.has_pose() ? 1 : 0;
    out->late += latency > 1000.0 * period ? 1 : 0;
    out->latency_ms.push_back(latency);
    out->cpu_ms.push_back(cpu);
  }
}

struct Summary {
  int64_t dropped = 0;
  std::string load;
};
std::map<int, Summary>& Summaries() {
  static std::map<int, Summary> s;
  return s;
}

void BM_MultiCamera(benchmark::State& state) {
  std::string error;
  const RenderedClip& clip = Clip(&error);
  if (!error.empty()) {
    state.SkipWithError(("no clip: " + error).c_str());
    return;
  }
  const int cameras = static_cast<int>(state.range(0));
  const double seconds = std::max(1, EnvInt("KERF_MC_SECONDS", 10));
  const int queue = std::max(1, EnvInt("KERF_MC_QUEUE", 2));
  const bool detector_camera = EnvInt("KERF_MC_DETECTOR_CAMERA", 1) != 0;
  std::vector<CameraStats> stats(cameras);
  double cpu_s = 0.0, wall_s = 0.0, load_start = Load1();
  for (auto _ : state) {
    const double cpu0 = ProcessCpuS();
    const Clock::time_point start = Clock::now();
    // Start the schedule once every thread exists (detector set-up is not timed).
    const Clock::time_point t0 = start + std::chrono::milliseconds(300);
    std::vector<std::thread> threads;
    for (int c = 0; c < cameras; ++c) {
      threads.emplace_back(RunCamera, std::cref(clip), c, cameras, t0, seconds, queue,
                           detector_camera, &stats[c]);
    }
    for (std::thread& t : threads) t.join();
    wall_s = std::chrono::duration<double>(Clock::now() - start).count();
    cpu_s = ProcessCpuS() - cpu0;
  }
  CameraStats all;
  for (const CameraStats& c : stats) {
    if (!c.error.empty()) {
      state.SkipWithError(c.error.c_str());
      return;
    }
    all.offered += c.offered;
    all.processed += c.processed;
    all.dropped += c.dropped;
    all.late += c.late;
    all.tracked += c.tracked;
    all.latency_ms.insert(all.latency_ms.end(), c.latency_ms.begin(), c.latency_ms.end());
    all.cpu_ms.insert(all.cpu_ms.end(), c.cpu_ms.begin(), c.cpu_ms.end());
  }
  state.counters["cameras"] = cameras;
  state.counters["frames"] = static_cast<double>(all.offered);
  state.counters["dropped"] = static_cast<double>(all.dropped);
  state.counters["late"] = static_cast<double>(all.late);
  state.counters["lat_p50_ms"] = Percentile(all.latency_ms, 0.5);
  state.counters["lat_p99_ms"] = Percentile(all.latency_ms, 0.99);
  state.counters["cpu_p50_ms"] = Percentile(all.cpu_ms, 0.5);
  // Process CPU over the run, in % of one core (200 % = both cores busy).
  state.counters["cpu_pct"] = wall_s > 0 ? 100.0 * cpu_s / wall_s : 0.0;
  state.counters["tracked_pct"] = 100.0 * all.tracked / std::max<int64_t>(1, all.processed);
  state.counters["load1"] = 0.5 * (load_start + Load1());
  Summaries()[cameras] = {all.dropped, LoadAverage()};
}

BENCHMARK(BM_MultiCamera)
    ->Arg(1)
    ->Arg(2)
    ->Arg(4)
    ->Arg(6)
    ->Arg(8)
    ->Arg(10)
    ->Arg(12)
    ->Iterations(1)
    ->UseRealTime()
    ->Unit(benchmark::kSecond);

}  // namespace
}  // namespace kerf::bench

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  std::string error;
  kerf::bench::Clip(&error);  // render before the first run: not part of its time
  if (!error.empty()) std::fprintf(stderr, "bench_multi_camera: %s\n", error.c_str());
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  int sustained = 0;
  bool all_ok = true;
  for (const auto& [cameras, summary] : kerf::bench::Summaries()) {
    if (summary.dropped == 0 && all_ok) sustained = cameras;
    if (summary.dropped > 0) all_ok = false;
    std::printf("%2d cameras: %lld dropped (load average %s)\n", cameras,
                static_cast<long long>(summary.dropped), summary.load.c_str());
  }
  std::printf("sustained without dropping a frame: %d cameras at 30 fps (%u hardware threads)\n",
              sustained, std::thread::hardware_concurrency());
  return 0;
}
