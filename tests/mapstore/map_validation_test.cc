// Maps and meshes that are well-formed but wrong are refused at every door
// (issue #13): reading a .kmap, adding a version to the store (`kerf maps
// add`, kerfd's mapping finish), importing TSLAM maps. The crafted files are
// the fuzz corpus's regression inputs (tests/fuzz/corpus, made by
// fuzz_make_corpus): each one is CRC-valid and was accepted before.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "mapstore/map_file.h"
#include "mapstore/store/map_store.h"
#include "mapstore/tslam/tslam_markers.h"
#include "server/core/mesh_check.h"
#include "tests/support/test_env.h"

namespace kerf {
namespace {

namespace fs = std::filesystem;

fs::path Corpus(const std::string& target, const std::string& name) {
  return testing::SourceDir() / "tests/fuzz/corpus" / target / name;
}

TEST(MapValidation, CraftedMapsAreRefusedNamingTheField) {
  struct Case {
    const char* file;
    const char* expected;
  };
  const Case cases[] = {
      {"regression-family-empty.kmap", "family: empty"},
      {"regression-family-unknown.kmap", "family: 'qr-code' is not a marker family"},
      {"regression-zero-markers.kmap", "markers: the map has no markers"},
      {"regression-observation-of-missing-marker.kmap",
       "keyframes[0].observations[1]: marker 999 is not one of the map's markers"},
      {"regression-corners-1e308.kmap", "markers[0] (id 10): corner"},
      {"regression-negative-marker-id.kmap", "markers[2] (id -7): negative marker id"},
      {"regression-pose-disagrees-with-corners-4cm.kmap",
       "markers[1] (id 11): its corners are 40.000000 mm from where its pose"},
      {"regression-camera-fx-zero.kmap", "camera: focal length fx must be positive"},
      {"regression-tag-size-inf.kmap", "tag_size"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.file);
    BeamMap map;
    const Status s = ReadMapFile(Corpus("kmap", c.file).string(), &map);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message().find(c.expected), std::string::npos) << s.message();
    EXPECT_NE(s.message().find(c.file), std::string::npos) << s.message();  // names the file
  }
  BeamMap seed;
  const Status s = ReadMapFile(Corpus("kmap", "seed-small.kmap").string(), &seed);
  EXPECT_TRUE(s.ok()) << s.message();
}

TEST(MapValidation, TheWriterRefusesTheSameMaps) {
  BeamMap map;
  ASSERT_TRUE(ReadMapFile(Corpus("kmap", "seed-small.kmap").string(), &map).ok());
  std::string bytes;
  BeamMap empty = map;
  empty.markers.clear();
  for (Keyframe& kf : empty.keyframes) kf.observations.clear();
  EXPECT_NE(EncodeMap(empty, &bytes).message().find("no markers"), std::string::npos);
  BeamMap far = map;
  far.markers[0].T_beam_marker.translation().x() = 1e308;
  far.markers[0].corners = MarkerCorners(far.markers[0].T_beam_marker, far.tag_size);
  EXPECT_NE(EncodeMap(far, &bytes).message().find("more than 1000 m"), std::string::npos);
  BeamMap sheared = map;
  sheared.markers[1].T_beam_marker.linear()(0, 1) = 0.3;  // not a rotation
  EXPECT_NE(EncodeMap(sheared, &bytes).message().find("not a rotation"), std::string::npos);
  // Within the tolerance (0.3 mm off, TSLAM-style fitted corners): accepted.
  BeamMap fitted = map;
  fitted.markers[1].corners[2].z() += 0.0003;
  EXPECT_TRUE(EncodeMap(fitted, &bytes).ok());
}

// Every map Kerf's own importer makes from TSLAM's real and synthetic scans
// passes the pose/corner cross-check (fitted corners, TSLAM's own BA).
TEST(MapValidation, EveryTslamScanPassesTheCrossCheck) {
  int files = 0;
  double worst_mm = 0.0;
  for (const char* sub : {"real", "synthetic"}) {
    for (const auto& e : fs::directory_iterator(testing::SharedDataDir() / "tslam-scans" / sub)) {
      if (e.path().extension() != ".yml") continue;
      ++files;
      std::vector<TslamMarker> markers;
      ASSERT_TRUE(ReadTslamMarkers(e.path().string(), 0.02, &markers).ok());
      BeamMap map;
      map.family = "stag-hd11";
      map.tag_size = 0.02;
      map.markers = ToMapMarkers(markers, 0.02);
      for (const MapMarker& m : map.markers) {
        const auto corners = MarkerCorners(m.T_beam_marker, map.tag_size);
        for (int c = 0; c < 4; ++c) {
          worst_mm = std::max(worst_mm, 1000.0 * (corners[c] - m.corners[c]).norm());
        }
      }
      const Status s = ValidateBeamMap(map);
      EXPECT_TRUE(s.ok()) << e.path() << ": " << s.message();
    }
  }
  EXPECT_EQ(files, 8);
  EXPECT_LT(worst_mm, 1000.0 * CornerPoseTolerance(0.02));
  std::printf("worst TSLAM corner vs fitted pose: %.3f mm (tolerance %.1f mm)\n", worst_mm,
              1000.0 * CornerPoseTolerance(0.02));
}

TEST(MapValidation, CraftedTslamMapsAreRefused) {
  std::vector<TslamMarker> markers;
  Status s =
      ReadTslamMarkers(Corpus("tslam", "regression-negative-id.yml").string(), 0.02, &markers);
  EXPECT_NE(s.message().find("negative marker id"), std::string::npos) << s.message();
  s = ReadTslamMarkers(Corpus("tslam", "regression-corner-1e300.yml").string(), 0.02, &markers);
  EXPECT_NE(s.message().find("more than 1000 m"), std::string::npos) << s.message();
  EXPECT_TRUE(
      ReadTslamMarkers(Corpus("tslam", "seed-3-markers.yml").string(), 0.02, &markers).ok());
}

// The store's door (`kerf maps add`, kerfd's mapping finish, archive import):
// a zero-marker map or a zero-vertex mesh never becomes a version, let alone
// the current one.
TEST(MapValidation, TheStoreRefusesEmptyMapsAndMeshes) {
  std::unique_ptr<MapStore> store;
  ASSERT_TRUE(MapStore::Open((testing::TempDir() / "store").string(), StoreOptions{}, &store).ok());
  BeamMap good;
  ASSERT_TRUE(ReadMapFile(Corpus("kmap", "seed-small.kmap").string(), &good).ok());
  AddVersionRequest add;
  add.map = good;
  AddVersionResult result;
  ASSERT_TRUE(store->AddVersion("beam-a", add, &result).ok());

  AddVersionRequest empty_map = add;
  empty_map.map.markers.clear();
  for (Keyframe& kf : empty_map.map.keyframes) kf.observations.clear();
  Status s = store->AddVersion("beam-a", empty_map, &result);
  EXPECT_NE(s.message().find("markers: the map has no markers"), std::string::npos) << s.message();

  AddVersionRequest empty_mesh = add;
  empty_mesh.mesh_path = Corpus("ply", "regression-zero-vertices.ply").string();
  s = store->AddVersion("beam-a", empty_mesh, &result);
  EXPECT_NE(s.message().find("mesh of 0 vertices and 0 triangles is no beam"), std::string::npos)
      << s.message();
  EXPECT_NE(s.message().find("regression-zero-vertices.ply"), std::string::npos) << s.message();
  AddVersionRequest in_memory = add;
  in_memory.mesh = TriangleMesh{};
  EXPECT_FALSE(store->AddVersion("beam-a", in_memory, &result).ok());

  BeamInfo info;
  std::vector<VersionInfo> history;
  ASSERT_TRUE(store->GetBeam("beam-a", &info, &history).ok());
  EXPECT_EQ(info.current_version, 1);
  EXPECT_EQ(history.size(), 1u);  // the refused versions were never stored
  EXPECT_FALSE(info.has_mesh);
}

TEST(MapValidation, BeamMeshCheck) {
  TriangleMesh tetra;
  tetra.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  tetra.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  EXPECT_TRUE(ValidateBeamMesh(tetra).ok());
  TriangleMesh bad = tetra;
  bad.triangles[2] = {0, 0, 2};
  EXPECT_NE(ValidateBeamMesh(bad).message().find("triangle 2 repeats a vertex"), std::string::npos);
  bad = tetra;
  bad.vertices[1].x() = 1e300;
  EXPECT_NE(ValidateBeamMesh(bad).message().find("vertex 1"), std::string::npos);
}

}  // namespace
}  // namespace kerf
