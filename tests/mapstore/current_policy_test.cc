// Which version is current (mapstore/store/version_quality.h): a worse map
// never silently replaces a better one (#13, "Seen" 1: a 96-of-206-tag live
// map without a mesh was stored as version 2 and made current, replacing the
// complete version 1). The reply names the decision and the numbers.
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "mapstore/store/map_store.h"
#include "mapstore/store/store_paths.h"
#include "server/core/atomic_file.h"
#include "tests/mapstore/store_test_util.h"
#include "tests/support/test_env.h"

namespace kerf {
namespace {

namespace fs = std::filesystem;
using testing::ExpectConsistent;
using testing::MakeStoreMap;

TriangleMesh Tetrahedron() {
  TriangleMesh mesh;
  mesh.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  mesh.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  return mesh;
}

struct Added {
  AddVersionResult result;
  Status status;
};

Added Add(MapStore* store, const BeamMap& map, bool mesh, double residual_px,
          CurrentPolicy policy = CurrentPolicy::kIfNotWorse) {
  AddVersionRequest request;
  request.map = map;
  if (mesh) request.mesh = Tetrahedron();
  request.residual_rms_px = residual_px;
  request.current = policy;
  Added a;
  a.status = store->AddVersion("beam", request, &a.result);
  return a;
}

int Current(MapStore* store) { return store->ResolveVersion("beam", 0); }

class CurrentPolicyTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(
        MapStore::Open((testing::TempDir() / "store").string(), StoreOptions(), &store_).ok());
    // Version 1: the complete map, 40 tags, with a mesh.
    const Added first = Add(store_.get(), MakeStoreMap(0, 40, 100), true, 0.20);
    ASSERT_TRUE(first.status.ok()) << first.status.message();
    EXPECT_TRUE(first.result.made_current);
    EXPECT_EQ(first.result.previous_current, 0);
    EXPECT_NE(first.result.current_reason.find("first version"), std::string::npos)
        << first.result.current_reason;
  }
  std::unique_ptr<MapStore> store_;
};

// The demo under load: a thinned live map (fewer tags, no mesh) is stored as
// history; version 1 stays current, and the result says why with the numbers.
TEST_F(CurrentPolicyTest, AThinnedMapWithoutMeshDoesNotBecomeCurrent) {
  const Added thin = Add(store_.get(), MakeStoreMap(0, 19, 200), false, 0.25);
  ASSERT_TRUE(thin.status.ok()) << thin.status.message();
  EXPECT_EQ(thin.result.version, 2);
  EXPECT_FALSE(thin.result.made_current);
  EXPECT_EQ(thin.result.current_version, 1);
  EXPECT_EQ(thin.result.previous_current, 1);
  EXPECT_NEAR(thin.result.coverage, 19.0 / 40.0, 1e-12);
  EXPECT_EQ(thin.result.quality.tags, 19);
  EXPECT_EQ(thin.result.previous_quality.tags, 40);
  EXPECT_TRUE(thin.result.previous_quality.reconstructed);
  EXPECT_DOUBLE_EQ(thin.result.previous_quality.residual_rms_px, 0.20);  // from v1's meta.json
  const std::string& why = thin.result.current_reason;
  EXPECT_NE(why.find("v1 stays current"), std::string::npos) << why;
  EXPECT_NE(why.find("19 tags"), std::string::npos) << why;
  EXPECT_NE(why.find("47.5 %"), std::string::npos) << why;
  EXPECT_NE(why.find("mesh"), std::string::npos) << why;

  EXPECT_EQ(Current(store_.get()), 1);
  BeamMap map;
  ASSERT_TRUE(store_->LoadMap("beam", 0, &map).ok());
  EXPECT_EQ(map.markers.size(), 40u);
  EXPECT_EQ(map.created_unix, 100);
  // Tag ownership (auto relocalisation) still comes from version 1.
  std::vector<BeamCandidate> candidates;
  ASSERT_TRUE(store_->IdentifyBeam("stag-hd11", {30, 31, 32}, &candidates).ok());
  ASSERT_EQ(candidates.size(), 1u);
  EXPECT_EQ(candidates[0].version, 1);
  // Version 2 is kept as history and loads.
  ASSERT_TRUE(store_->LoadMap("beam", 2, &map).ok());
  EXPECT_EQ(map.markers.size(), 19u);
  ExpectConsistent(store_.get(), "after a worse add");
}

TEST_F(CurrentPolicyTest, EachMeasureOnItsOwnKeepsTheCurrentVersion) {
  struct Case {
    const char* what;
    BeamMap map;
    bool mesh;
    double residual;
    const char* says;
  };
  const Case cases[] = {
      {"fewer tags", MakeStoreMap(0, 38, 201), true, 0.2, "38 tags, fewer than 40"},
      // As many tags, but half of them elsewhere: another stretch of the beam.
      {"coverage", MakeStoreMap(20, 40, 202), true, 0.2, "covers 50.0 %"},
      {"no mesh", MakeStoreMap(0, 40, 203), false, 0.2, "could not be reconstructed"},
      {"residuals", MakeStoreMap(0, 40, 204), true, 0.45, "residual RMS 0.450 px exceeds 0.300"},
  };
  for (const Case& c : cases) {
    const Added a = Add(store_.get(), c.map, c.mesh, c.residual);
    ASSERT_TRUE(a.status.ok()) << c.what << ": " << a.status.message();
    EXPECT_FALSE(a.result.made_current) << c.what << ": " << a.result.current_reason;
    EXPECT_NE(a.result.current_reason.find(c.says), std::string::npos)
        << c.what << ": " << a.result.current_reason;
    EXPECT_EQ(Current(store_.get()), 1) << c.what;
  }
}

TEST_F(CurrentPolicyTest, AsGoodOrBetterBecomesCurrent) {
  // Within the tolerances (98 % of the tags, 1.5x / +0.1 px residual).
  Added a = Add(store_.get(), MakeStoreMap(0, 40, 300), true, 0.28);
  ASSERT_TRUE(a.status.ok()) << a.status.message();
  EXPECT_TRUE(a.result.made_current) << a.result.current_reason;
  EXPECT_NE(a.result.current_reason.find("v2 is current"), std::string::npos)
      << a.result.current_reason;
  EXPECT_EQ(Current(store_.get()), 2);
  // More tags (the beam grew a stripe), residual unknown (not compared).
  a = Add(store_.get(), MakeStoreMap(0, 45, 301), true, -1.0);
  EXPECT_TRUE(a.result.made_current) << a.result.current_reason;
  EXPECT_NE(a.result.current_reason.find("residuals not compared"), std::string::npos)
      << a.result.current_reason;
  EXPECT_EQ(Current(store_.get()), 3);
  EXPECT_EQ(a.result.previous_current, 2);
}

TEST_F(CurrentPolicyTest, TheRequestCanReplaceOrKeep) {
  Added a = Add(store_.get(), MakeStoreMap(0, 10, 400), false, 0.2, CurrentPolicy::kReplace);
  ASSERT_TRUE(a.status.ok()) << a.status.message();
  EXPECT_TRUE(a.result.made_current);
  EXPECT_NE(a.result.current_reason.find("as requested (replace) although it is worse"),
            std::string::npos)
      << a.result.current_reason;
  EXPECT_EQ(Current(store_.get()), 2);
  a = Add(store_.get(), MakeStoreMap(0, 40, 401), true, 0.2, CurrentPolicy::kKeep);
  EXPECT_FALSE(a.result.made_current);
  EXPECT_NE(a.result.current_reason.find("v2 stays current as requested"), std::string::npos)
      << a.result.current_reason;
  EXPECT_EQ(Current(store_.get()), 2);
}

TEST_F(CurrentPolicyTest, TheResidualIsRecordedInMetaJson) {
  std::string json;
  const fs::path meta = fs::path(store_->VersionDir("beam", 1)) / kMetaFileName;
  ASSERT_TRUE(ReadFileToString(meta.string(), &json).ok());
  EXPECT_DOUBLE_EQ(nlohmann::json::parse(json).at("residual_rms_px").get<double>(), 0.20);
}

TEST(CurrentPolicyOptions, CheckRefusesNonsense) {
  CurrentPolicyOptions o;
  EXPECT_TRUE(o.Check().ok());
  o.min_coverage = 1.5;
  EXPECT_FALSE(o.Check().ok());
  o = CurrentPolicyOptions();
  o.max_residual_factor = 0.5;
  EXPECT_FALSE(o.Check().ok());
  StoreOptions store;
  store.current_policy.min_tag_fraction = -1;
  EXPECT_NE(store.Check().message().find("min_tag_fraction"), std::string::npos);
}

}  // namespace
}  // namespace kerf
