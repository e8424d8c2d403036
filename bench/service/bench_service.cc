// Service benchmarks over real Cyclone DDS on loopback, each against a kerfd
// process (cross-process: in-process readers would bypass the network):
//   BM_DdsperfRoundTrip     ddsperf ping/pong round trip, same run, same config
//   BM_PosePublishToCallback  kerfd publish -> client callback latency (200 Hz tool)
//   BM_EndToEnd/N           exposure -> client callback, N tools at 30 fps
//   BM_MeshLateJoiner       5 MB mesh: client created -> mesh in its cache
//   BM_ServerMemory         kerfd RSS with 4 tools and 50 beams in the store
// Figures are counters (milliseconds / microseconds / MB), one iteration each.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <regex>
#include <sstream>
#include <thread>
#include <vector>

#include "client-sdk/client.h"
#include "server/core/sample_stats.h"
#include "tools/testing/child_process.h"

namespace {

using kerf::Percentile;

namespace fs = std::filesystem;
using kerf::client::ToolPose;
using kerf::testing::ChildProcess;

const std::string kLoopback = std::string(KERF_SOURCE_DIR) + "/deploy/cyclonedds-loopback.xml";

fs::path WorkDir() {
  static const fs::path dir = [] {
    fs::path d = fs::temp_directory_path() / ("kerf-bench-service-" + std::to_string(getpid()));
    fs::create_directories(d);
    return d;
  }();
  return dir;
}

// A child whose stdout and stderr go to `log`; it inherits this process's
// environment (CYCLONEDDS_URI: loopback, set in main) and is stopped and
// reaped when the handle goes out of scope.
ChildProcess Spawn(const std::vector<std::string>& args, const std::string& log) {
  ChildProcess child;
  child.Start(args, {}, log);
  return child;
}

// A kerfd with `tools` orbit tools at `fps` (all tracking beam "bench" from
// the store) and the given store folder.
ChildProcess StartKerfd(int domain, int tools, double fps, const fs::path& store) {
  const fs::path cfg = WorkDir() / ("kerfd-" + std::to_string(domain) + ".yaml");
  std::ofstream out(cfg);
  out << "log_level: warning\ndds: {domain: " << domain << ", config: '" << kLoopback << "'}\n"
      << "store: '" << store.string() << "'\ntools:\n";
  for (int i = 0; i < tools; ++i) {
    out << "  - {tool_id: tool" << i << ", source: 'orbit:0." << (3 + i) << "', fps: " << fps
        << ", beam: bench}\n";
  }
  out.close();
  return Spawn({KERF_BENCH_KERFD, "--config", cfg.string()}, (WorkDir() / "kerfd.log").string());
}

// A store with `beams` grid meshes of n x n quads (about 24*n*n bytes each on the wire).
fs::path MakeStore(const std::string& name, int beams, int n) {
  const fs::path dir = WorkDir() / name;
  fs::create_directories(dir);
  for (int b = 0; b < beams; ++b) {
    const std::string id = beams == 1 ? "bench" : (b == 0 ? "bench" : "beam" + std::to_string(b));
    std::ofstream ply(dir / (id + ".ply"), std::ios::binary);
    const int nv = (n + 1) * (n + 1), nf = 2 * n * n;
    ply << "ply\nformat binary_little_endian 1.0\nelement vertex " << nv
        << "\nproperty float x\nproperty float y\nproperty float z\nelement face " << nf
        << "\nproperty list uchar int vertex_indices\nend_header\n";
    for (int j = 0; j <= n; ++j) {
      for (int i = 0; i <= n; ++i) {
        const float v[3] = {1.2f * i / n, 0.12f * j / n, 0.12f};
        ply.write(reinterpret_cast<const char*>(v), sizeof v);
      }
    }
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < n; ++i) {
        const int a = j * (n + 1) + i, bb = a + 1, c = a + n + 1, d = c + 1;
        const int t1[3] = {a, bb, d}, t2[3] = {a, d, c};
        const unsigned char three = 3;
        ply.write(reinterpret_cast<const char*>(&three), 1);
        ply.write(reinterpret_cast<const char*>(t1), sizeof t1);
        ply.write(reinterpret_cast<const char*>(&three), 1);
        ply.write(reinterpret_cast<const char*>(t2), sizeof t2);
      }
    }
  }
  return dir;
}

std::unique_ptr<kerf::Client> Connect(int domain) {
  kerf::ClientOptions o;
  o.domain_id = domain;
  std::string error;
  auto c = kerf::Client::Create(o, &error);
  if (c && !c->WaitForServer(15.0)) c.reset();
  return c;
}

void BM_DdsperfRoundTrip(benchmark::State& state) {
  for (auto _ : state) {
    const std::string log = (WorkDir() / "ping.log").string();
    ChildProcess pong =
        Spawn({"/usr/bin/ddsperf", "-D4", "-i", "90", "pong"}, (WorkDir() / "pong.log").string());
    ChildProcess ping = Spawn({"/usr/bin/ddsperf", "-D4", "-i", "90", "ping"}, log);
    // -D4: ping ends by itself after 4 s; a hung one is stopped below.
    if (!ping.Wait(60.0)) ping.Stop();
    pong.Stop();
    // Last "... 50% X us 90% Y us 99% Z us" line of ping's output.
    std::ifstream in(log);
    std::string line, last;
    while (std::getline(in, line)) {
      if (line.find("99%") != std::string::npos) last = line;
    }
    std::smatch m;
    if (std::regex_search(last, m, std::regex("50% ([0-9.]+)us 90% ([0-9.]+)us 99% ([0-9.]+)us"))) {
      state.counters["rtt_p50_us"] = std::stod(m[1]);
      state.counters["rtt_p99_us"] = std::stod(m[3]);
    } else {
      state.SkipWithError(("cannot parse ddsperf output: " + last).c_str());
    }
    state.SetIterationTime(4.0);
  }
}

// Latencies (ms) per tool over `seconds` of callbacks.
std::map<std::string, std::vector<double>> Collect(kerf::Client& c, double seconds,
                                                   bool from_exposure,
                                                   std::map<std::string, int64_t>* gaps) {
  std::mutex m;
  std::map<std::string, std::vector<double>> lat;
  std::map<std::string, uint64_t> last_seq;
  const int id = c.OnPose("", [&](const ToolPose& p) {
    if (p.state != kerf::client::TrackingState::kOk) return;
    std::lock_guard<std::mutex> lock(m);
    lat[p.tool_id].push_back((p.receive_time - (from_exposure ? p.exposure_time : p.publish_time)) *
                             1e3);
    auto it = last_seq.find(p.tool_id);
    if (it != last_seq.end() && gaps && p.frame_seq > it->second + 1) {
      (*gaps)[p.tool_id] += static_cast<int64_t>(p.frame_seq - it->second - 1);
    }
    last_seq[p.tool_id] = p.frame_seq;
  });
  std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
  c.RemoveCallback(id);
  std::lock_guard<std::mutex> lock(m);
  return lat;
}

void BM_PosePublishToCallback(benchmark::State& state) {
  for (auto _ : state) {
    const fs::path store = MakeStore("store-small", 1, 4);
    ChildProcess kerfd = StartKerfd(91, 1, 200.0, store);
    auto c = Connect(91);
    if (!c) {
      kerfd.Stop();
      state.SkipWithError("no kerfd");
      return;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    auto lat = Collect(*c, 5.0, false, nullptr);
    kerfd.Stop();
    const auto& v = lat["tool0"];
    state.counters["samples"] = v.size();
    state.counters["p50_us"] = Percentile(v, 0.5) * 1e3;
    state.counters["p99_us"] = Percentile(v, 0.99) * 1e3;
    // The tail beyond p99: one stall in 1000 samples does not move p99 much
    // but is what a head-of-line-blocked reliable reader would show.
    state.counters["max_us"] = Percentile(v, 1.0) * 1e3;
    state.counters["over_1ms"] =
        static_cast<double>(std::count_if(v.begin(), v.end(), [](double ms) { return ms > 1.0; }));
    double load[3] = {0, 0, 0};
    getloadavg(load, 3);
    state.counters["load1"] = load[0];
    state.SetIterationTime(5.0);
  }
}

void BM_EndToEnd(benchmark::State& state) {
  const int tools = static_cast<int>(state.range(0));
  for (auto _ : state) {
    const fs::path store = MakeStore("store-small", 1, 4);
    ChildProcess kerfd = StartKerfd(92 + tools, tools, 30.0, store);
    auto c = Connect(92 + tools);
    if (!c) {
      kerfd.Stop();
      state.SkipWithError("no kerfd");
      return;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    std::map<std::string, int64_t> gaps;
    auto lat = Collect(*c, 6.0, true, &gaps);
    uint64_t dropped = 0;
    if (auto st = c->Status()) {
      for (const auto& t : st->tools) dropped += t.frames_dropped;
    }
    kerfd.Stop();
    std::vector<double> all;
    int64_t gap_total = 0;
    for (auto& [id, v] : lat) all.insert(all.end(), v.begin(), v.end());
    for (auto& [id, g] : gaps) gap_total += g;
    state.counters["samples"] = all.size();
    state.counters["p50_ms"] = Percentile(all, 0.5);
    state.counters["p99_ms"] = Percentile(all, 0.99);
    state.counters["server_dropped"] = dropped;
    state.counters["seq_gaps"] = gap_total;
    state.SetIterationTime(6.0);
  }
}

void BM_MeshLateJoiner(benchmark::State& state) {
  for (auto _ : state) {
    // 375 x 375 quads: 141,376 vertices and 281,250 triangles, 5.07 MB on
    // the wire (float vertices, uint32 indices).
    const fs::path store = MakeStore("store-5mb", 1, 375);
    ChildProcess kerfd = StartKerfd(97, 1, 30.0, store);
    std::this_thread::sleep_for(std::chrono::seconds(2));  // server up and publishing first
    const auto t0 = std::chrono::steady_clock::now();
    kerf::ClientOptions o;
    o.domain_id = 97;
    std::string error;
    auto c = kerf::Client::Create(o, &error);
    bool got = false;
    size_t bytes = 0;
    while (c && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(20)) {
      if (auto m = c->Mesh("bench")) {
        got = true;
        bytes = m->vertices.size() * 4 + m->triangles.size() * 4;
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    kerfd.Stop();
    if (!got) {
      state.SkipWithError("mesh did not arrive within 20 s");
      return;
    }
    state.counters["mesh_MB"] = bytes / 1e6;
    state.counters["join_to_mesh_ms"] = s * 1e3;
    state.SetIterationTime(s);
  }
}

double RssMb(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  }
  return 0;
}

void BM_ServerMemory(benchmark::State& state) {
  for (auto _ : state) {
    // 50 beams of 60 x 60 quads (about 87 KB of mesh each on the wire).
    const fs::path store = MakeStore("store-50", 50, 60);
    ChildProcess kerfd = StartKerfd(98, 4, 30.0, store);
    auto c = Connect(98);
    std::this_thread::sleep_for(std::chrono::seconds(4));
    const double rss = RssMb(kerfd.pid());
    uint32_t beams = 0;
    if (c) {
      if (auto st = c->Status()) beams = st->num_beams;
    }
    kerfd.Stop();
    state.counters["rss_MB"] = rss;
    state.counters["beams"] = beams;
    state.SetIterationTime(4.0);
  }
}

BENCHMARK(BM_DdsperfRoundTrip)->Iterations(1)->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PosePublishToCallback)->Iterations(1)->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_EndToEnd)
    ->Arg(1)
    ->Arg(2)
    ->Arg(4)
    ->Iterations(1)
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_MeshLateJoiner)->Iterations(1)->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ServerMemory)->Iterations(1)->UseManualTime()->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) {
  // Loopback only, for this process and every kerfd/ddsperf it starts.
  setenv("CYCLONEDDS_URI", ("file://" + kLoopback).c_str(), 1);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  std::error_code ec;
  fs::remove_all(WorkDir(), ec);
  return 0;
}
