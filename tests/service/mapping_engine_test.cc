// The mapping backend (server/service/engine/mapping_engine.h) on a short
// rendered mapping sweep (tools/synth): frames through MappingSession, then
// Finish() -> global BA, mesh, a new MapStore version, the beam record;
// checked against the scene's ground truth. Small frames and a short beam
// keep it fast.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <opencv2/core.hpp>
#include <set>
#include <thread>
#include <vector>

#include "client-sdk/client.h"
#include "idl/wire.h"
#include "mapstore/store/map_store.h"
#include "server/reconstruct/beam_reconstruction.h"
#include "server/reconstruct/reconstruct_io.h"
#include "server/service/engine/image_pipeline.h"
#include "server/service/engine/mapping_engine.h"
#include "server/service/pose_service.h"
#include "server/slam/map_evaluation.h"
#include "tests/service/rendered_sweep.h"
#include "tests/service/service_test_util.h"
#include "tools/synth/scene.h"
#include "tools/synth/scene_renderer.h"
#include "tools/synth/sequence.h"

namespace kerf::service {
namespace {

using testing::Reconstruct;
using testing::RenderedSweep;
using testing::Sweep;

class MappingEngineTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = std::filesystem::path(::testing::TempDir()) /
            ("mapping_engine_" +
             std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    std::filesystem::remove_all(root_);
  }
  void TearDown() override { std::filesystem::remove_all(root_); }

  std::unique_ptr<MappingEngine> Engine(MeshReconstructor reconstruct) {
    const Sweep& sweep = RenderedSweep();
    MappingEngineOptions options;
    options.store_root = root_.string();
    options.reconstruct = std::move(reconstruct);
    options.queue_frames = RenderedSweep().frames.size();
    auto engine = std::make_unique<MappingEngine>(options);
    engine->AddTool("drill", MappingTool{sweep.camera, sweep.family, sweep.tag_size});
    return engine;
  }

  // Feeds the sweep as fast as it goes: the queue holds all of it, so no
  // frame is dropped and the result does not depend on timing.
  static void Feed(MappingSession* session) {
    for (const Frame& f : RenderedSweep().frames) session->AddFrame(f);
  }

  std::filesystem::path root_;
};

TEST_F(MappingEngineTest, MapsStoresAndReconstructsTheBeam) {
  const Sweep& sweep = RenderedSweep();
  ASSERT_FALSE(sweep.frames.empty());
  auto engine = Engine(Reconstruct);
  std::unique_ptr<MappingSession> session;
  Status s = engine->Start("drill", "beam-1", nullptr, &session);
  ASSERT_TRUE(s.ok()) << s.message();
  Feed(session.get());
  BeamRecord record;
  FinishMappingResult result;
  result.mesh_error = "not cleared";
  s = session->Finish({}, &record, &result);
  const std::string& mesh_error = result.mesh_error;
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_TRUE(mesh_error.empty()) << mesh_error;
  EXPECT_EQ(record.map_version, 1u);  // the store's number

  EXPECT_EQ(record.beam_id, "beam-1");
  EXPECT_EQ(record.family, sweep.family);
  EXPECT_DOUBLE_EQ(record.tag_size, sweep.tag_size);
  std::set<int> truth_ids;
  for (const MapMarker& m : sweep.truth) truth_ids.insert(m.id);
  ASSERT_GE(record.marker_ids.size(), truth_ids.size() * 9 / 10)
      << record.marker_ids.size() << " of " << truth_ids.size() << " tags mapped";
  for (int id : record.marker_ids) EXPECT_TRUE(truth_ids.count(id)) << "tag " << id;
  ASSERT_TRUE(record.mesh);
  EXPECT_FALSE(record.mesh->triangles.empty());

  // The stored version loads back and matches the ground truth.
  std::unique_ptr<MapStore> store;
  StoreOptions store_options;
  store_options.create = false;
  s = MapStore::Open(root_.string(), store_options, &store);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(store->ResolveVersion("beam-1", 0), 1);
  BeamMap map;
  s = store->LoadMap("beam-1", 0, &map);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(map.markers.size(), record.marker_ids.size());
  EXPECT_EQ(map.family, sweep.family);
  CornerErrorStats error;
  s = MarkerCornerError(map.markers, sweep.truth, &error);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_LT(error.rms, 0.002) << "corner RMS " << error.rms * 1e3 << " mm";
  // Live mapping runs the hybrid keypoints (mapping_keypoints defaults on):
  // the stored version keeps them with their keyframe observations, and those
  // re-project onto the wood where they were seen.
  ASSERT_FALSE(map.keypoints.empty());
  double squared = 0;
  size_t observations = 0;
  for (const Keyframe& kf : map.keyframes) {
    for (const KeypointObservation& o : kf.keypoint_observations) {
      Eigen::Vector2d px;
      ASSERT_TRUE(map.camera.Project(
          kf.T_beam_camera.inverse() * map.keypoints[o.keypoint].position_beam, &px));
      squared += (px - o.pixel).squaredNorm();
      ++observations;
    }
  }
  ASSERT_GE(observations, 2 * map.keypoints.size());
  // 2.20 px measured since the STag side refit (#20.1) moved the tag corners
  // the keyframe poses rest on (below 2 px before); a broken keypoint BA is
  // tens of pixels.
  EXPECT_LT(std::sqrt(squared / observations), 3.0) << observations << " keypoint observations";
  std::printf("%zu of %zu tags mapped from %zu frames, corner RMS %.2f mm, mesh %zu triangles\n",
              record.marker_ids.size(), truth_ids.size(), sweep.frames.size(), error.rms * 1e3,
              record.mesh->triangles.size());
  TriangleMesh mesh;
  s = store->LoadMesh("beam-1", 0, &mesh);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(mesh.triangles.size(), record.mesh->triangles.size());
  std::vector<int> ids;
  ASSERT_TRUE(store->TagIds("beam-1", 0, &ids).ok());
  EXPECT_EQ(std::set<int>(ids.begin(), ids.end()), record.marker_ids);
}

// A failed reconstruction keeps the map: stored without a mesh, the failure
// in the version's report, the record's mesh null.
TEST_F(MappingEngineTest, FailedReconstructionStillStoresTheMap) {
  auto engine = Engine([](const BeamMap&, TriangleMesh*, std::string* report_json) {
    *report_json = "{\"ok\": false}";
    return Status::Error("the -z side has no tagged face");
  });
  std::unique_ptr<MappingSession> session;
  Status s = engine->Start("drill", "beam-2", nullptr, &session);
  ASSERT_TRUE(s.ok()) << s.message();
  Feed(session.get());
  BeamRecord record;
  FinishMappingResult result;
  s = session->Finish({}, &record, &result);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(result.mesh_error, "the -z side has no tagged face");
  EXPECT_EQ(record.map_version, 1u);
  EXPECT_FALSE(record.mesh);
  EXPECT_FALSE(record.marker_ids.empty());
  std::unique_ptr<MapStore> store;
  ASSERT_TRUE(MapStore::Open(root_.string(), StoreOptions(), &store).ok());
  BeamMap map;
  ASSERT_TRUE(store->LoadMap("beam-2", 0, &map).ok());
  EXPECT_EQ(map.markers.size(), record.marker_ids.size());
  TriangleMesh mesh;
  EXPECT_FALSE(store->LoadMesh("beam-2", 0, &mesh).ok());
}

// #13 "Seen" 1: under CPU shortage a live session mapped part of the beam,
// and that version replaced the complete one as current. A partial live map
// (the first quarter of the sweep) is stored as history; the complete
// version stays current, and the result says why with the numbers. Asked
// to replace, the partial map becomes current.
TEST_F(MappingEngineTest, APartialLiveMapDoesNotReplaceACompleteOne) {
  auto engine = Engine(Reconstruct);
  // Version 1: the whole sweep.
  std::unique_ptr<MappingSession> session;
  ASSERT_TRUE(engine->Start("drill", "beam-4", nullptr, &session).ok());
  Feed(session.get());
  BeamRecord complete;
  FinishMappingResult result;
  Status s = session->Finish({}, &complete, &result);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_TRUE(result.made_current) << result.current_reason;
  ASSERT_GE(result.residual_rms_px, 0.0);  // recorded for later comparisons

  const std::vector<Frame>& frames = RenderedSweep().frames;
  for (const bool replace : {false, true}) {
    ASSERT_TRUE(engine->Start("drill", "beam-4", &complete, &session).ok());
    for (size_t i = 0; i < frames.size() / 4; ++i) session->AddFrame(frames[i]);
    BeamRecord partial;
    FinishMappingOptions options;
    options.replace_current = replace;
    s = session->Finish(options, &partial, &result);
    ASSERT_TRUE(s.ok()) << s.message();
    ASSERT_LT(partial.marker_ids.size(), complete.marker_ids.size() * 3 / 4)
        << "the first quarter of the sweep should not see most tags";
    EXPECT_EQ(result.made_current, replace) << result.current_reason;
    EXPECT_EQ(result.tags, partial.marker_ids.size());
    EXPECT_EQ(result.previous_tags, complete.marker_ids.size());
    EXPECT_LT(result.coverage, 0.75);
    std::unique_ptr<MapStore> store;
    ASSERT_TRUE(MapStore::Open(root_.string(), StoreOptions(), &store).ok());
    if (!replace) {
      EXPECT_EQ(partial.map_version, 2u);
      EXPECT_EQ(result.current_version, 1u);
      EXPECT_NE(result.current_reason.find("v1 stays current"), std::string::npos)
          << result.current_reason;
      EXPECT_NE(result.current_reason.find(std::to_string(partial.marker_ids.size()) + " tags"),
                std::string::npos)
          << result.current_reason;
      EXPECT_EQ(store->ResolveVersion("beam-4", 0), 1);
    } else {
      EXPECT_EQ(partial.map_version, 3u);
      EXPECT_EQ(result.current_version, 3u);
      EXPECT_NE(result.current_reason.find("as requested (replace) although it is worse"),
                std::string::npos)
          << result.current_reason;
      EXPECT_EQ(store->ResolveVersion("beam-4", 0), 3);
    }
  }
}

TEST_F(MappingEngineTest, RefusesUnknownToolsAndEmptySessions) {
  auto engine = Engine(nullptr);
  std::unique_ptr<MappingSession> session;
  Status s = engine->Start("saw", "beam-3", nullptr, &session);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("saw"), std::string::npos) << s.message();
  BeamRecord other;
  other.family = "apriltag-36h11";
  s = engine->Start("drill", "beam-3", &other, &session);
  EXPECT_FALSE(s.ok());
  s = engine->Start("drill", "beam-3", nullptr, &session);
  ASSERT_TRUE(s.ok()) << s.message();
  BeamRecord record;
  FinishMappingResult result;
  s = session->Finish({}, &record, &result);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("no image frames"), std::string::npos) << s.message();
}

// The rendered sweep as a 30 fps camera: frame 0 until `go`, then the sweep
// once, then its last frame for ever (wall-clock stamps throughout).
class SweepSource : public FrameSource {
 public:
  explicit SweepSource(std::shared_ptr<std::atomic<int>> played) : played_(std::move(played)) {}
  Status Open() override { return Status::Ok(); }
  ReadResult Read(Frame* frame, std::string*) override {
    std::this_thread::sleep_for(std::chrono::milliseconds(33));
    const std::vector<Frame>& frames = RenderedSweep().frames;
    int index = 0;
    if (go) {
      index = std::min<int>(played_->load(), int(frames.size()) - 1);
      if (*played_ < int(frames.size())) ++*played_;
    }
    *frame = frames[index];
    frame->seq = seq_++;
    frame->exposure_time = wire::NowUnixSeconds();
    return ReadResult::kFrame;
  }
  std::string uri() const override { return "sweep"; }
  std::atomic<bool> go{false};

 private:
  std::shared_ptr<std::atomic<int>> played_;
  uint64_t seq_ = 0;
};

// Through the request API: start mapping, the camera sweeps, finish -> the
// stored version is replied, its mesh published, and the tool tracks the new
// beam from the store. The beam already has two versions in the store: the
// new one is the store's version 3 everywhere (reply, catalogue, mesh and
// poses on DDS) - one numbering.
TEST_F(MappingEngineTest, MapsThroughTheRequestApi) {
  constexpr int kDomain = 91;
  const Sweep& sweep = RenderedSweep();
  {
    std::unique_ptr<MapStore> store;  // the tracker opens an existing store
    ASSERT_TRUE(MapStore::Open(root_.string(), StoreOptions(), &store).ok());
    AddVersionRequest add;
    add.map.beam_id = "beam-e2e";
    add.map.family = sweep.family;
    add.map.tag_size = sweep.tag_size;
    add.map.markers = sweep.truth;
    AddVersionResult added;
    for (int v = 1; v <= 2; ++v) {
      Status s = store->AddVersion("beam-e2e", add, &added);
      ASSERT_TRUE(s.ok()) << s.message();
      ASSERT_EQ(added.version, v);
    }
  }
  auto catalog = std::make_shared<InMemoryBeamCatalog>();
  ASSERT_TRUE(LoadMapStore(root_.string(), catalog.get()).ok());
  ASSERT_TRUE(catalog->Get("beam-e2e"));
  EXPECT_EQ(catalog->Get("beam-e2e")->map_version, 2u);  // the store's current version
  std::shared_ptr<MappingEngine> engine = Engine(Reconstruct);
  PoseService server(testing::ServiceOptionsOn(kDomain), catalog, engine, {});
  auto played = std::make_shared<std::atomic<int>>(0);
  ToolSpec spec;
  spec.session.tool_id = "drill";
  auto source = std::make_unique<SweepSource>(played);
  SweepSource* sweep_source = source.get();
  spec.source = std::move(source);
  ASSERT_TRUE(MakeImageTracker(root_.string(), sweep.camera, sweep.family, &spec.tracker).ok());
  ASSERT_TRUE(server.AddTool(std::move(spec)).ok());
  ASSERT_TRUE(server.Start().ok());
  client::ClientOptions co;
  co.domain_id = kDomain;
  std::string error;
  auto client = client::Client::Create(co, &error);
  ASSERT_TRUE(client) << error;
  ASSERT_TRUE(client->WaitForServer(10.0));

  client::RequestResult r = client->StartMapping("drill", "beam-e2e").get();
  ASSERT_TRUE(r.ok) << r.message;
  sweep_source->go = true;
  ASSERT_TRUE(testing::WaitUntil([&] { return *played >= int(sweep.frames.size()); }, 30.0));
  r = client->FinishMapping("drill", 60.0).get();
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_EQ(r.beam_id, "beam-e2e");
  EXPECT_EQ(r.map_version, 3u);
  EXPECT_TRUE(r.mesh_error.empty()) << r.mesh_error;
  {
    std::unique_ptr<MapStore> store;
    ASSERT_TRUE(MapStore::Open(root_.string(), StoreOptions(), &store).ok());
    EXPECT_EQ(store->ResolveVersion("beam-e2e", 0), 3);
  }
  ASSERT_TRUE(catalog->Get("beam-e2e"));
  EXPECT_EQ(catalog->Get("beam-e2e")->map_version, 3u);
  EXPECT_GE(catalog->Get("beam-e2e")->marker_ids.size(), sweep.truth.size() * 9 / 10);
  ASSERT_TRUE(testing::WaitUntil([&] { return client->Mesh("beam-e2e").has_value(); }, 5.0));
  ASSERT_TRUE(testing::WaitUntil([&] { return client->Mesh("beam-e2e")->map_version == 3u; }, 5.0));
  EXPECT_FALSE(client->Mesh("beam-e2e")->triangles.empty());
  ASSERT_TRUE(testing::WaitUntil(
      [&] {
        auto p = client->Latest("drill");
        return p && p->state == client::TrackingState::kOk && p->beam_id == "beam-e2e";
      },
      10.0));
  EXPECT_EQ(client->Latest("drill")->map_version, 3u);
  server.Stop();
}

}  // namespace
}  // namespace kerf::service
