// `kerf map`: map a beam from a sweep, and the map-file tools (info, export,
// import, merge). Parsing and printing only; the work is in server/slam
// (map_from_images.h, map_interop.h, map_merge.h) and mapstore/map_file.h.
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "mapstore/map_file.h"
#include "server/core/calibration_io.h"
#include "server/core/image_source.h"
#include "server/core/tum_trajectory.h"
#include "server/markers/marker_detector.h"
#include "server/slam/map_evaluation.h"
#include "server/slam/map_from_images.h"
#include "server/slam/map_interop.h"
#include "server/slam/map_merge.h"
#include "server/slam/map_quality.h"
#include "tools/kerf/commands.h"

namespace kerf::cli {
namespace {

int Fail(const char* what, const std::string& message) {
  std::fprintf(stderr, "kerf map %s: %s\n", what, message.c_str());
  return 1;
}

// "100-199,300-310,42" -> inclusive ranges.
Status ParseIdRanges(const std::string& text, std::vector<std::pair<int, int>>* ranges) {
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (item.empty()) continue;
    const size_t dash = item.find('-', 1);
    try {
      size_t used = 0;
      const int lo = std::stoi(item.substr(0, dash), &used);
      const int hi = dash == std::string::npos ? lo : std::stoi(item.substr(dash + 1));
      if (lo > hi || lo < 0) throw std::invalid_argument("empty");
      ranges->push_back({lo, hi});
    } catch (const std::exception&) {
      return Status::Error("--ids: '" + item + "' is not an id or a range LO-HI");
    }
  }
  return Status::Ok();
}

int RunMapInfo(int argc, char** argv) {
  CLI::App app{"Print what a .kmap beam map holds (markers, keyframes, calibration, quality).",
               "kerf map info"};
  std::string path;
  bool json = false;
  app.add_option("map", path, "the .kmap file")->required();
  app.add_flag("--json", json, "print JSON instead of text");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  BeamMap map;
  const Status s = ReadMapFile(path, &map);
  if (!s.ok()) return Fail("info", s.message());
  const MapQualityReport quality = AssessMapQuality(MapQualityOptions(), map);
  Eigen::AlignedBox3d box;
  for (const MapMarker& m : map.markers) {
    for (const auto& c : m.corners) box.extend(c);
  }
  int observations = 0;
  for (const Keyframe& kf : map.keyframes) observations += int(kf.observations.size());
  if (json) {
    nlohmann::json j;
    j["file"] = path;
    j["beam_id"] = map.beam_id;
    j["family"] = map.family;
    j["tag_size_m"] = map.tag_size;
    j["markers"] = map.markers.size();
    j["keyframes"] = map.keyframes.size();
    j["observations"] = observations;
    j["keypoints"] = map.keypoints.size();
    j["camera"] = map.camera.params.empty() ? nlohmann::json(nullptr)
                                            : nlohmann::json{{"model", ToString(map.camera.model)},
                                                             {"width", map.camera.width},
                                                             {"height", map.camera.height},
                                                             {"params", map.camera.params}};
    j["created_unix"] = map.created_unix;
    j["software_version"] = map.software_version;
    if (!box.isEmpty()) {
      const Eigen::Vector3d size = box.sizes();
      j["extent_m"] = {size.x(), size.y(), size.z()};
    }
    j["reprojection_rms_px"] = quality.rms_px;
    j["flagged_markers"] = quality.flagged_ids;
    j["median_keyframe_rms_px"] = quality.residuals.median_keyframe_rms_px;
    j["warped"] = quality.warped();
    std::printf("%s\n", j.dump(2).c_str());
    return 0;
  }
  std::printf("%s: beam '%s', %s, tag %.1f mm\n", path.c_str(), map.beam_id.c_str(),
              map.family.c_str(), map.tag_size * 1e3);
  std::printf("  %zu markers, %zu keyframes (%d observations), %zu keypoints\n", map.markers.size(),
              map.keyframes.size(), observations, map.keypoints.size());
  if (!box.isEmpty()) {
    const Eigen::Vector3d size = box.sizes() * 1e3;
    std::printf("  marker extent %.1f x %.1f x %.1f mm (beam frame)\n", size.x(), size.y(),
                size.z());
  }
  if (map.camera.params.empty()) {
    std::printf("  no calibration (imported marker map)\n");
  } else {
    std::printf("  camera %s %dx%d fx %.2f fy %.2f cx %.2f cy %.2f\n", ToString(map.camera.model),
                map.camera.width, map.camera.height, map.camera.fx(), map.camera.fy(),
                map.camera.cx(), map.camera.cy());
  }
  std::printf("  created %lld by %s\n", static_cast<long long>(map.created_unix),
              map.software_version.c_str());
  if (!map.keyframes.empty()) std::printf("  quality: %s\n", quality.Summary().c_str());
  return 0;
}

int RunMapExport(int argc, char** argv) {
  CLI::App app{
      "Export a .kmap beam map: TSLAM marker YAML (units of the tag side) and/or a PLY "
      "point cloud of the marker corners and keypoints (metres).",
      "kerf map export"};
  std::string path, yml, ply;
  app.add_option("map", path, "the .kmap file")->required();
  app.add_option("--tslam-yml", yml, "write TSLAM's aruco_bc_markers YAML here");
  app.add_option("--ply", ply, "write a PLY point cloud here");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  if (yml.empty() && ply.empty()) return Fail("export", "give --tslam-yml FILE and/or --ply FILE");
  BeamMap map;
  Status s = ReadMapFile(path, &map);
  if (!s.ok()) return Fail("export", s.message());
  if (!yml.empty()) {
    s = ExportTslamMap(map, yml);
    if (!s.ok()) return Fail("export", s.message());
    std::printf("kerf map export: %zu markers -> %s (tag side %.4f m = 1 unit)\n",
                map.markers.size(), yml.c_str(), map.tag_size);
  }
  if (!ply.empty()) {
    s = ExportPointCloudPly(map, ply);
    if (!s.ok()) return Fail("export", s.message());
    std::printf("kerf map export: %zu points -> %s\n",
                map.markers.size() * 4 + map.keypoints.size(), ply.c_str());
  }
  return 0;
}

int RunMapImport(int argc, char** argv) {
  CLI::App app{
      "Import a TSLAM marker map (aruco_bc_markers YAML, units of the tag side) as a "
      ".kmap beam map (markers only, no keyframes).",
      "kerf map import"};
  std::string yml, out, family = "stag-hd11", beam_id;
  double tag_size = 0.0;
  app.add_option("markers", yml, "TSLAM markers .yml")->required()->check(CLI::ExistingFile);
  app.add_option("--tag-size", tag_size, "tag side in metres (0.020 for TSLAM's stripes)")
      ->required()
      ->check(CLI::PositiveNumber);
  app.add_option("--family", family, "marker family of the tags")->capture_default_str();
  app.add_option("--beam-id", beam_id, "beam id (default: the file name)");
  app.add_option("-o,--output", out, "the .kmap to write")->required();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  BeamMap map;
  Status s = ImportTslamMap(yml, tag_size, family, beam_id, &map);
  if (!s.ok()) return Fail("import", s.message());
  s = WriteMapFile(out, map);
  if (!s.ok()) return Fail("import", s.message());
  std::printf("kerf map import: %zu markers from %s -> %s (beam '%s')\n", map.markers.size(),
              yml.c_str(), out.c_str(), map.beam_id.c_str());
  return 0;
}

int RunMapMerge(int argc, char** argv) {
  CLI::App app{
      "Merge two maps of one beam (e.g. both sides of a flipped beam) into A's frame: "
      "rigid RANSAC fit on the common markers' corners, then a global bundle adjustment "
      "of the union. Refuses when the overlap is too small or inconsistent.",
      "kerf map merge"};
  std::string a_path, b_path, out;
  MapMergeOptions options;
  double threshold_mm = options.inlier_threshold * 1e3;
  bool no_ba = false;
  app.add_option("a", a_path, "first map (its frame is kept)")->required();
  app.add_option("b", b_path, "second map")->required();
  app.add_option("-o,--output", out, "the merged .kmap")->required();
  app.add_option("--min-common", options.min_common_markers, "least common markers that agree")
      ->capture_default_str();
  app.add_option("--threshold-mm", threshold_mm, "corner RMS for a marker to agree, mm")
      ->capture_default_str();
  app.add_flag("--no-ba", no_ba, "skip the bundle adjustment of the union");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  options.inlier_threshold = threshold_mm * 1e-3;
  options.bundle_adjust = !no_ba;
  BeamMap a, b, merged;
  Status s = ReadMapFile(a_path, &a);
  if (!s.ok()) return Fail("merge", s.message());
  s = ReadMapFile(b_path, &b);
  if (!s.ok()) return Fail("merge", s.message());
  MapMergeReport report;
  s = MergeMaps(options, a, b, &merged, &report);
  if (!s.ok()) return Fail("merge", s.message());
  s = WriteMapFile(out, merged);
  if (!s.ok()) return Fail("merge", s.message());
  std::printf("kerf map merge: %s + %s -> %s: %zu markers, %zu keyframes; %s\n", a_path.c_str(),
              b_path.c_str(), out.c_str(), merged.markers.size(), merged.keyframes.size(),
              report.Summary().c_str());
  return 0;
}

int RunMapEval(int argc, char** argv) {
  CLI::App app{
      "Accuracy of a map against ground truth (e.g. `kerf synth` output): marker-corner "
      "error after a rigid alignment (RMS, max, mm), and with --trajectory/--gt-poses "
      "the camera trajectory error (ATE RMS, mm).",
      "kerf map eval"};
  std::string path, gt_markers, trajectory, gt_poses;
  bool json = false;
  app.add_option("map", path, "the .kmap file")->required();
  app.add_option("--gt-markers", gt_markers, "gt_markers.yml ")->required();
  app.add_option("--trajectory", trajectory, "estimated trajectory (TUM, from kerf map)");
  app.add_option("--gt-poses", gt_poses, "ground-truth trajectory (TUM)");
  app.add_flag("--json", json, "print JSON");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  BeamMap map;
  Status s = ReadMapFile(path, &map);
  if (!s.ok()) return Fail("eval", s.message());
  std::vector<MapMarker> truth;
  s = ReadGroundTruthMarkers(gt_markers, &truth);
  if (!s.ok()) return Fail("eval", s.message());
  CornerErrorStats corners;
  s = MarkerCornerError(map.markers, truth, &corners);
  if (!s.ok()) return Fail("eval", s.message());
  nlohmann::json j;
  j["markers_mapped"] = map.markers.size();
  j["markers_truth"] = truth.size();
  j["markers_common"] = corners.markers;
  j["corner_rms_mm"] = corners.rms * 1e3;
  j["corner_max_mm"] = corners.max * 1e3;
  if (!trajectory.empty() || !gt_poses.empty()) {
    if (trajectory.empty() || gt_poses.empty()) {
      return Fail("eval", "give both --trajectory and --gt-poses");
    }
    std::vector<TumPose> est, gt;
    s = ReadTumTrajectory(trajectory, &est);
    if (s.ok()) s = ReadTumTrajectory(gt_poses, &gt);
    if (!s.ok()) return Fail("eval", s.message());
    std::vector<StampedPose> e, g;
    for (const TumPose& p : est) e.push_back({p.timestamp, p.T});
    for (const TumPose& p : gt) g.push_back({p.timestamp, p.T});
    TrajectoryErrorStats ate;
    s = AbsoluteTrajectoryError(e, g, 1e-3, &ate);
    if (!s.ok()) return Fail("eval", s.message());
    j["poses_matched"] = ate.matched;
    j["poses_truth"] = gt.size();
    j["ate_rms_mm"] = ate.ate_rms * 1e3;
    j["ate_max_mm"] = ate.ate_max * 1e3;
    j["rotation_rms_deg"] = ate.rotation_rms_deg;
  }
  if (json) {
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    for (auto it = j.begin(); it != j.end(); ++it) {
      std::printf("%-18s %s\n", it.key().c_str(), it.value().dump().c_str());
    }
  }
  return 0;
}

int RunMapBuild(int argc, char** argv) {
  CLI::App app{
      "Map a beam from a hand-held sweep: detect the tags, build keyframes and marker "
      "poses (SPM-SLAM style), local and global bundle adjustment, warp check; writes a "
      ".kmap. Subcommands: kerf map info|export|import|merge|eval --help.",
      "kerf map"};
  std::string input, calib, out, ids, trajectory, beam_id;
  MapFromImagesOptions options;
  MarkerDetectorOptions detector_options;
  double fps = 30.0;
  bool quiet = false;
  app.add_option("-i,--input", input, "video file, image folder, or v4l2:/dev/videoN")->required();
  app.add_option("--calib", calib, "camera calibration (OpenCV YAML)")->required();
  app.add_option("--family", detector_options.family, "marker family")->capture_default_str();
  app.add_option("--tag-size", options.mapping.builder.tag_size, "tag side, metres")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("-o,--output", out, "the .kmap to write")->required();
  app.add_option("--beam-id", beam_id, "beam id (default: the output file name)");
  app.add_option("--ids", ids, "ids that belong to this beam, e.g. 100-199,300-310");
  app.add_flag("--refine-intrinsics", options.mapping.builder.global_ba.refine_intrinsics,
               "refine the calibration in the global bundle adjustment");
  std::string keypoints = options.mapping.builder.keypoints.enabled ? "on" : "off";
  app.add_option("--keypoints", keypoints,
                 "hybrid ORB keypoints where fewer than --tau-m tags are in view (on|off)")
      ->check(CLI::IsMember({"on", "off"}))
      ->capture_default_str();
  app.add_option("--tau-m", options.mapping.builder.keypoints.tau_m,
                 "tags in view at which keypoints get no weight (w_m = min(1, n/tau_m))")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--max-frames", options.max_frames, "use at most this many frames");
  app.add_option("--every", options.frame_step, "use every n-th frame")->check(CLI::PositiveNumber);
  app.add_option("--fps", fps, "frame rate of image folders, frames/s")->capture_default_str();
  app.add_option("--trajectory", trajectory, "also write the camera trajectory (TUM)");
  app.add_option("--stag-codebook", detector_options.stag_codebook_path,
                 "STag codebook file or folder");
  app.add_flag("--allow-warped", options.mapping.builder.keep_warped_map,
               "save a map whose residuals say it is bent as a whole (rolling shutter, wrong "
               "calibration, fast motion), with a WARNING; by default it is refused and nothing "
               "is written");
  app.add_flag("-q,--quiet", quiet, "no progress output");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  Status s = ParseIdRanges(ids, &options.mapping.builder.id_ranges);
  if (!s.ok()) return Fail("", s.message());
  options.mapping.builder.keypoints.enabled = keypoints == "on";
  options.mapping.builder.family = detector_options.family;
  options.mapping.builder.beam_id =
      beam_id.empty() ? std::filesystem::path(out).stem().string() : beam_id;
  options.mapping.builder.software_version = std::string("kerf ") + KERF_VERSION;
  Camera camera;
  CalibrationSource calibration;
  s = ReadCalibration(calib, &camera, &calibration);
  if (!s.ok()) return Fail("", s.message());
  std::fprintf(stderr, "%s\n", DescribeCalibration(camera, calibration).c_str());
  std::unique_ptr<MarkerDetector> detector;
  s = CreateMarkerDetector(detector_options, &detector);
  if (!s.ok()) return Fail("", s.message());
  ImageSourceOptions source_options;
  source_options.fps = fps;
  source_options.grayscale = true;
  std::unique_ptr<ImageSource> source;
  s = OpenImageSource(input, source_options, &source);
  if (!s.ok()) return Fail("", s.message());
  if (!quiet) std::fprintf(stderr, "kerf map: %s\n", source->Description().c_str());

  const auto start = std::chrono::steady_clock::now();
  int64_t done = 0, tracked = 0, keyframes = 0;
  int markers = 0;
  auto progress = [&](int64_t, int64_t total, const MappingFrameResult& r) {
    ++done;
    tracked += r.tracked;
    keyframes += r.keyframe;
    markers += r.markers_added + (r.initialized_here ? 1 : 0);
    if (quiet || (done % 10 != 0 && done != total)) return;
    const double sec =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::fprintf(stderr,
                 "\rkerf map: frame %lld%s%s  tracked %lld  keyframes %lld  markers %d  "
                 "(%.1f frames/s)   ",
                 static_cast<long long>(done), total > 0 ? "/" : "",
                 total > 0 ? std::to_string(total).c_str() : "", static_cast<long long>(tracked),
                 static_cast<long long>(keyframes), markers, done / std::max(sec, 1e-9));
  };
  BeamMap map;
  SegmentedMappingReport report;
  MapFromImagesTimings timings;
  s = MapFromImages(options, camera, source.get(), detector.get(), progress, &map, &report,
                    &timings);
  if (!quiet) std::fprintf(stderr, "\n");
  if (!s.ok()) return Fail("", s.message() + "; nothing written");
  // Only with --allow-warped can a warped map get here; the final (possibly
  // merged) map is checked again so the warning covers every segment.
  const MapResidualCheck residuals = CheckMapResiduals(options.mapping.builder.quality, map);
  const bool warped = report.base.warped || residuals.warped;
  s = WriteMapFile(out, map);
  if (!s.ok()) return Fail("", s.message());
  if (warped) {
    std::fprintf(stderr, "kerf map: WARNING: saved a warped map (--allow-warped): %s\n",
                 residuals.warped ? residuals.message.c_str()
                                  : report.base.quality.residuals.message.c_str());
  }
  if (!trajectory.empty()) {
    std::vector<TumPose> poses;
    for (const TrajectoryPose& p : report.trajectory) {
      poses.push_back({p.timestamp, p.T_beam_camera, {std::to_string(p.markers_used)}});
    }
    s = WriteTumTrajectory(trajectory, poses, {"T_beam_camera from kerf map"}, {"markers_used"});
    if (!s.ok()) return Fail("", s.message());
  }
  std::printf("kerf map: %s -> %s\n  %s\n  detect %.2f s, track %.2f s, finish %.2f s\n",
              input.c_str(), out.c_str(), report.Summary().c_str(), timings.detect_seconds,
              timings.track_seconds, timings.finish_seconds);
  return 0;
}

}  // namespace

int RunMap(int argc, char** argv) {
  static const std::map<std::string, int (*)(int, char**)> kSub = {{"info", RunMapInfo},
                                                                   {"export", RunMapExport},
                                                                   {"import", RunMapImport},
                                                                   {"merge", RunMapMerge},
                                                                   {"eval", RunMapEval}};
  if (argc >= 2) {
    auto it = kSub.find(argv[1]);
    if (it != kSub.end()) return it->second(argc - 1, argv + 1);
  }
  return RunMapBuild(argc, argv);
}

}  // namespace kerf::cli
