// Writes the fuzz corpus: seeds (valid files of each format, made by Kerf's
// own writers) and the regression inputs of issue #13 (crafted files that
// were accepted although wrong, or crashed a reader). Run after a format
// change and commit what it writes:
//
//   build/release/tests/fuzz/fuzz_make_corpus tests/fuzz/corpus
//
// The regression tests (tests/mapstore/map_validation_test.cc and others)
// read the regression-* files and check each is refused with its field named.
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "mapstore/crc32.h"
#include "mapstore/map_file.h"
#include "mapstore/proto/kerf_map.pb.h"
#include "mapstore/store/map_store.h"
#include "mapstore/tslam/tslam_markers.h"
#include "server/core/calibration_io.h"
#include "server/core/triangle_mesh.h"
#include "tools/synth/scene.h"

namespace kerf {
namespace {

namespace fs = std::filesystem;

fs::path g_root;

void Write(const std::string& target, const std::string& name, const std::string& bytes) {
  const fs::path dir = g_root / target;
  fs::create_directories(dir);
  std::ofstream(dir / name, std::ios::binary).write(bytes.data(), std::streamsize(bytes.size()));
}

std::string ReadAll(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

void Check(const Status& s) {
  if (!s.ok()) {
    std::fprintf(stderr, "fuzz_make_corpus: %s\n", s.message().c_str());
    std::exit(1);
  }
}

// A small valid map: 3 markers on a face, 2 keyframes seeing them, 2
// keypoints, a pinhole camera.
BeamMap SeedMap() {
  BeamMap map;
  map.beam_id = "seed";
  map.family = "stag-hd11";
  map.tag_size = 0.02;
  for (int i = 0; i < 3; ++i) {
    MapMarker m;
    m.id = 10 + i;
    m.T_beam_marker = Rigid3d::Identity();
    m.T_beam_marker.translation() = Eigen::Vector3d(0.05 * i, 0.0, 0.07);
    m.corners = MarkerCorners(m.T_beam_marker, map.tag_size);
    map.markers.push_back(m);
  }
  for (int k = 0; k < 2; ++k) {
    Keyframe kf;
    kf.frame_index = 10 * k;
    kf.timestamp = 1765497600.0 + k;
    kf.T_beam_camera.translation() = Eigen::Vector3d(0.05 * k, 0.0, 0.4);
    for (const MapMarker& m : map.markers) {
      MarkerObservation o;
      o.marker_id = m.id;
      for (int c = 0; c < 4; ++c) o.corners[c] = Eigen::Vector2d(300 + 20 * c, 200 + 10 * c);
      kf.observations.push_back(o);
    }
    kf.keypoint_observations.push_back({k, Eigen::Vector2d(100, 120), 1});
    map.keyframes.push_back(kf);
  }
  for (int p = 0; p < 2; ++p) {
    Keypoint kp;
    kp.position_beam = Eigen::Vector3d(0.01 * p, 0.02, 0.07);
    kp.descriptor.assign(32, static_cast<uint8_t>(0x5A + p));
    map.keypoints.push_back(kp);
  }
  map.camera = Camera::Pinhole(640, 480, 500, 500, 319.5, 239.5, {0.01, -0.02, 0, 0, 0});
  map.created_unix = 1765497600;
  map.software_version = "corpus";
  return map;
}

// A .kmap with a valid header and CRCs around any payload: what a crafted
// file looks like (EncodeMap would refuse to write these).
std::string CraftKmap(const mapfile::BeamMapFile& file) {
  std::string payload;
  file.SerializeToString(&payload);
  char header[kMapHeaderSize] = {'K', 'M', 'A', 'P', '\r', '\n', '\x1a', '\n'};
  auto put = [&](int at, uint64_t v, int n) {
    for (int i = 0; i < n; ++i) header[at + i] = static_cast<char>((v >> (8 * i)) & 0xFF);
  };
  put(8, kMapFormatMajor, 2);
  put(10, kMapFormatMinor, 2);
  put(12, 0, 4);
  put(16, payload.size(), 8);
  put(24, Crc32(payload), 4);
  put(28, Crc32(header, 28), 4);
  return std::string(header, kMapHeaderSize) + payload;
}

void KmapCorpus() {
  std::string bytes;
  Check(EncodeMap(SeedMap(), &bytes));
  Write("kmap", "seed-small.kmap", bytes);
  mapfile::BeamMapFile seed;
  seed.ParseFromString(bytes.substr(kMapHeaderSize));
  auto craft = [&](const std::string& name, const std::function<void(mapfile::BeamMapFile*)>& f) {
    mapfile::BeamMapFile file = seed;
    f(&file);
    Write("kmap", "regression-" + name + ".kmap", CraftKmap(file));
  };
  craft("family-empty", [](auto* f) { f->set_family(""); });
  craft("family-unknown", [](auto* f) { f->set_family("qr-code"); });
  craft("zero-markers", [](auto* f) {
    f->clear_markers();
    for (auto& kf : *f->mutable_keyframes()) kf.clear_observations();
  });
  craft("observation-of-missing-marker",
        [](auto* f) { f->mutable_keyframes(0)->mutable_observations(1)->set_marker_id(999); });
  craft("corners-1e308", [](auto* f) {
    auto* m = f->mutable_markers(0);
    for (int i = 0; i < m->corners_beam_size(); ++i) m->set_corners_beam(i, 1e308);
  });
  craft("negative-marker-id", [](auto* f) {
    f->mutable_markers(2)->set_id(-7);
    for (auto& kf : *f->mutable_keyframes()) kf.mutable_observations(2)->set_marker_id(-7);
  });
  // The pose moved by 4 cm, the corners left where they were: CRC-valid.
  craft("pose-disagrees-with-corners-4cm", [](auto* f) {
    auto* t = f->mutable_markers(1)->mutable_t_beam_marker()->mutable_t();
    t->set_x(t->x() + 0.04);
  });
  craft("camera-fx-zero", [](auto* f) { f->mutable_camera()->set_params(0, 0.0); });
  craft("tag-size-inf", [](auto* f) { f->set_tag_size(std::numeric_limits<double>::infinity()); });
}

void ImageCorpus() {
  cv::Mat image(24, 32, CV_8UC3);
  cv::randu(image, 0, 255);
  cv::GaussianBlur(image, image, cv::Size(3, 3), 0);
  cv::Mat grey;
  cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  for (const char* ext : {".png", ".jpg", ".bmp", ".tiff", ".ppm", ".pgm", ".webp"}) {
    std::vector<uchar> bytes;
    cv::imencode(ext, std::string(ext) == ".pgm" ? grey : image, bytes);
    Write("image", std::string("seed") + ext, std::string(bytes.begin(), bytes.end()));
  }
  std::vector<uchar> lossy;  // OpenCV's default WebP is lossless (VP8L)
  cv::imencode(".webp", image, lossy, {cv::IMWRITE_WEBP_QUALITY, 90});
  Write("image", "seed-lossy.webp", std::string(lossy.begin(), lossy.end()));
  Write("image", "regression-empty.png", "");
  // regression-png-60000x60000.png and regression-jpeg-60000x60000.jpg are
  // hand-made (tests/fuzz/corpus/image/README.md), not rewritten here.
}

void MeshCorpus() {
  TriangleMesh tetra;
  tetra.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  tetra.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  const fs::path tmp = fs::temp_directory_path() / "kerf-corpus.ply";
  Check(WritePly(tmp.string(), tetra, PlyEncoding::kAscii));
  Write("ply", "seed-tetra-ascii.ply", ReadAll(tmp));
  Check(WritePly(tmp.string(), tetra, PlyEncoding::kBinaryLittleEndian));
  Write("ply", "seed-tetra-binary.ply", ReadAll(tmp));
  fs::remove(tmp);
  Write("ply", "regression-zero-vertices.ply",
        "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\n"
        "property float z\nelement face 0\nproperty list uchar int vertex_indices\nend_header\n");
}

void TslamCorpus() {
  std::vector<TslamMarker> markers;
  for (const MapMarker& m : SeedMap().markers) markers.push_back({m.id, m.corners});
  const fs::path tmp = fs::temp_directory_path() / "kerf-corpus.yml";
  Check(WriteTslamMarkers(tmp.string(), markers, 0.02));
  const std::string seed = ReadAll(tmp);
  fs::remove(tmp);
  Write("tslam", "seed-3-markers.yml", seed);
  const std::string header =
      "%YAML:1.0\n---\naruco_bc_dict: \"m.dict_info\"\naruco_bc_nmarkers: 1\n"
      "aruco_bc_mInfoType: 1\naruco_bc_markers:\n";
  Write("tslam", "regression-negative-id.yml",
        header +
            "   - { id:-3, corners:[ [ -0.5, 0.5, 0. ], [ 0.5, 0.5, 0. ], "
            "[ 0.5, -0.5, 0. ], [ -0.5, -0.5, 0. ] ] }\n");
  Write("tslam", "regression-corner-1e300.yml",
        header +
            "   - { id:3, corners:[ [ 1e300, 0.5, 0. ], [ 0.5, 0.5, 0. ], "
            "[ 0.5, -0.5, 0. ], [ -0.5, -0.5, 0. ] ] }\n");
}

void KbeamCorpus() {
  const fs::path store_dir = fs::temp_directory_path() / "kerf-corpus-store";
  fs::remove_all(store_dir);
  std::unique_ptr<MapStore> store;
  Check(MapStore::Open(store_dir.string(), StoreOptions{}, &store));
  AddVersionRequest add;
  add.map = SeedMap();
  add.tool = "corpus";
  AddVersionResult result;
  Check(store->AddVersion("seed", add, &result));
  const fs::path archive = fs::temp_directory_path() / "kerf-corpus.kbeam";
  Check(store->ExportBeam("seed", archive.string()));
  Write("kbeam", "seed-one-version.kbeam", ReadAll(archive));
  fs::remove(archive);
  store.reset();
  fs::remove_all(store_dir);
}

void TextCorpora() {
  for (const std::string name : {"drill", "workshop-mapping"}) {
    synth::Scene scene;
    Check(synth::BuiltinScene(name, &scene));
    Write("scene", "seed-" + name + ".json", synth::SceneToJson(scene));
  }
  Write("scene", "seed-empty.json", "{}");
  Write("scene", "regression-beam-1e9.json", R"({"beam": {"size": [1e9, 0.14, 0.14]}})");
  Write(
      "scene", "regression-camera-200000.json",
      R"({"camera": {"width": 200000, "height": 200000, "fx": 900, "fy": 900, "cx": 99999.5, "cy": 99999.5}})");
  Write("scene", "regression-chips-1e9.json", R"({"effects": {"chips": 1e9}})");
  Write("scene", "regression-chips-1e20.json", R"({"effects": {"chips": 1e20}})");

  const std::string tools_orbit = "tools:\n  - {tool_id: drill, source: 'orbit:0.4', fps: 30}\n";
  Write("kerfd_config", "seed-orbit.yaml",
        "server_id: kerfd\nlog_level: info\ndds: {domain: 5, config: dds.xml}\nstore: store\n" +
            tools_orbit);
  Write("kerfd_config", "seed-images.yaml",
        "store: maps\ntools:\n  - {tool_id: saw, source: frames, calibration: calib.yml, "
        "family: stag-hd11, tag_size: 0.02, beam: auto, queue: 2, preload: true}\n"
        "  - {tool_id: replay, source: 'tum:a.tum', markers: [1, 2, 3], frames: 10}\n"
        "  - {tool_id: scene, source: 'synthetic:builtin:drill', calibration: calib.yml}\n"
        "  - {tool_id: cam, source: 'rtsp://10.0.0.2:554/stream1', calibration: calib.yml}\n");
  Write("kerfd_config", "regression-fps-inf.yaml",
        "tools:\n  - {tool_id: a, source: orbit, fps: .inf}\n");
  Write("kerfd_config", "regression-tag-size-inf.yaml",
        "tools:\n  - {tool_id: a, source: orbit, tag_size: .inf}\n");
  Write("kerfd_config", "regression-negative-marker.yaml",
        "tools:\n  - {tool_id: a, source: orbit, markers: [1, -2]}\n");

  for (const auto& [name, camera] :
       std::vector<std::pair<std::string, Camera>>{{"pinhole", synth::DefaultPinholeCamera()},
                                                   {"fisheye", synth::DefaultFisheyeCamera()}}) {
    std::string text;
    Check(FormatCalibration(camera, &text));
    Write("calibration", "seed-" + name + ".yml", text);
  }

  Write("tum", "seed.tum",
        "# timestamp tx ty tz qx qy qz qw\n1765497600.0 0.1 0.2 0.3 0 0 0 1\n"
        "1765497600.033 0.1 0.2 0.31 0 0 0.0499792 0.9987503 12 0.183 tracking\n");
  Write("board_spec", "seed-chessboard", "chessboard:9x6:0.025");
  Write("board_spec", "seed-charuco", "charuco:5x7:0.04:0.03:DICT_4X4_50");
  // stag_codebook is seeded with ../shared/data/stag itself (CMakeLists.txt).
}

}  // namespace
}  // namespace kerf

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: fuzz_make_corpus CORPUS_DIR (tests/fuzz/corpus)\n");
    return 2;
  }
  kerf::g_root = argv[1];
  kerf::KmapCorpus();
  kerf::ImageCorpus();
  kerf::MeshCorpus();
  kerf::TslamCorpus();
  kerf::KbeamCorpus();
  kerf::TextCorpora();
  std::printf("fuzz_make_corpus: wrote %s\n", argv[1]);
  return 0;
}
