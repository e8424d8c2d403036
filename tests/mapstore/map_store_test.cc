#include "mapstore/store/map_store.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "mapstore/map_file.h"
#include "mapstore/store/store_paths.h"
#include "mapstore/tslam/tslam_markers.h"
#include "server/core/atomic_file.h"
#include "tests/mapstore/store_test_util.h"
#include "tests/support/test_env.h"

namespace kerf {
namespace {

namespace fs = std::filesystem;
using testing::ExpectConsistent;
using testing::MakeStoreMap;

std::unique_ptr<MapStore> OpenStore(const fs::path& root, StoreOptions options = {}) {
  std::unique_ptr<MapStore> store;
  const Status status = MapStore::Open(root.string(), options, &store);
  EXPECT_TRUE(status.ok()) << status.message();
  return store;
}

int Add(MapStore* store, const std::string& beam, const BeamMap& map,
        CurrentPolicy policy = CurrentPolicy::kIfNotWorse) {
  AddVersionRequest request;
  request.map = map;
  request.tool = "test";
  request.current = policy;
  AddVersionResult result;
  const Status status = store->AddVersion(beam, request, &result);
  EXPECT_TRUE(status.ok()) << status.message();
  return result.version;
}

TriangleMesh UnitTetrahedron() {
  TriangleMesh mesh;
  mesh.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  mesh.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  return mesh;
}

// Ids of a TSLAM YAML read by scanning the text for "id:<digits>": ground
// truth that does not go through the code under test. (No std::regex: GCC 12
// warns inside it under the sanitizer build.)
std::set<int> IdsInYaml(const fs::path& path) {
  std::ifstream in(path);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::set<int> ids;
  for (size_t pos = text.find("id:"); pos != std::string::npos; pos = text.find("id:", pos + 3)) {
    size_t i = pos + 3;
    while (i < text.size() && text[i] == ' ') ++i;
    size_t j = i;
    while (j < text.size() && text[j] >= '0' && text[j] <= '9') ++j;
    if (j > i) ids.insert(std::stoi(text.substr(i, j - i)));
  }
  return ids;
}

TEST(MapStore, AddAndLoadRoundTrip) {
  auto store = OpenStore(testing::TempDir() / "store");
  AddVersionRequest request;
  request.map = MakeStoreMap(10, 6);
  request.mesh = UnitTetrahedron();
  request.report_json = R"({"faces": 4, "error_mm": 0.4})";
  request.tool = "kerf map";
  request.camera = "runcam-1280x720";
  request.note = "first scan";
  AddVersionResult result;
  ASSERT_TRUE(store->AddVersion("rafter-01", request, &result).ok());
  EXPECT_EQ(result.version, 1);
  EXPECT_TRUE(result.conflicts.empty());

  BeamMap map;
  ASSERT_TRUE(store->LoadMap("rafter-01", 0, &map).ok());
  EXPECT_EQ(map.beam_id, "rafter-01");
  ASSERT_EQ(map.markers.size(), 6u);
  EXPECT_EQ(map.markers[3].id, 13);
  EXPECT_TRUE(map.markers[3].corners[2].isApprox(request.map.markers[3].corners[2]));
  EXPECT_EQ(map.keyframes.size(), 1u);
  EXPECT_FALSE(map.software_version.empty());

  TriangleMesh mesh;
  ASSERT_TRUE(store->LoadMesh("rafter-01", 1, &mesh).ok());
  EXPECT_EQ(mesh.vertices.size(), 4u);
  EXPECT_EQ(mesh.triangles.size(), 4u);

  BeamInfo beam;
  std::vector<VersionInfo> history;
  ASSERT_TRUE(store->GetBeam("rafter-01", &beam, &history).ok());
  EXPECT_EQ(beam.current_version, 1);
  EXPECT_EQ(beam.num_markers, 6);
  EXPECT_TRUE(beam.has_mesh);
  ASSERT_EQ(history.size(), 1u);
  EXPECT_EQ(history[0].tool, "kerf map");
  EXPECT_EQ(history[0].camera, "runcam-1280x720");
  EXPECT_EQ(history[0].note, "first scan");
  EXPECT_EQ(history[0].parent_version, 0);
  EXPECT_TRUE(history[0].has_report);

  // Every file of the version folder is there, and the TSLAM export reads
  // back as the same corners.
  const fs::path dir = store->VersionDir("rafter-01", 1);
  for (const char* name :
       {kMapFileName, kMeshFileName, kReportFileName, kTslamFileName, kMetaFileName}) {
    EXPECT_TRUE(fs::exists(dir / name)) << name;
  }
  std::vector<TslamMarker> tslam;
  ASSERT_TRUE(ReadTslamMarkers((dir / kTslamFileName).string(), 0.02, &tslam).ok());
  ASSERT_EQ(tslam.size(), 6u);
  EXPECT_LT((tslam[0].corners[1] - request.map.markers[0].corners[1]).norm(), 1e-9);
  std::string report;
  ASSERT_TRUE(ReadFileToString((dir / kReportFileName).string(), &report).ok());
  EXPECT_EQ(nlohmann::json::parse(report)["faces"], 4);
  ExpectConsistent(store.get(), "after one add");

  // A second process (here: a second handle) sees the same store.
  auto again = OpenStore(testing::TempDir() / "store");
  std::vector<BeamInfo> beams;
  ASSERT_TRUE(again->ListBeams(&beams).ok());
  ASSERT_EQ(beams.size(), 1u);
  EXPECT_EQ(beams[0].beam_id, "rafter-01");
}

TEST(MapStore, HistoryParentsAndSetCurrent) {
  auto store = OpenStore(testing::TempDir() / "store");
  EXPECT_EQ(Add(store.get(), "b", MakeStoreMap(0, 3, 100)), 1);
  EXPECT_EQ(Add(store.get(), "b", MakeStoreMap(0, 4, 200)), 2);
  EXPECT_EQ(Add(store.get(), "b", MakeStoreMap(0, 5, 300), CurrentPolicy::kKeep), 3);
  BeamInfo beam;
  std::vector<VersionInfo> history;
  ASSERT_TRUE(store->GetBeam("b", &beam, &history).ok());
  EXPECT_EQ(beam.current_version, 2);
  EXPECT_EQ(beam.num_versions, 3);
  EXPECT_EQ(beam.num_markers, 4);
  ASSERT_EQ(history.size(), 3u);
  EXPECT_EQ(history[1].parent_version, 1);
  EXPECT_EQ(history[2].parent_version, 2);

  BeamMap map;
  ASSERT_TRUE(store->LoadMap("b", 3, &map).ok());
  EXPECT_EQ(map.created_unix, 300);
  ASSERT_TRUE(store->SetCurrent("b", 1).ok());
  ASSERT_TRUE(store->LoadMap("b", 0, &map).ok());
  EXPECT_EQ(map.created_unix, 100);
  EXPECT_EQ(map.markers.size(), 3u);

  Status status = store->SetCurrent("b", 7);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("no version 7"), std::string::npos);
  status = store->SetCurrent("nope", 1);
  EXPECT_NE(status.message().find("'nope'"), std::string::npos);
  status = store->LoadMap("nope", 0, &map);
  EXPECT_FALSE(status.ok());
  ExpectConsistent(store.get(), "after history");
}

TEST(MapStore, RejectsBadBeamIdsAndInputs) {
  auto store = OpenStore(testing::TempDir() / "store");
  AddVersionRequest request;
  request.map = MakeStoreMap(0, 2);
  AddVersionResult result;
  const std::vector<std::string> bad_ids = {
      "", "../x", "a/b", ".hidden", "-x", "sp ace", std::string(65, 'a')};
  for (const std::string& bad : bad_ids) {
    EXPECT_FALSE(store->AddVersion(bad, request, &result).ok()) << bad;
  }
  request.report_json = "{not json";
  Status status = store->AddVersion("ok", request, &result);
  EXPECT_NE(status.message().find("report"), std::string::npos) << status.message();
  request.report_json.clear();
  request.mesh_path = (testing::TempDir() / "missing.ply").string();
  status = store->AddVersion("ok", request, &result);
  EXPECT_NE(status.message().find("missing.ply"), std::string::npos) << status.message();
  request.mesh_path.clear();
  request.map.markers[1].id = request.map.markers[0].id;
  status = store->AddVersion("ok", request, &result);
  EXPECT_NE(status.message().find("duplicate"), std::string::npos) << status.message();
  std::vector<BeamInfo> beams;
  ASSERT_TRUE(store->ListBeams(&beams).ok());
  EXPECT_TRUE(beams.empty());
  ExpectConsistent(store.get(), "after rejected adds");
}

// The real TSLAM scans as beams: ownership and conflicts against ids read
// straight from the YAML text.
TEST(MapStore, TslamScansOwnershipAndConflicts) {
  auto store = OpenStore(testing::TempDir() / "store");
  const fs::path real = testing::SharedDataDir() / "tslam-scans" / "real";
  std::map<std::string, std::set<int>> truth;
  for (const auto& entry : fs::directory_iterator(real)) {
    if (entry.path().extension() != ".yml") continue;
    const std::string beam = entry.path().stem().string();
    AddVersionResult result;
    const Status status =
        store->ImportTslamYaml(entry.path().string(), beam, 0.020, "stag-hd11", &result);
    ASSERT_TRUE(status.ok()) << status.message();
    truth[beam] = IdsInYaml(entry.path());
  }
  ASSERT_EQ(truth.size(), 4u);

  // Imported maps keep every marker; corners are in metres (20 mm tags).
  for (const auto& [beam, ids] : truth) {
    BeamMap map;
    ASSERT_TRUE(store->LoadMap(beam, 0, &map).ok());
    std::set<int> got;
    for (const MapMarker& m : map.markers) {
      got.insert(m.id);
      EXPECT_NEAR((m.corners[1] - m.corners[0]).norm(), 0.020, 0.004) << beam << " id " << m.id;
    }
    EXPECT_EQ(got, ids) << beam;
  }

  // Conflicts: ids in the current versions of two beams.
  std::map<int, std::set<std::string>> expected;
  for (const auto& [a, ids_a] : truth) {
    for (const auto& [b, ids_b] : truth) {
      if (a >= b) continue;
      for (int id : ids_a) {
        if (ids_b.count(id)) expected[id].insert({a, b});
      }
    }
  }
  std::vector<TagConflict> conflicts;
  ASSERT_TRUE(store->Conflicts(&conflicts).ok());
  std::map<int, std::set<std::string>> got;
  for (const TagConflict& c : conflicts) {
    EXPECT_EQ(c.family, "stag-hd11");
    got[c.tag_id].insert(c.beams.begin(), c.beams.end());
  }
  EXPECT_EQ(got, expected);
  EXPECT_FALSE(expected.empty());  // the real scans do share a few ids

  // Owners and identification: 10 ids of one beam that no other beam has.
  for (const auto& [beam, ids] : truth) {
    std::vector<int> query;
    for (int id : ids) {
      if (!expected.count(id) && query.size() < 10) query.push_back(id);
    }
    std::vector<TagOwner> owners;
    ASSERT_TRUE(store->Owners("", query, &owners).ok());
    ASSERT_EQ(owners.size(), query.size()) << beam;
    for (const TagOwner& o : owners) EXPECT_EQ(o.beam_id, beam);
    query.push_back(999999);  // unknown ids are ignored
    std::vector<BeamCandidate> candidates;
    ASSERT_TRUE(store->IdentifyBeam("stag-hd11", query, &candidates).ok());
    ASSERT_EQ(candidates.size(), 1u);
    EXPECT_EQ(candidates[0].beam_id, beam);
    EXPECT_EQ(candidates[0].matched_ids, 10);
    // Another family owns nothing.
    ASSERT_TRUE(store->Owners("apriltag-36h11", query, &owners).ok());
    EXPECT_TRUE(owners.empty());
  }
  // A shared id has two owners.
  const int shared = expected.begin()->first;
  std::vector<TagOwner> owners;
  ASSERT_TRUE(store->Owners("stag-hd11", {shared}, &owners).ok());
  EXPECT_EQ(owners.size(), expected.begin()->second.size());
  ExpectConsistent(store.get(), "after TSLAM import");
}

TEST(MapStore, ConflictPolicyWarnsOrRefuses) {
  auto store = OpenStore(testing::TempDir() / "store");
  Add(store.get(), "a", MakeStoreMap(100, 10));
  AddVersionRequest request;
  request.map = MakeStoreMap(105, 10);  // 105..109 also on "a"
  request.conflicts = ConflictPolicy::kRefuse;
  AddVersionResult result;
  Status status = store->AddVersion("b", request, &result);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("owned by other beams"), std::string::npos) << status.message();
  EXPECT_EQ(result.conflicts.size(), 5u);
  std::vector<BeamInfo> beams;
  ASSERT_TRUE(store->ListBeams(&beams).ok());
  EXPECT_EQ(beams.size(), 1u);

  request.conflicts = ConflictPolicy::kWarn;
  ASSERT_TRUE(store->AddVersion("b", request, &result).ok());
  ASSERT_EQ(result.conflicts.size(), 5u);
  EXPECT_EQ(result.conflicts[0].tag_id, 105);
  EXPECT_EQ(result.conflicts[0].beams, (std::vector<std::string>{"a", "b"}));
  // A new version of the same beam never conflicts with itself.
  request.map = MakeStoreMap(100, 3);
  request.current = CurrentPolicy::kReplace;  // fewer tags: current only on request
  ASSERT_TRUE(store->AddVersion("a", request, &result).ok());
  EXPECT_TRUE(result.conflicts.empty());
  // "a" now owns only 100..102: no conflict remains.
  std::vector<TagConflict> conflicts;
  ASSERT_TRUE(store->Conflicts(&conflicts).ok());
  EXPECT_TRUE(conflicts.empty());
}

TEST(MapStore, ExportImportArchive) {
  const fs::path tmp = testing::TempDir();
  auto store = OpenStore(tmp / "store");
  AddVersionRequest request;
  request.map = MakeStoreMap(1, 4, 111);
  request.mesh = UnitTetrahedron();
  AddVersionResult result;
  ASSERT_TRUE(store->AddVersion("post", request, &result).ok());
  Add(store.get(), "post", MakeStoreMap(1, 6, 222));
  ASSERT_TRUE(store->SetCurrent("post", 1).ok());
  const fs::path archive = tmp / "post.kbeam";
  ASSERT_TRUE(store->ExportBeam("post", archive.string()).ok());

  // Into another store: same history, same current, same maps.
  auto other = OpenStore(tmp / "other");
  std::string beam;
  int versions = 0;
  Status status = other->ImportArchive(archive.string(), "", &beam, &versions);
  ASSERT_TRUE(status.ok()) << status.message();
  EXPECT_EQ(beam, "post");
  EXPECT_EQ(versions, 2);
  BeamInfo info;
  std::vector<VersionInfo> history;
  ASSERT_TRUE(other->GetBeam("post", &info, &history).ok());
  EXPECT_EQ(info.current_version, 1);
  ASSERT_EQ(history.size(), 2u);
  BeamMap map;
  ASSERT_TRUE(other->LoadMap("post", 2, &map).ok());
  EXPECT_EQ(map.created_unix, 222);
  TriangleMesh mesh;
  ASSERT_TRUE(other->LoadMesh("post", 1, &mesh).ok());
  EXPECT_EQ(mesh.triangles.size(), 4u);
  // The next add continues the numbering.
  EXPECT_EQ(Add(other.get(), "post", MakeStoreMap(1, 2)), 3);

  // Importing over an existing beam is refused; under another name it works.
  status = other->ImportArchive(archive.string(), "", &beam, &versions);
  EXPECT_NE(status.message().find("already exists"), std::string::npos) << status.message();
  ASSERT_TRUE(other->ImportArchive(archive.string(), "post-copy", &beam, &versions).ok());
  ASSERT_TRUE(other->LoadMap("post-copy", 0, &map).ok());
  EXPECT_EQ(map.beam_id, "post-copy");
  ExpectConsistent(other.get(), "after imports");

  // A damaged archive is rejected, naming the file, and nothing is added.
  std::string bytes;
  ASSERT_TRUE(ReadFileToString(archive.string(), &bytes).ok());
  bytes[bytes.size() / 2] ^= 0x10;
  const fs::path bad = tmp / "bad.kbeam";
  ASSERT_TRUE(WriteFileAtomically(bad.string(), bytes).ok());
  status = other->ImportArchive(bad.string(), "post-bad", &beam, &versions);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("bad.kbeam"), std::string::npos);
  ASSERT_TRUE(WriteFileAtomically(bad.string(), bytes.substr(0, bytes.size() - 9)).ok());
  EXPECT_FALSE(other->ImportArchive(bad.string(), "post-bad", &beam, &versions).ok());
  EXPECT_FALSE(other->LoadMap("post-bad", 0, &map).ok());
  ExpectConsistent(other.get(), "after rejected imports");
}

TEST(MapStore, RemoveMovesToTrashAndGcEmptiesIt) {
  auto store = OpenStore(testing::TempDir() / "store");
  Add(store.get(), "gone", MakeStoreMap(50, 3));
  std::string trash;
  ASSERT_TRUE(store->RemoveBeam("gone", &trash).ok());
  EXPECT_TRUE(fs::exists(fs::path(trash) / VersionDirName(1) / kMapFileName));
  std::vector<TagOwner> owners;
  ASSERT_TRUE(store->Owners("", {50}, &owners).ok());
  EXPECT_TRUE(owners.empty());
  EXPECT_FALSE(store->RemoveBeam("gone", &trash).ok());
  ExpectConsistent(store.get(), "after rm");
  // The id is free again: a new beam "gone" starts at version 1.
  EXPECT_EQ(Add(store.get(), "gone", MakeStoreMap(50, 3)), 1);
  GcReport gc;
  ASSERT_TRUE(store->Gc(0, &gc).ok());
  EXPECT_EQ(gc.trash_emptied, 1);
  EXPECT_FALSE(fs::exists(trash));
}

TEST(MapStore, GcKeepsNewestVersionsAndTheCurrentOne) {
  StoreOptions options;
  options.keep_versions = 3;
  auto store = OpenStore(testing::TempDir() / "store", options);
  for (int v = 1; v <= 6; ++v) Add(store.get(), "b", MakeStoreMap(0, v, v));
  ASSERT_TRUE(store->SetCurrent("b", 2).ok());
  GcReport gc;
  ASSERT_TRUE(store->Gc(0, &gc).ok());
  EXPECT_EQ(gc.removed, (std::vector<std::string>{"b v1", "b v3"}));
  std::vector<VersionInfo> history;
  BeamInfo info;
  ASSERT_TRUE(store->GetBeam("b", &info, &history).ok());
  std::vector<int> left;
  for (const VersionInfo& v : history) left.push_back(v.version);
  EXPECT_EQ(left, (std::vector<int>{2, 4, 5, 6}));
  EXPECT_FALSE(fs::exists(store->VersionDir("b", 1)));
  EXPECT_EQ(Add(store.get(), "b", MakeStoreMap(0, 2)), 7);  // numbers are never reused
  ExpectConsistent(store.get(), "after gc");
}

TEST(MapStore, CheckFindsAndRepairsDamage) {
  auto store = OpenStore(testing::TempDir() / "store");
  for (int v = 1; v <= 3; ++v) Add(store.get(), "b", MakeStoreMap(0, v + 1, v));
  Add(store.get(), "c", MakeStoreMap(100, 2));
  ExpectConsistent(store.get(), "before damage");

  // The current version's map flips a bit; the catalogue points to a missing
  // folder for version 1; an orphan folder and a stale staging folder appear.
  const fs::path map3 = fs::path(store->VersionDir("b", 3)) / kMapFileName;
  std::string bytes;
  ASSERT_TRUE(ReadFileToString(map3.string(), &bytes).ok());
  bytes[40] ^= 0x01;
  { std::ofstream(map3, std::ios::binary | std::ios::trunc) << bytes; }
  fs::remove_all(store->VersionDir("b", 1));
  fs::create_directories(store->VersionDir("c", 9));
  fs::create_directories(fs::path(store->root()) / "staging" / "c+1+2+3");

  BeamMap map;
  Status status = store->LoadMap("b", 0, &map);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("checksum"), std::string::npos) << status.message();

  CheckReport report;
  ASSERT_TRUE(store->Check(false, &report).ok());
  EXPECT_EQ(report.problems.size(), 2u);
  std::string all;
  for (const std::string& p : report.problems) all += p + "\n";
  EXPECT_NE(all.find("version 3"), std::string::npos) << all;
  EXPECT_NE(all.find("version 1"), std::string::npos) << all;
  // What a killed writer leaves is never read: leftovers, not problems.
  EXPECT_EQ(report.leftovers.size(), 2u);
  std::string left;
  for (const std::string& p : report.leftovers) left += p + "\n";
  EXPECT_NE(left.find("uncommitted version folder"), std::string::npos) << left;
  EXPECT_NE(left.find("staging"), std::string::npos) << left;
  EXPECT_TRUE(report.repairs.empty());

  ASSERT_TRUE(store->Check(true, &report).ok());
  EXPECT_FALSE(report.repairs.empty());
  ExpectConsistent(store.get(), "after repair");
  BeamInfo info;
  std::vector<VersionInfo> history;
  ASSERT_TRUE(store->GetBeam("b", &info, &history).ok());
  EXPECT_EQ(info.current_version, 2);  // the newest intact version
  ASSERT_EQ(history.size(), 1u);
  ASSERT_TRUE(store->LoadMap("b", 0, &map).ok());
  EXPECT_EQ(map.markers.size(), 3u);
}

TEST(MapStore, RebuildCatalogueAfterLosingIt) {
  const fs::path root = testing::TempDir() / "store";
  {
    auto store = OpenStore(root);
    for (int v = 1; v <= 3; ++v) Add(store.get(), "b", MakeStoreMap(0, v + 1, v));
    Add(store.get(), "c", MakeStoreMap(100, 2));
    GcReport gc;
    ASSERT_TRUE(store->Gc(2, &gc).ok());  // b keeps v2, v3
  }
  for (const char* f : {"catalog.sqlite", "catalog.sqlite-wal", "catalog.sqlite-shm"}) {
    fs::remove(root / f);
  }
  // Damage one folder so that it must not come back.
  fs::remove(root / "beams" / "c" / VersionDirName(1) / kMapFileName);
  auto store = OpenStore(root);
  std::vector<BeamInfo> beams;
  ASSERT_TRUE(store->ListBeams(&beams).ok());
  EXPECT_TRUE(beams.empty());
  CheckReport report;
  ASSERT_TRUE(store->RebuildCatalogue(&report).ok());
  ASSERT_EQ(report.repairs.size(), 1u);
  EXPECT_NE(report.repairs[0].find("'b': 2 versions"), std::string::npos) << report.repairs[0];
  ASSERT_EQ(report.problems.size(), 1u);
  EXPECT_NE(report.problems[0].find("map.kmap"), std::string::npos) << report.problems[0];
  BeamInfo info;
  std::vector<VersionInfo> history;
  ASSERT_TRUE(store->GetBeam("b", &info, &history).ok());
  EXPECT_EQ(info.current_version, 3);
  ASSERT_EQ(history.size(), 2u);
  EXPECT_EQ(history[0].tool, "test");
  std::vector<BeamCandidate> candidates;
  ASSERT_TRUE(store->IdentifyBeam("", {0, 1, 2}, &candidates).ok());
  ASSERT_EQ(candidates.size(), 1u);
  EXPECT_EQ(candidates[0].beam_id, "b");
  EXPECT_EQ(Add(store.get(), "b", MakeStoreMap(0, 2)), 4);
  // The damaged beam is left for check --repair (moved to trash).
  ASSERT_TRUE(store->Check(true, &report).ok());
  ExpectConsistent(store.get(), "after rebuild and repair");
}

}  // namespace
}  // namespace kerf
