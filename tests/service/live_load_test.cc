// The demo's live phase under load (#13, "Under load"): kerfd's service with
// the real mapping engine and marker trackers, a mapping camera at 15 fps and
// two tool cameras at 30 fps (the demo's drill and saw), while bounded CPU
// hogs (2 per core, nice 0: a build beside kerfd) run on the same cores.
// Correctness, not speed, is asserted: the live session maps the whole beam
// (every frame mapped, or left out by the coverage-aware selection and
// counted), the complete map becomes current, its tags match the ground
// truth, and both tools then track against it. Latencies and the status's
// load report are printed (docs/benchmarks/service.md), never asserted.
//
// Before #13's fixes the same run dropped most of the sweep (drop-oldest
// queue, the mapper at nice 10 starved by the hogs) and mapped a fraction of
// the tags. Budget: the hogs stop by themselves after 150 s; the test's
// waits are bounded.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iterator>
#include <memory>
#include <mutex>
#include <set>
#include <thread>

#include "client-sdk/client.h"
#include "idl/wire.h"
#include "mapstore/store/map_store.h"
#include "server/core/sample_stats.h"
#include "server/service/engine/image_pipeline.h"
#include "server/service/engine/mapping_engine.h"
#include "server/service/load_report.h"
#include "server/service/pose_service.h"
#include "server/service/thread_priority.h"
#include "server/slam/map_evaluation.h"
#include "tests/service/rendered_sweep.h"
#include "tests/service/service_test_util.h"
#include "tests/support/cpu_hog.h"
#include "tests/support/test_env.h"

namespace kerf::service {
namespace {

using testing::RenderedSweep;

// The rendered sweep as a camera at `fps` (wall-clock stamps, paced like a
// real camera: a late frame is not made up for). `once`: frame 0 until go,
// then the sweep once, then its last frame; otherwise it loops from `offset`.
class ReplaySource : public FrameSource {
 public:
  ReplaySource(double fps, bool once, size_t offset) : fps_(fps), once_(once), index_(offset) {}
  Status Open() override {
    next_ = std::chrono::steady_clock::now();
    return Status::Ok();
  }
  ReadResult Read(Frame* frame, std::string*) override {
    next_ += std::chrono::duration_cast<std::chrono::steady_clock::duration>(
        std::chrono::duration<double>(1.0 / fps_));
    std::this_thread::sleep_until(next_);
    const auto now = std::chrono::steady_clock::now();
    if (now > next_ + std::chrono::milliseconds(100)) next_ = now;  // no burst after a stall
    const std::vector<Frame>& frames = RenderedSweep().frames;
    size_t i = 0;
    if (once_) {
      if (go) {
        i = std::min<size_t>(played.load(), frames.size() - 1);
        if (played < frames.size()) ++played;
      }
    } else {
      i = index_++ % frames.size();
    }
    *frame = frames[i];
    frame->seq = seq_++;
    frame->exposure_time = wire::NowUnixSeconds();
    return ReadResult::kFrame;
  }
  std::string uri() const override { return once_ ? "sweep-once" : "sweep-loop"; }

  std::atomic<bool> go{false};
  std::atomic<size_t> played{0};

 private:
  const double fps_;
  const bool once_;
  size_t index_;
  uint64_t seq_ = 0;
  std::chrono::steady_clock::time_point next_;
};

struct LiveRun {
  client::RequestResult finish;
  std::set<int> mapped_ids;
  double corner_rms_m = 0.0;
  int ok_poses[2] = {0, 0};
  int poses[2] = {0, 0};
  std::vector<double> latency_ms[2];           // exposure -> this client, tracked poses
  std::optional<client::ServerStatus> status;  // while the tools tracked
};

// One live phase: map the beam through the request API, then relocalize the
// two tools ("auto") and stream for `stream_s` seconds.
void RunLivePhase(int domain, const std::filesystem::path& root, double stream_s, LiveRun* run) {
  const testing::Sweep& sweep = RenderedSweep();
  {
    std::unique_ptr<MapStore> store;  // the trackers open an existing store
    ASSERT_TRUE(MapStore::Open(root.string(), StoreOptions(), &store).ok());
  }
  auto catalog = std::make_shared<InMemoryBeamCatalog>();
  MappingEngineOptions mo;
  mo.store_root = root.string();
  mo.reconstruct = testing::Reconstruct;
  auto engine = std::make_shared<MappingEngine>(mo);
  PoseService server(testing::ServiceOptionsOn(domain), catalog, engine, {});
  ReplaySource* mapper_source = nullptr;
  const char* kTools[] = {"mapper", "drill", "saw"};
  for (const char* id : kTools) {
    ToolSpec spec;
    spec.session.tool_id = id;
    const bool mapper = std::string(id) == "mapper";
    spec.session.fps = mapper ? 15.0 : 30.0;
    spec.session.priority.nice = -5;  // as kerfd asks (best effort without CAP_SYS_NICE)
    auto source =
        std::make_unique<ReplaySource>(spec.session.fps, mapper, std::string(id) == "saw" ? 40 : 0);
    if (mapper) mapper_source = source.get();
    spec.source = std::move(source);
    ASSERT_TRUE(MakeImageTracker(root.string(), sweep.camera, sweep.family, &spec.tracker).ok());
    engine->AddTool(id, MappingTool{sweep.camera, sweep.family, sweep.tag_size});
    ASSERT_TRUE(server.AddTool(std::move(spec)).ok());
  }
  ASSERT_TRUE(server.Start().ok());
  client::ClientOptions co;
  co.domain_id = domain;
  std::string error;
  auto client = client::Client::Create(co, &error);
  ASSERT_TRUE(client) << error;
  ASSERT_TRUE(client->WaitForServer(20.0));

  client::RequestResult r = client->StartMapping("mapper", "live-beam", 20.0).get();
  ASSERT_TRUE(r.ok) << r.message;
  mapper_source->go = true;
  // The sweep takes 80 / 15 fps = 5.3 s at camera rate; a loaded machine
  // delivers it late, never faster.
  ASSERT_TRUE(
      testing::WaitUntil([&] { return mapper_source->played >= sweep.frames.size(); }, 120.0));
  run->finish = client->FinishMapping("mapper", 180.0).get();
  ASSERT_TRUE(run->finish.ok) << run->finish.message;

  std::unique_ptr<MapStore> store;
  ASSERT_TRUE(MapStore::Open(root.string(), StoreOptions(), &store).ok());
  BeamMap map;
  ASSERT_TRUE(store->LoadMap("live-beam", 0, &map).ok());
  for (const MapMarker& m : map.markers) run->mapped_ids.insert(m.id);
  CornerErrorStats corner;
  ASSERT_TRUE(MarkerCornerError(map.markers, sweep.truth, &corner).ok());
  run->corner_rms_m = corner.rms;

  for (const char* tool : {"drill", "saw"}) {
    r = client->Relocalize(tool, "auto", 20.0).get();
    ASSERT_TRUE(r.ok) << r.message;
  }
  std::mutex mutex;
  client->OnPose("", [&](const client::ToolPose& p) {
    const int k = p.tool_id == "drill" ? 0 : p.tool_id == "saw" ? 1 : -1;
    if (k < 0) return;
    std::lock_guard<std::mutex> lock(mutex);
    ++run->poses[k];
    if (p.state == client::TrackingState::kOk && p.beam_id == "live-beam") {
      ++run->ok_poses[k];
      run->latency_ms[k].push_back(1e3 * (p.receive_time - p.exposure_time));
    }
  });
  std::this_thread::sleep_for(std::chrono::duration<double>(stream_s));
  run->status = client->Status();
  server.Stop();
}

void Print(const char* what, const LiveRun& run, size_t truth) {
  const client::RequestResult& f = run.finish;
  std::printf("%s: %zu of %zu tags mapped, corner RMS %.2f mm; %s\n", what, run.mapped_ids.size(),
              truth, run.corner_rms_m * 1e3, f.message.c_str());
  for (int k = 0; k < 2; ++k) {
    std::printf("  %-6s %d of %d poses tracked, exposure->client p50 %.1f ms, p99 %.1f ms\n",
                k ? "saw" : "drill", run.ok_poses[k], run.poses[k],
                Percentile(run.latency_ms[k], 0.50), Percentile(run.latency_ms[k], 0.99));
  }
  if (!run.status) return;
  for (const client::ToolStatus& t : run.status->tools) {
    std::printf(
        "  %-6s status: %5.1f fps (of %.0f), exposure->publish p50 %.1f ms p99 %.1f ms, process "
        "p50 %.1f ms, CPU %.2f ms/frame, dropped %llu%s%s\n",
        t.tool_id.c_str(), t.fps, t.fps_target, t.latency_p50_ms, t.latency_p99_ms,
        t.process_ms_p50, t.cpu_ms_per_frame, static_cast<unsigned long long>(t.frames_dropped),
        t.overloaded ? "; overloaded: " : "", t.load_message.c_str());
  }
  std::printf("  load average %.1f, tools need %.2f of %u cores%s%s\n", run.status->load_average,
              run.status->cpu_cores_needed, run.status->cpu_cores,
              run.status->overloaded ? "; " : "", run.status->load_message.c_str());
}

void ExpectCorrect(const char* what, const LiveRun& run, size_t truth) {
  const client::RequestResult& f = run.finish;
  EXPECT_TRUE(f.made_current) << what << ": " << f.current_reason;
  EXPECT_EQ(f.current_version, f.map_version) << what;
  EXPECT_TRUE(f.mesh_error.empty()) << what << ": " << f.mesh_error;
  // The whole beam: as many tags as a quiet offline sweep maps (>= 90 % of
  // the rendered ones, mapping_engine_test), accurate to the millimetre.
  EXPECT_GE(run.mapped_ids.size(), truth * 9 / 10) << what << ": " << f.message;
  EXPECT_LT(run.corner_rms_m, 0.002) << what;
  for (int k = 0; k < 2; ++k) {
    // Both tools track: most of what they published is a pose on the new map.
    EXPECT_GT(run.ok_poses[k], 10) << what << (k ? ": saw" : ": drill");
    EXPECT_GT(run.ok_poses[k], run.poses[k] / 2) << what << (k ? ": saw" : ": drill");
  }
}

TEST(LiveLoadTest, MapsTheWholeBeamAndTracksBesideCpuHogs) {
  const size_t truth = RenderedSweep().truth.size();
  ASSERT_GT(truth, 10u);
  // Quiet first (the reference), then with 2 hogs per core beside it.
  LiveRun quiet;
  RunLivePhase(93, testing::TempDir() / "quiet", 4.0, &quiet);
  ASSERT_FALSE(::testing::Test::HasFatalFailure());
  Print("quiet", quiet, truth);
  ExpectCorrect("quiet", quiet, truth);

  LiveRun loaded;
  {
    testing::CpuHog hogs(2 * AvailableCpuCores(), 150);
    RunLivePhase(94, testing::TempDir() / "hogs", 4.0, &loaded);
  }
  ASSERT_FALSE(::testing::Test::HasFatalFailure());
  Print("beside CPU hogs", loaded, truth);
  ExpectCorrect("beside CPU hogs", loaded, truth);
  // The result does not depend on the load beyond the documented degrade:
  // the frames left out under load are chosen for least view, so the map
  // keeps (almost) every tag the quiet run mapped.
  std::vector<int> lost;
  std::set_difference(quiet.mapped_ids.begin(), quiet.mapped_ids.end(), loaded.mapped_ids.begin(),
                      loaded.mapped_ids.end(), std::back_inserter(lost));
  EXPECT_LE(lost.size(), quiet.mapped_ids.size() / 20)
      << lost.size() << " of the quiet run's tags missing under load";
}

}  // namespace
}  // namespace kerf::service
