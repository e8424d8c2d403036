// End-to-end over the REAL image pipeline: kerfd with N = 1, 2, 4 image tools
// replaying rendered fabrication clips (kerf synth --builtin drill, saw,
// saber-saw, moved-beam; 1280x720 fisheye, STag HD11) at 30 fps, each tracked
// against its beam's map in a MapStore (capture -> detect -> track ->
// publish), and a kerf::Client measuring exposure -> client callback latency.
//
//   BM_ImagePipelineEndToEnd/N   N tools at 30 fps for kMeasureS seconds
//
// Counters: p50/p99 over every pose of every tool and the worst tool's p99
// (ms), published fps per tool, frames dropped by kerfd (ServerStatus, over
// the window) and sequence gaps seen by the client, the share of poses that
// tracked, kerfd's CPU (cores and ms per frame, from /proc/<pid>/stat) and
// the 1-minute load average at the end (the machine may be shared).
//
// The clips are decoded into memory when kerfd opens them (tool option
// `preload: true`): decoding a 1280x720 PNG costs about as much as detecting
// its tags, and a camera delivers decoded frames. "Exposure" is the moment
// the replay hands the frame over (stamped with the wall clock, paced at
// 30 fps), as for a live camera with no exposure information.
//
// Rendering the clips takes about a minute of CPU the first time; they are
// cached under KERF_BENCH_IMAGE_DATA (default: the build folder), keyed by
// the frame count.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <optional>
#include <sstream>
#include <thread>
#include <vector>

#include "client-sdk/client.h"
#include "mapstore/store/map_store.h"
#include "server/core/sample_stats.h"
#include "server/slam/map_evaluation.h"
#include "tools/testing/child_process.h"

namespace {

using kerf::Percentile;

namespace fs = std::filesystem;
using kerf::client::ToolPose;
using kerf::testing::ChildProcess;

constexpr int kClipFrames = 60;     // 2 s at 30 fps, then the replay loops
constexpr double kWarmupS = 3.0;    // after every tool tracks
constexpr double kMeasureS = 10.0;  // measurement window
constexpr double kFps = 30.0;
const char* const kClips[] = {"drill", "saw", "saber-saw", "moved-beam"};

const std::string kLoopback = std::string(KERF_SOURCE_DIR) + "/deploy/cyclonedds-loopback.xml";

fs::path DataDir() {
  const char* env = std::getenv("KERF_BENCH_IMAGE_DATA");
  return fs::path(env && *env ? env : KERF_BENCH_IMAGE_DATA) /
         ("clips-" + std::to_string(kClipFrames));
}

// A child whose stdout and stderr are appended to `log` (the clips' renders
// share one); it inherits this process's environment (CYCLONEDDS_URI:
// loopback, set in main) and is stopped and reaped when the handle goes.
ChildProcess Spawn(const std::vector<std::string>& args, const std::string& log) {
  ChildProcess child;
  child.Start(args, {}, log, ChildProcess::LogMode::kAppend);
  return child;
}

// True if the child exits with status 0 within `timeout_s` (else it is killed).
bool Succeeds(ChildProcess& child, double timeout_s) {
  const std::optional<int> status = child.Wait(timeout_s);
  if (!status) child.Stop();
  return status && *status == 0;
}

// Rendering one 60-frame clip takes about a minute of CPU; a loaded machine
// may take several. Far beyond that, something hangs.
constexpr double kRenderTimeoutS = 900.0;
// kerfd may take long to stop while a preload is still decoding.
constexpr double kStopGraceS = 10.0;

bool ClipRendered(const fs::path& clip) {
  std::error_code ec;
  if (!fs::exists(clip / "gt_markers.yml", ec) || !fs::exists(clip / "calib.yml", ec)) return false;
  int frames = 0;
  for (const auto& e : fs::directory_iterator(clip / "frames", ec)) {
    frames += e.path().extension() == ".png" ? 1 : 0;
  }
  return frames == kClipFrames;
}

// Renders the clips (two at a time: the machine has two cores) and stores
// each clip's ground-truth tag map as beam "bench-<clip>". Idempotent.
bool PrepareData(std::string* error) {
  const fs::path dir = DataDir();
  if (fs::exists(dir / "ready")) return true;
  fs::create_directories(dir);
  const std::string log = (dir / "prepare.log").string();
  std::vector<ChildProcess> running;
  for (const char* clip : kClips) {
    if (ClipRendered(dir / clip)) continue;  // an interrupted preparation resumes
    running.push_back(Spawn({"/usr/bin/nice", KERF_BENCH_KERF, "synth", "--builtin", clip, "-o",
                             (dir / clip).string(), "--max-frames", std::to_string(kClipFrames)},
                            log));
    if (running.size() == 2) {
      for (ChildProcess& p : running) {
        if (!Succeeds(p, kRenderTimeoutS)) {
          *error = "kerf synth failed (see " + log + ")";
          return false;
        }
      }
      running.clear();
    }
  }
  for (ChildProcess& p : running) {
    if (!Succeeds(p, kRenderTimeoutS)) {
      *error = "kerf synth failed (see " + log + ")";
      return false;
    }
  }
  // The ground-truth tag map of each clip, stored as its beam's version 1.
  fs::remove_all(dir / "store");
  std::unique_ptr<kerf::MapStore> store;
  kerf::StoreOptions store_options;
  store_options.create = true;
  kerf::Status s = kerf::MapStore::Open((dir / "store").string(), store_options, &store);
  for (const char* clip : kClips) {
    kerf::AddVersionRequest add;
    add.map.beam_id = std::string("bench-") + clip;
    add.map.family = "stag-hd11";
    add.map.tag_size = 0.020;
    add.tool = "bench_image_pipeline";
    add.note = "ground truth of kerf synth --builtin " + std::string(clip);
    if (s.ok())
      s = kerf::ReadGroundTruthMarkers((dir / clip / "gt_markers.yml").string(), &add.map.markers);
    kerf::AddVersionResult added;
    if (s.ok()) s = store->AddVersion(add.map.beam_id, add, &added);
  }
  if (!s.ok()) {
    *error = "storing the ground-truth maps: " + s.message();
    return false;
  }
  std::ofstream(dir / "ready") << "ok\n";
  return true;
}

ChildProcess StartKerfd(int domain, int tools) {
  const fs::path dir = DataDir();
  const fs::path cfg = dir / ("kerfd-" + std::to_string(tools) + ".yaml");
  std::ofstream out(cfg);
  out << "log_level: warning\ndds: {domain: " << domain << ", config: '" << kLoopback << "'}\n"
      << "store: '" << (dir / "store").string() << "'\ntools:\n";
  for (int i = 0; i < tools; ++i) {
    const std::string clip = kClips[i % 4];
    out << "  - {tool_id: tool" << i << ", source: '" << (dir / clip / "frames").string()
        << "', calibration: '" << (dir / clip / "calib.yml").string() << "', fps: " << kFps
        << ", beam: bench-" << clip << ", preload: true}\n";
  }
  out.close();
  return Spawn({KERF_BENCH_KERFD, "--config", cfg.string()}, (dir / "kerfd.log").string());
}

double CpuSeconds(pid_t pid) {  // utime + stime of a process
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const size_t close = text.rfind(')');
  if (close == std::string::npos) return 0;
  std::istringstream fields(text.substr(close + 2));
  std::string f;
  double ticks = 0;
  for (int i = 3; i <= 15 && fields >> f; ++i) {
    if (i == 14 || i == 15) ticks += std::stod(f);
  }
  return ticks / static_cast<double>(sysconf(_SC_CLK_TCK));
}

struct ToolCounts {
  uint64_t published = 0, dropped = 0;
};

std::map<std::string, ToolCounts> Counts(const kerf::Client& c) {
  std::map<std::string, ToolCounts> out;
  if (auto st = c.Status()) {
    for (const auto& t : st->tools) out[t.tool_id] = {t.frames_published, t.frames_dropped};
  }
  return out;
}

void BM_ImagePipelineEndToEnd(benchmark::State& state) {
  const int tools = static_cast<int>(state.range(0));
  std::string error;
  if (!PrepareData(&error)) {
    state.SkipWithError(error.c_str());
    return;
  }
  for (auto _ : state) {
    const int domain = 80 + tools;
    ChildProcess kerfd = StartKerfd(domain, tools);
    kerf::ClientOptions o;
    o.domain_id = domain;
    auto c = kerf::Client::Create(o, &error);
    if (!c || !c->WaitForServer(30.0)) {
      kerfd.Stop(kStopGraceS);
      state.SkipWithError("kerfd did not come up (see kerfd.log in the data folder)");
      return;
    }
    // Every tool tracking (preloading and the first full-image searches done).
    const auto t0 = std::chrono::steady_clock::now();
    bool all = false;
    while (!all && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(60)) {
      all = true;
      for (int i = 0; i < tools; ++i) {
        auto p = c->Latest("tool" + std::to_string(i));
        all = all && p && p->state == kerf::client::TrackingState::kOk;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    if (!all) {
      kerfd.Stop(kStopGraceS);
      state.SkipWithError("not every tool tracked within 60 s");
      return;
    }
    std::this_thread::sleep_for(std::chrono::duration<double>(kWarmupS));

    std::mutex m;
    std::map<std::string, std::vector<double>> latency_ms;
    std::map<std::string, uint64_t> last_seq;
    int64_t gaps = 0, ok = 0, total = 0;
    const auto counts0 = Counts(*c);
    const double cpu0 = CpuSeconds(kerfd.pid());
    const auto w0 = std::chrono::steady_clock::now();
    const int id = c->OnPose("", [&](const ToolPose& p) {
      std::lock_guard<std::mutex> lock(m);
      latency_ms[p.tool_id].push_back((p.receive_time - p.exposure_time) * 1e3);
      ++total;
      ok += p.state == kerf::client::TrackingState::kOk ? 1 : 0;
      auto it = last_seq.find(p.tool_id);
      if (it != last_seq.end() && p.frame_seq > it->second + 1) {
        gaps += static_cast<int64_t>(p.frame_seq - it->second - 1);
      }
      last_seq[p.tool_id] = p.frame_seq;
    });
    std::this_thread::sleep_for(std::chrono::duration<double>(kMeasureS));
    c->RemoveCallback(id);
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
    const double cpu = CpuSeconds(kerfd.pid()) - cpu0;
    // The status is published once a second: wait for one that covers the window.
    std::this_thread::sleep_for(std::chrono::milliseconds(1200));
    const auto counts1 = Counts(*c);
    kerfd.Stop(kStopGraceS);

    std::lock_guard<std::mutex> lock(m);
    std::vector<double> all_ms;
    double worst_p99 = 0;
    for (auto& [tool, v] : latency_ms) {
      all_ms.insert(all_ms.end(), v.begin(), v.end());
      worst_p99 = std::max(worst_p99, Percentile(v, 0.99));
    }
    uint64_t dropped = 0, published = 0;
    for (const auto& [tool, n] : counts1) {
      const auto it = counts0.find(tool);
      const ToolCounts before = it == counts0.end() ? ToolCounts{} : it->second;
      dropped += n.dropped - before.dropped;
      published += n.published - before.published;
    }
    double load[3] = {0, 0, 0};
    getloadavg(load, 3);
    state.counters["samples"] = static_cast<double>(all_ms.size());
    state.counters["p50_ms"] = Percentile(all_ms, 0.5);
    state.counters["p99_ms"] = Percentile(all_ms, 0.99);
    state.counters["worst_tool_p99_ms"] = worst_p99;
    state.counters["fps_per_tool"] = static_cast<double>(all_ms.size()) / wall / tools;
    state.counters["tracked_pct"] = total > 0 ? 100.0 * ok / total : 0.0;
    state.counters["server_dropped"] = static_cast<double>(dropped);
    state.counters["seq_gaps"] = static_cast<double>(gaps);
    state.counters["kerfd_cores"] = cpu / wall;
    state.counters["cpu_ms_per_frame"] = published > 0 ? cpu * 1e3 / published : 0.0;
    state.counters["load1"] = load[0];
    state.SetIterationTime(wall);
  }
}

BENCHMARK(BM_ImagePipelineEndToEnd)
    ->Arg(1)
    ->Arg(2)
    ->Arg(4)
    ->Iterations(1)
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) {
  // Loopback only, for this process and every kerfd it starts.
  setenv("CYCLONEDDS_URI", ("file://" + kLoopback).c_str(), 1);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
