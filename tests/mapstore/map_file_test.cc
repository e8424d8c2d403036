#include "mapstore/map_file.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>

#include "mapstore/crc32.h"
#include "server/core/atomic_file.h"
#include "tests/support/test_env.h"

namespace kerf {
namespace {

Rigid3d Pose(double rx, double ry, double rz, double tx, double ty, double tz) {
  Rigid3d T = Rigid3d::Identity();
  T.linear() = (Eigen::AngleAxisd(rz, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(ry, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(rx, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  T.translation() = Eigen::Vector3d(tx, ty, tz);
  return T;
}

// A map with every field set, values chosen so a swapped or dropped field shows.
BeamMap MakeMap() {
  BeamMap map;
  map.beam_id = "beam-42";
  map.family = "apriltag-36h11";
  map.tag_size = 0.02;
  for (int i = 0; i < 5; ++i) {
    MapMarker m;
    m.id = 100 + 7 * i;
    m.T_beam_marker = Pose(0.1 * i, -0.2, 0.3 + i, 0.05 * i, 0.01, -0.02 * i);
    m.corners = MarkerCorners(m.T_beam_marker, map.tag_size);
    map.markers.push_back(m);
  }
  for (int k = 0; k < 3; ++k) {
    Keyframe kf;
    kf.frame_index = 10 * k + 3;
    kf.timestamp = 1.7e9 + 0.033 * k;
    kf.T_beam_camera = Pose(-0.5, 0.4 * k, 0.1, 0.3, -0.2 * k, 0.7);
    for (int j = 0; j < 2; ++j) {
      MarkerObservation o;
      o.marker_id = map.markers[k + j].id;
      for (int c = 0; c < 4; ++c)
        o.corners[c] = Eigen::Vector2d(100.25 + 10 * c + j, 200.5 - c * k);
      kf.observations.push_back(o);
    }
    map.keyframes.push_back(kf);
  }
  for (int i = 0; i < 2; ++i) {
    Keypoint kp;
    kp.position_beam = Eigen::Vector3d(0.1, 0.2 + i, 0.3);
    for (int b = 0; b < 32; ++b) kp.descriptor.push_back(static_cast<uint8_t>(b * 7 + 1 + i));
    map.keypoints.push_back(kp);
  }
  // Keypoint 1 seen by keyframes 0 and 2, keypoint 0 by keyframe 1.
  map.keyframes[0].keypoint_observations.push_back({1, Eigen::Vector2d(10.125, 20.5), 0});
  map.keyframes[1].keypoint_observations.push_back({0, Eigen::Vector2d(640.75, 359.25), 3});
  map.keyframes[2].keypoint_observations.push_back({1, Eigen::Vector2d(1279.5, 0.5), 7});
  map.camera.model = CameraModelType::kFisheye;
  map.camera.width = 1280;
  map.camera.height = 720;
  map.camera.params = {900.5, 901.5, 640.1, 359.9, 0.01, -0.002, 0.0003, -0.00004};
  map.camera.num_distortion = 4;
  map.created_unix = 1765500000;
  map.software_version = "0.1.0";
  return map;
}

void ExpectPoseNear(const Rigid3d& a, const Rigid3d& b) {
  EXPECT_LT((a.matrix() - b.matrix()).cwiseAbs().maxCoeff(), 1e-14);
}

void ExpectMapsEqual(const BeamMap& a, const BeamMap& b) {
  EXPECT_EQ(a.beam_id, b.beam_id);
  EXPECT_EQ(a.family, b.family);
  EXPECT_EQ(a.tag_size, b.tag_size);
  ASSERT_EQ(a.markers.size(), b.markers.size());
  for (size_t i = 0; i < a.markers.size(); ++i) {
    EXPECT_EQ(a.markers[i].id, b.markers[i].id);
    ExpectPoseNear(a.markers[i].T_beam_marker, b.markers[i].T_beam_marker);
    for (int c = 0; c < 4; ++c) EXPECT_EQ(a.markers[i].corners[c], b.markers[i].corners[c]);
  }
  ASSERT_EQ(a.keyframes.size(), b.keyframes.size());
  for (size_t k = 0; k < a.keyframes.size(); ++k) {
    EXPECT_EQ(a.keyframes[k].frame_index, b.keyframes[k].frame_index);
    EXPECT_EQ(a.keyframes[k].timestamp, b.keyframes[k].timestamp);
    ExpectPoseNear(a.keyframes[k].T_beam_camera, b.keyframes[k].T_beam_camera);
    ASSERT_EQ(a.keyframes[k].observations.size(), b.keyframes[k].observations.size());
    for (size_t j = 0; j < a.keyframes[k].observations.size(); ++j) {
      EXPECT_EQ(a.keyframes[k].observations[j].marker_id, b.keyframes[k].observations[j].marker_id);
      for (int c = 0; c < 4; ++c) {
        EXPECT_EQ(a.keyframes[k].observations[j].corners[c],
                  b.keyframes[k].observations[j].corners[c]);
      }
    }
    ASSERT_EQ(a.keyframes[k].keypoint_observations.size(),
              b.keyframes[k].keypoint_observations.size());
    for (size_t j = 0; j < a.keyframes[k].keypoint_observations.size(); ++j) {
      const KeypointObservation& oa = a.keyframes[k].keypoint_observations[j];
      const KeypointObservation& ob = b.keyframes[k].keypoint_observations[j];
      EXPECT_EQ(oa.keypoint, ob.keypoint);
      EXPECT_EQ(oa.pixel, ob.pixel);
      EXPECT_EQ(oa.octave, ob.octave);
    }
  }
  ASSERT_EQ(a.keypoints.size(), b.keypoints.size());
  for (size_t i = 0; i < a.keypoints.size(); ++i) {
    EXPECT_EQ(a.keypoints[i].position_beam, b.keypoints[i].position_beam);
    EXPECT_EQ(a.keypoints[i].descriptor, b.keypoints[i].descriptor);
  }
  EXPECT_EQ(a.camera.model, b.camera.model);
  EXPECT_EQ(a.camera.width, b.camera.width);
  EXPECT_EQ(a.camera.height, b.camera.height);
  EXPECT_EQ(a.camera.params, b.camera.params);
  EXPECT_EQ(a.camera.num_distortion, b.camera.num_distortion);
  EXPECT_EQ(a.created_unix, b.created_unix);
  EXPECT_EQ(a.software_version, b.software_version);
}

void Put(const std::filesystem::path& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
}

TEST(MarkerCorners, FollowsTheCornerConvention) {
  const Rigid3d T = Pose(0, 0, 0, 1, 2, 3);
  const auto c = MarkerCorners(T, 0.02);
  EXPECT_TRUE(c[0].isApprox(Eigen::Vector3d(0.99, 2.01, 3)));  // TL (-s/2, s/2)
  EXPECT_TRUE(c[1].isApprox(Eigen::Vector3d(1.01, 2.01, 3)));  // TR
  EXPECT_TRUE(c[2].isApprox(Eigen::Vector3d(1.01, 1.99, 3)));  // BR
  EXPECT_TRUE(c[3].isApprox(Eigen::Vector3d(0.99, 1.99, 3)));  // BL
  // TL->TR->BR runs clockwise seen from the front (from +z), so this normal is -z.
  EXPECT_LT((c[1] - c[0]).cross(c[2] - c[1]).z(), 0);
}

TEST(Crc32, MatchesTheStandardCheckValue) {
  EXPECT_EQ(Crc32(std::string_view("123456789")), 0xCBF43926u);
  EXPECT_EQ(Crc32(std::string_view("")), 0u);
}

TEST(MapFile, RoundTripKeepsEveryField) {
  const BeamMap map = MakeMap();
  const auto path = testing::TempDir() / "beam.kmap";
  ASSERT_TRUE(WriteMapFile(path.string(), map).ok());
  BeamMap loaded;
  const Status status = ReadMapFile(path.string(), &loaded);
  ASSERT_TRUE(status.ok()) << status.message();
  ExpectMapsEqual(map, loaded);
  // No temporary file left behind.
  int files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(path.parent_path())) {
    (void)entry;
    ++files;
  }
  EXPECT_EQ(files, 1);
}

// A map without markers is no map (issue #13: one was stored and made
// current): neither written nor, crafted, read (map_validation_test).
TEST(MapFile, EmptyMapIsRefused) {
  BeamMap map;
  map.beam_id = "empty";
  const auto path = testing::TempDir() / "empty.kmap";
  const Status s = WriteMapFile(path.string(), map);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("markers: the map has no markers"), std::string::npos) << s.message();
  EXPECT_FALSE(std::filesystem::exists(path));
}

TEST(MapFile, OverwriteReplacesAtomically) {
  const auto path = testing::TempDir() / "beam.kmap";
  BeamMap a = MakeMap();
  ASSERT_TRUE(WriteMapFile(path.string(), a).ok());
  a.beam_id = "renamed";
  a.markers.pop_back();
  ASSERT_TRUE(WriteMapFile(path.string(), a).ok());
  BeamMap loaded;
  ASSERT_TRUE(ReadMapFile(path.string(), &loaded).ok());
  ExpectMapsEqual(a, loaded);
}

TEST(MapFile, MissingFileNamesThePath) {
  BeamMap map;
  const Status status = ReadMapFile("/nonexistent/dir/x.kmap", &map);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("/nonexistent/dir/x.kmap"), std::string::npos);
}

TEST(MapFile, WriteIntoMissingFolderFails) {
  const Status status = WriteMapFile((testing::TempDir() / "no" / "x.kmap").string(), MakeMap());
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("x.kmap"), std::string::npos);
}

TEST(MapFile, RejectsEveryTruncation) {
  std::string bytes;
  ASSERT_TRUE(EncodeMap(MakeMap(), &bytes).ok());
  // Every prefix shorter than the file must fail, and say so.
  for (size_t n = 0; n < bytes.size(); ++n) {
    BeamMap map;
    const Status status = DecodeMap(bytes.substr(0, n), "t.kmap", &map);
    ASSERT_FALSE(status.ok()) << "prefix of " << n << " bytes was accepted";
    EXPECT_EQ(status.message().rfind("t.kmap: ", 0), 0u) << status.message();
    if (n >= kMapHeaderSize) {
      EXPECT_NE(status.message().find("truncated"), std::string::npos) << status.message();
    }
  }
  BeamMap map;
  EXPECT_FALSE(DecodeMap(bytes + "x", "t.kmap", &map).ok());
}

TEST(MapFile, TruncatedFileOnDiskNamesFile) {
  const auto path = testing::TempDir() / "cut.kmap";
  ASSERT_TRUE(WriteMapFile(path.string(), MakeMap()).ok());
  std::filesystem::resize_file(path, std::filesystem::file_size(path) / 2);
  BeamMap map;
  const Status status = ReadMapFile(path.string(), &map);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find(path.string()), std::string::npos);
  EXPECT_NE(status.message().find("truncated"), std::string::npos) << status.message();
}

TEST(MapFile, DetectsEverySingleBitFlip) {
  std::string bytes;
  ASSERT_TRUE(EncodeMap(MakeMap(), &bytes).ok());
  std::mt19937 rng(7);
  for (size_t i = 0; i < bytes.size(); ++i) {
    std::string bad = bytes;
    bad[i] = static_cast<char>(bad[i] ^ (1 << (rng() % 8)));
    BeamMap map;
    ASSERT_FALSE(DecodeMap(bad, "flip.kmap", &map).ok()) << "flip at byte " << i;
  }
}

TEST(MapFile, RejectsRandomBytesAndText) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 50; ++trial) {
    std::string junk(1 + rng() % 4096, '\0');
    for (char& c : junk) c = static_cast<char>(rng());
    BeamMap map;
    const Status status = DecodeMap(junk, "junk.kmap", &map);
    ASSERT_FALSE(status.ok());
    EXPECT_NE(status.message().find("not a Kerf map"), std::string::npos) << status.message();
  }
  const auto path = testing::TempDir() / "markers.yml";
  Put(path, "%YAML:1.0\n---\naruco_bc_nmarkers: 1\n");
  BeamMap map;
  const Status status = ReadMapFile(path.string(), &map);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("markers.yml: not a Kerf map"), std::string::npos);
}

// Rewrites the header's version fields and its checksum, as a future writer would.
std::string WithVersion(std::string bytes, uint16_t major, uint16_t minor) {
  bytes[8] = static_cast<char>(major & 0xFF);
  bytes[9] = static_cast<char>(major >> 8);
  bytes[10] = static_cast<char>(minor & 0xFF);
  bytes[11] = static_cast<char>(minor >> 8);
  const uint32_t crc = Crc32(bytes.data(), 28);
  for (int i = 0; i < 4; ++i) bytes[28 + i] = static_cast<char>((crc >> (8 * i)) & 0xFF);
  return bytes;
}

TEST(MapFile, RefusesNewerMajorVersion) {
  std::string bytes;
  ASSERT_TRUE(EncodeMap(MakeMap(), &bytes).ok());
  BeamMap map;
  const Status status = DecodeMap(WithVersion(bytes, kMapFormatMajor + 1, 0), "new.kmap", &map);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("new.kmap"), std::string::npos);
  EXPECT_NE(status.message().find("newer"), std::string::npos) << status.message();
}

TEST(MapFile, AcceptsNewerMinorVersion) {
  std::string bytes;
  ASSERT_TRUE(EncodeMap(MakeMap(), &bytes).ok());
  BeamMap map;
  const Status status =
      DecodeMap(WithVersion(bytes, kMapFormatMajor, kMapFormatMinor + 3), "minor.kmap", &map);
  ASSERT_TRUE(status.ok()) << status.message();
  ExpectMapsEqual(MakeMap(), map);
}

TEST(MapFile, ReadsFormat10FilesWithoutKeypointObservations) {
  BeamMap old = MakeMap();
  for (Keyframe& kf : old.keyframes) kf.keypoint_observations.clear();
  std::string bytes;
  ASSERT_TRUE(EncodeMap(old, &bytes).ok());
  BeamMap map;
  const Status status = DecodeMap(WithVersion(bytes, 1, 0), "v1.0.kmap", &map);
  ASSERT_TRUE(status.ok()) << status.message();
  ExpectMapsEqual(old, map);
}

TEST(MapFile, RefusesInvalidMapsOnWrite) {
  BeamMap map = MakeMap();
  map.markers[1].id = map.markers[0].id;
  Status status = WriteMapFile((testing::TempDir() / "dup.kmap").string(), map);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("duplicate marker id"), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(testing::TempDir() / "dup.kmap"));

  map = MakeMap();
  map.camera.params.pop_back();
  status = WriteMapFile((testing::TempDir() / "cam.kmap").string(), map);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("camera.params"), std::string::npos);

  map = MakeMap();
  map.keyframes[1].keypoint_observations[0].keypoint = 2;  // the map has 2 keypoints
  status = WriteMapFile((testing::TempDir() / "kp.kmap").string(), map);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("keyframes[1].keypoint_observations[0]"), std::string::npos)
      << status.message();
  EXPECT_NE(status.message().find("keypoint index 2"), std::string::npos) << status.message();

  map = MakeMap();
  map.tag_size = 0;
  EXPECT_FALSE(WriteMapFile((testing::TempDir() / "size.kmap").string(), map).ok());
  map = MakeMap();
  map.markers[2].corners[1].x() = std::nan("");
  EXPECT_FALSE(WriteMapFile((testing::TempDir() / "nan.kmap").string(), map).ok());
}

}  // namespace
}  // namespace kerf
