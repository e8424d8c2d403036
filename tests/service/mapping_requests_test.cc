// The mapping request flow (start -> frames routed to mapping -> finish on the
// mapping worker -> stored new version -> mesh published -> tool relocalized)
// and the busy replies, with a mapping backend that records the frames it is
// fed and returns a known mesh. (The real backend plugs in behind the same
// interface: server/service/mapping_backend.h.)
#include <gtest/gtest.h>

#include <atomic>
#include <set>

#include "client-sdk/client.h"
#include "server/service/pose_service.h"
#include "tests/service/service_test_util.h"

namespace kerf {
namespace {

using namespace kerf::client;  // ToolPose, RequestResult, ...

using testing::WaitUntil;

struct Counters {
  std::atomic<int> frames{0};
  std::atomic<int> finished{0};
  std::atomic<bool> fail_mesh{false};  // the next Finish() stores no mesh
  // The next Finish() reports a worse map: the current version 1 stays.
  std::atomic<bool> keep_current{false};
  std::atomic<bool> replace_asked{false};  // the last Finish() was asked to replace
};

class RecordingSession : public service::MappingSession {
 public:
  explicit RecordingSession(std::shared_ptr<Counters> c) : c_(std::move(c)) {}
  void AddFrame(const service::Frame&) override { ++c_->frames; }
  Status Finish(const service::FinishMappingOptions& options, service::BeamRecord* record,
                service::FinishMappingResult* result) override {
    *result = service::FinishMappingResult();
    if (c_->frames == 0) return Status::Error("no frames were fed to the map");
    record->marker_ids = {100, 101, 102};
    ++c_->finished;
    c_->replace_asked = options.replace_current;
    if (c_->keep_current && !options.replace_current) {
      record->map_version = 2;  // as the store numbers it
      result->made_current = false;
      result->current_version = 1;
      result->current_reason = "v1 stays current: v2 is worse: 3 tags, fewer than 40";
      result->tags = 3;
      result->previous_tags = 40;
      result->coverage = 0.025;
      result->residual_rms_px = 0.3;
      result->previous_residual_rms_px = 0.2;
      result->previous_reconstructed = true;
      result->frames_received = 90;
      result->frames_mapped = 60;
      return Status::Ok();
    }
    if (c_->fail_mesh) {
      result->mesh_error = "the -z side has no tagged face";
      return Status::Ok();
    }
    record->mesh = std::make_shared<TriangleMesh>(testing::GridBeamMesh(6));
    return Status::Ok();
  }

 private:
  std::shared_ptr<Counters> c_;
};

class RecordingBackend : public service::MappingBackend {
 public:
  explicit RecordingBackend(std::shared_ptr<Counters> c) : c_(std::move(c)) {}
  Status Start(const std::string&, const std::string&, const service::BeamRecord*,
               std::unique_ptr<service::MappingSession>* session) override {
    *session = std::make_unique<RecordingSession>(c_);
    return Status::Ok();
  }

 private:
  std::shared_ptr<Counters> c_;
};

TEST(MappingRequestsTest, StartBusyFinishStoresPublishesAndRelocalizes) {
  constexpr int kDomain = 41;
  auto counters = std::make_shared<Counters>();
  auto catalog = testing::CatalogWith({{"beam-a", {1}}});
  service::PoseService server(testing::ServiceOptionsOn(kDomain), catalog,
                              std::make_shared<RecordingBackend>(counters), {});
  ASSERT_TRUE(server.AddTool(testing::OrbitTool("drill", 60.0)).ok());
  ASSERT_TRUE(server.AddTool(testing::OrbitTool("saw", 60.0)).ok());
  ASSERT_TRUE(server.Start().ok());
  ClientOptions co;
  co.domain_id = kDomain;
  std::string error;
  auto client = Client::Create(co, &error);
  ASSERT_TRUE(client) << error;
  ASSERT_TRUE(client->WaitForServer(10.0));

  RequestResult r = client->FinishMapping("drill", 5.0).get();
  EXPECT_EQ(r.code, 5) << r.message;  // not mapping
  r = client->StartMapping("drill", "beam-new").get();
  ASSERT_TRUE(r.ok) << r.message;
  r = client->StartMapping("drill", "beam-new").get();
  EXPECT_EQ(r.code, 4) << r.message;  // busy
  r = client->Relocalize("drill", "beam-a").get();
  EXPECT_EQ(r.code, 4) << r.message;  // busy mapping
  EXPECT_NE(r.message.find("mapping"), std::string::npos);
  // Another tool is not busy.
  EXPECT_TRUE(client->Relocalize("saw", "beam-a").get().ok);

  ASSERT_TRUE(WaitUntil(
      [&] {
        auto p = client->Latest("drill");
        return counters->frames > 10 && p && p->state == TrackingState::kMapping;
      },
      5.0));

  r = client->FinishMapping("drill").get();
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_EQ(r.beam_id, "beam-new");
  EXPECT_EQ(r.map_version, 1u);
  EXPECT_EQ(counters->finished, 1);
  EXPECT_EQ(catalog->Get("beam-new")->map_version, 1u);

  // The new mesh reaches the client and the tool tracks the new beam.
  ASSERT_TRUE(WaitUntil([&] { return client->Mesh("beam-new").has_value(); }, 5.0));
  EXPECT_EQ(client->Mesh("beam-new")->triangles.size(), 6u * 6u * 2u * 3u);
  ASSERT_TRUE(WaitUntil(
      [&] {
        auto p = client->Latest("drill");
        return p && p->state == TrackingState::kOk && p->beam_id == "beam-new";
      },
      5.0));

  // Mapping the same beam again makes version 2.
  ASSERT_TRUE(client->StartMapping("drill", "beam-new").get().ok);
  ASSERT_TRUE(WaitUntil([&] { return counters->frames > 30; }, 5.0));
  r = client->FinishMapping("drill").get();
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_EQ(r.map_version, 2u);
  ASSERT_TRUE(WaitUntil(
      [&] {
        auto m = client->Mesh("beam-new");
        return m && m->map_version == 2u;
      },
      5.0));
  EXPECT_TRUE(r.mesh_error.empty()) << r.mesh_error;
  server.Stop();
}

// A map stored but not reconstructed: the finish-mapping reply says so
// (still OK: the version is stored and tracked), not only the store's report.
TEST(MappingRequestsTest, FailedReconstructionIsInTheReply) {
  constexpr int kDomain = 42;
  auto counters = std::make_shared<Counters>();
  counters->fail_mesh = true;
  auto catalog = testing::CatalogWith({{"beam-a", {1}}});
  service::PoseService server(testing::ServiceOptionsOn(kDomain), catalog,
                              std::make_shared<RecordingBackend>(counters), {});
  ASSERT_TRUE(server.AddTool(testing::OrbitTool("drill", 60.0)).ok());
  ASSERT_TRUE(server.Start().ok());
  ClientOptions co;
  co.domain_id = kDomain;
  std::string error;
  auto client = Client::Create(co, &error);
  ASSERT_TRUE(client) << error;
  ASSERT_TRUE(client->WaitForServer(10.0));
  ASSERT_TRUE(client->StartMapping("drill", "beam-bare").get().ok);
  ASSERT_TRUE(WaitUntil([&] { return counters->frames > 5; }, 5.0));
  const RequestResult r = client->FinishMapping("drill").get();
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_EQ(r.beam_id, "beam-bare");
  EXPECT_EQ(r.map_version, 1u);
  EXPECT_EQ(r.mesh_error, "the -z side has no tagged face");
  EXPECT_NE(r.message.find("without a mesh"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("the -z side has no tagged face"), std::string::npos) << r.message;
  ASSERT_TRUE(catalog->Get("beam-bare"));
  EXPECT_FALSE(catalog->Get("beam-bare")->mesh);
  server.Stop();
}

// A finished map that is worse than the beam's current version: stored as
// history; the catalogue, the published mesh and the tool stay on the
// current version, and the reply carries the decision and its numbers.
// With the replace flag the backend is asked to make it current.
TEST(MappingRequestsTest, AWorseMapIsKeptAndTheReplySaysWhy) {
  constexpr int kDomain = 43;
  auto counters = std::make_shared<Counters>();
  counters->keep_current = true;
  auto catalog = testing::CatalogWith({{"beam-a", {1}}});
  ASSERT_EQ(catalog->Get("beam-a")->map_version, 1u);
  service::PoseService server(testing::ServiceOptionsOn(kDomain), catalog,
                              std::make_shared<RecordingBackend>(counters), {});
  ASSERT_TRUE(server.AddTool(testing::OrbitTool("drill", 60.0)).ok());
  ASSERT_TRUE(server.Start().ok());
  ClientOptions co;
  co.domain_id = kDomain;
  std::string error;
  auto client = Client::Create(co, &error);
  ASSERT_TRUE(client) << error;
  ASSERT_TRUE(client->WaitForServer(10.0));
  ASSERT_TRUE(client->StartMapping("drill", "beam-a").get().ok);
  ASSERT_TRUE(WaitUntil([&] { return counters->frames > 5; }, 5.0));
  RequestResult r = client->FinishMapping("drill").get();
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_FALSE(counters->replace_asked);
  EXPECT_EQ(r.map_version, 2u);
  EXPECT_FALSE(r.made_current);
  EXPECT_EQ(r.current_version, 1u);
  EXPECT_EQ(r.current_reason, "v1 stays current: v2 is worse: 3 tags, fewer than 40");
  EXPECT_NE(r.message.find("60 of 90 frames mapped"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find(r.current_reason), std::string::npos) << r.message;
  EXPECT_EQ(r.quality.tags, 3u);
  EXPECT_DOUBLE_EQ(r.quality.residual_rms_px, 0.3);
  EXPECT_FALSE(r.quality.reconstructed);
  EXPECT_EQ(r.previous_quality.tags, 40u);
  EXPECT_DOUBLE_EQ(r.previous_quality.residual_rms_px, 0.2);
  EXPECT_TRUE(r.previous_quality.reconstructed);
  EXPECT_DOUBLE_EQ(r.coverage, 0.025);
  // The catalogue still has version 1 (its tags, for "auto"), and the tool
  // tracks it.
  ASSERT_TRUE(catalog->Get("beam-a"));
  EXPECT_EQ(catalog->Get("beam-a")->map_version, 1u);
  EXPECT_EQ(catalog->Get("beam-a")->marker_ids, std::set<int>({1}));
  ASSERT_TRUE(WaitUntil(
      [&] {
        auto p = client->Latest("drill");
        return p && p->state == TrackingState::kOk && p->beam_id == "beam-a" &&
               p->map_version == 1u;
      },
      5.0));

  // Asked to replace: the flag reaches the backend, the version is current.
  ASSERT_TRUE(client->StartMapping("drill", "beam-a").get().ok);
  ASSERT_TRUE(WaitUntil([&] { return counters->frames > 20; }, 5.0));
  r = client->FinishMapping("drill", -1, /*replace_current=*/true).get();
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_TRUE(counters->replace_asked);
  EXPECT_TRUE(r.made_current);
  EXPECT_EQ(catalog->Get("beam-a")->map_version, 2u);
  server.Stop();
}

}  // namespace
}  // namespace kerf
