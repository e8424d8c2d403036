// `kerf track`: track a camera against a stored beam map, frame by frame
// (server/tracking/tracker.h), writing T_beam_camera per tracked frame as TUM with
// Kerf's extra columns, latency statistics and an optional AR overlay video.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <string>
#include <vector>

#include "mapstore/map_file.h"
#include "server/core/atomic_file.h"
#include "server/core/calibration_io.h"
#include "server/core/image_source.h"
#include "server/core/sample_stats.h"
#include "server/core/triangle_mesh.h"
#include "server/core/tum_trajectory.h"
#include "server/markers/marker_detector.h"
#include "server/tracking/overlay.h"
#include "server/tracking/tracker.h"
#include "tools/kerf/commands.h"

namespace kerf::cli {
namespace {

namespace fs = std::filesystem;

nlohmann::json LatencyJson(const std::vector<double>& v) {
  double sum = 0;
  for (double x : v) sum += x;
  return {{"count", v.size()},
          {"mean", v.empty() ? 0.0 : sum / v.size()},
          {"median", Percentile(v, 0.5)},
          {"p90", Percentile(v, 0.9)},
          {"p99", Percentile(v, 0.99)},
          {"max", v.empty() ? 0.0 : *std::max_element(v.begin(), v.end())}};
}

// The overlay goes to a video file (by extension) or, for a path without an
// extension, to a folder of PNGs. Video is written under a temporary name and
// renamed when complete.
class OverlaySink {
 public:
  Status Open(const std::string& path, double fps, const cv::Size& size) {
    path_ = path;
    if (fs::path(path).extension().empty()) {
      folder_ = true;
      std::error_code ec;
      fs::create_directories(path, ec);
      if (ec) return Status::Error(path + ": cannot create overlay folder: " + ec.message());
      return Status::Ok();
    }
    tmp_ = (fs::path(path).parent_path() /
            (".tmp-" + fs::path(path).stem().string() + fs::path(path).extension().string()))
               .string();
    const std::string ext = fs::path(path).extension().string();
    const int fourcc = ext == ".avi" ? cv::VideoWriter::fourcc('M', 'J', 'P', 'G')
                                     : cv::VideoWriter::fourcc('m', 'p', '4', 'v');
    if (!writer_.open(tmp_, fourcc, fps > 0 ? fps : 30.0, size, true)) {
      return Status::Error(path + ": cannot open a video writer (extension " + ext + ")");
    }
    return Status::Ok();
  }
  Status Write(const cv::Mat& bgr, int64_t index) {
    if (folder_) {
      char name[32];
      std::snprintf(name, sizeof(name), "%06lld.png", static_cast<long long>(index));
      std::vector<uchar> png;
      if (!cv::imencode(".png", bgr, png)) return Status::Error(path_ + ": cannot encode PNG");
      return WriteFileAtomically((fs::path(path_) / name).string(),
                                 std::string_view(reinterpret_cast<char*>(png.data()), png.size()));
    }
    writer_.write(bgr);
    return Status::Ok();
  }
  Status Close() {
    if (folder_ || !writer_.isOpened()) return Status::Ok();
    writer_.release();
    std::error_code ec;
    fs::rename(tmp_, path_, ec);
    if (ec) return Status::Error(path_ + ": cannot rename the finished video: " + ec.message());
    return Status::Ok();
  }

 private:
  std::string path_, tmp_;
  bool folder_ = false;
  cv::VideoWriter writer_;
};

}  // namespace

int RunTrack(int argc, char** argv) {
  CLI::App app{
      "Track a camera against a stored beam map (markers only). Writes one TUM line per tracked "
      "frame: timestamp tx ty tz qx qy qz qw (T_beam_camera; lost frames have no line), and "
      "beside it OUTPUT.frames.csv: timestamp,markers_used,rms_px,state (tracking or "
      "relocalized).",
      "kerf track"};
  std::string map_path, input, calib_path, out_path, stats_path, overlay_path, mesh_path;
  std::string timestamps_path, codebook, frame_log_path;
  ImageSourceOptions source_options;
  TrackerOptions options;
  int max_frames = -1;
  bool no_roi = false, quiet = false, detector_lens = false;
  app.add_option("--map", map_path, "beam map (.kmap)")->required();
  app.add_option("--input", input,
                 "frames: an image folder (or DIR/*.png), a video file, or v4l2:/dev/videoN")
      ->required();
  app.add_option("--calib", calib_path,
                 "camera calibration (OpenCV/TSLAM YAML, ROS camera_info, Kalibr camchain)")
      ->required();
  app.add_option("-o,--output", out_path, "poses (TUM, 8 columns; extras in the .frames.csv)")
      ->required();
  app.add_option("--stats", stats_path, "write latency percentiles and state counts (JSON)");
  app.add_option("--overlay", overlay_path,
                 "AR overlay: a video file (.mp4, .avi) or a folder (no extension) of PNGs");
  app.add_option("--mesh", mesh_path, "beam mesh (PLY) whose contours the overlay draws");
  app.add_option("--stag-codebook", codebook, "STag codebook file or folder (default search path)");
  app.add_option("--fps", source_options.fps, "frame rate of folders / videos that do not say")
      ->capture_default_str();
  app.add_option("--start-time", source_options.start_time,
                 "Unix time of frame 0 for folders and videos (seconds)")
      ->capture_default_str();
  app.add_option("--timestamps", timestamps_path,
                 "take frame i's timestamp from line i of this TUM file (e.g. gt_poses.tum)");
  app.add_option("--max-frames", max_frames, "stop after this many frames");
  app.add_option("--full-search-interval", options.full_search_interval,
                 "full-frame detection at least every N frames while tracking")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_flag("--no-roi", no_roi, "always detect over the full frame");
  app.add_option("--max-roi-tags", options.max_roi_markers,
                 "ROI tracking searches at most this many predicted tags, largest first (0 = all)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app.add_option("--inlier-px", options.pnp.inlier_threshold_px,
                 "a tag is an inlier when its corner RMS is below this (pixels)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--max-rms-px", options.max_rms_px,
                 "poses with a larger corner RMS are reported lost (pixels)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_flag("--detector-lens", detector_lens,
               "give the marker detector the calibration (edges fitted in undistorted "
               "coordinates, as kerfd does)");
  app.add_option("--frame-log", frame_log_path,
                 "write one JSON line per frame (state, why lost, detections, inlier and outlier "
                 "tag ids, RMS, full-frame search, latency)");
  app.add_flag("-q,--quiet", quiet, "no progress output");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  if (no_roi) options.full_search_interval = 1;
  auto fail = [](const Status& s) {
    std::fprintf(stderr, "kerf track: %s\n", s.message().c_str());
    return 1;
  };

  auto map = std::make_shared<BeamMap>();
  Status s = ReadMapFile(map_path, map.get());
  if (!s.ok()) return fail(s);
  if (map->markers.empty()) return fail(Status::Error(map_path + ": the map has no markers"));
  Camera camera;
  CalibrationSource calibration;
  s = ReadCalibration(calib_path, &camera, &calibration);
  if (!s.ok()) return fail(s);
  std::fprintf(stderr, "%s\n", DescribeCalibration(camera, calibration).c_str());
  std::vector<TumPose> stamps;
  if (!timestamps_path.empty()) {
    s = ReadTumTrajectory(timestamps_path, &stamps);
    if (!s.ok()) return fail(s);
  }
  TriangleMesh mesh;
  MeshContours contours;
  if (!mesh_path.empty()) {
    s = ReadPly(mesh_path, &mesh);
    if (!s.ok()) return fail(s);
    contours = ComputeMeshContours(mesh);
  }
  MarkerDetectorOptions detector_options;
  detector_options.family = map->family;
  detector_options.stag_codebook_path = codebook;
  if (detector_lens) detector_options.camera = camera;
  std::unique_ptr<MarkerDetector> detector;
  s = CreateMarkerDetector(detector_options, &detector);
  if (!s.ok()) return fail(s.WithContext("marker family '" + map->family + "' of " + map_path));
  std::unique_ptr<ImageSource> source;
  source_options.grayscale = overlay_path.empty();
  s = OpenImageSource(input, source_options, &source);
  if (!s.ok()) return fail(s);

  const std::shared_ptr<const BeamMap> shared_map = map;
  Tracker tracker(shared_map, camera, options, std::move(detector));
  OverlaySink overlay;
  bool overlay_open = false;
  std::vector<TumPose> poses;
  std::vector<double> total_ms, detect_ms, pose_ms;
  std::string frame_log;
  int64_t frames = 0, tracking = 0, relocalized = 0, lost = 0, full_searches = 0;
  int64_t markers_used = 0, outlier_reports = 0;
  const int64_t expected = source->FrameCount();
  const auto wall_start = std::chrono::steady_clock::now();
  while (max_frames < 0 || frames < max_frames) {
    Frame frame;
    bool end = false;
    s = source->Next(&frame, &end);
    if (!s.ok()) return fail(s);
    if (end) break;
    if (frame.image.cols != camera.width || frame.image.rows != camera.height) {
      return fail(Status::Error(input + ": frame " + std::to_string(frame.index) + " is " +
                                std::to_string(frame.image.cols) + "x" +
                                std::to_string(frame.image.rows) + " but " + calib_path +
                                " is for " + std::to_string(camera.width) + "x" +
                                std::to_string(camera.height)));
    }
    double timestamp = frame.timestamp;
    if (!stamps.empty()) {
      if (frame.index >= static_cast<int64_t>(stamps.size())) {
        return fail(Status::Error(timestamps_path + ": has " + std::to_string(stamps.size()) +
                                  " lines but the input has more frames"));
      }
      timestamp = stamps[frame.index].timestamp;
    }
    const cv::Mat gray = ToGray8(frame.image);
    const TrackingResult r = tracker.ProcessImage(gray, timestamp);
    ++frames;
    total_ms.push_back(r.detect_ms + r.pose_ms);
    detect_ms.push_back(r.detect_ms);
    pose_ms.push_back(r.pose_ms);
    full_searches += r.full_frame_search ? 1 : 0;
    if (!frame_log_path.empty()) {
      const nlohmann::json line = {
          {"frame", frame.index},
          {"timestamp", timestamp},
          {"state", ToString(r.state)},
          {"message", r.message},
          {"detections", r.num_detections},
          {"inliers", r.inlier_marker_ids},
          {"outliers", r.outlier_marker_ids},
          {"rms_px", r.rms_px},
          {"position_sigma_mm", 1000.0 * PositionSigma(r.covariance)},
          {"rotation_sigma_deg", RotationSigma(r.covariance) * 57.29577951308232},
          {"full_frame_search", r.full_frame_search},
          {"detect_ms", r.detect_ms},
          {"pose_ms", r.pose_ms}};
      frame_log += line.dump() + "\n";
    }
    outlier_reports += static_cast<int64_t>(r.outlier_marker_ids.size());
    switch (r.state) {
      case TrackingState::kTracking:
        ++tracking;
        break;
      case TrackingState::kRelocalized:
        ++relocalized;
        break;
      case TrackingState::kLost:
        ++lost;
        break;
    }
    if (r.has_pose()) {
      markers_used += r.markers_used();
      TumPose p;
      p.timestamp = timestamp;
      p.T = r.T_beam_camera;
      p.extra = TrackingTumColumns(r);
      poses.push_back(p);
    }
    if (!overlay_path.empty()) {
      if (!overlay_open) {
        s = overlay.Open(overlay_path, source_options.fps, frame.image.size());
        if (!s.ok()) return fail(s);
        overlay_open = true;
      }
      cv::Mat view = frame.image.channels() == 1 ? cv::Mat() : frame.image.clone();
      if (view.empty()) cv::cvtColor(frame.image, view, cv::COLOR_GRAY2BGR);
      DrawOverlay({}, camera, r, mesh_path.empty() ? nullptr : &contours, map.get(), &view);
      s = overlay.Write(view, frame.index);
      if (!s.ok()) return fail(s);
    }
    if (!quiet && frames % 30 == 0) {
      std::fprintf(stderr, "\rkerf track: frame %lld%s  tracked %lld  lost %lld",
                   static_cast<long long>(frames),
                   expected > 0 ? ("/" + std::to_string(expected)).c_str() : "",
                   static_cast<long long>(tracking + relocalized), static_cast<long long>(lost));
    }
  }
  if (!quiet && frames >= 30) std::fprintf(stderr, "\n");
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  if (overlay_open) {
    s = overlay.Close();
    if (!s.ok()) return fail(s);
  }
  if (frames == 0) return fail(Status::Error(input + ": no frames"));
  s = WriteTumTrajectory(out_path, poses,
                         {"kerf track: T_beam_camera of " + map->beam_id + " (" + map_path + ")",
                          "timestamp tx ty tz qx qy qz qw"},
                         TrackingTumColumnNames());
  if (!s.ok()) return fail(s);
  if (!frame_log_path.empty()) {
    s = WriteFileAtomically(frame_log_path, frame_log);
    if (!s.ok()) return fail(s);
  }
  if (!stats_path.empty()) {
    nlohmann::json j = {
        {"input", input},
        {"map", map_path},
        {"frames", frames},
        {"tracking", tracking},
        {"relocalized", relocalized},
        {"lost", lost},
        {"coverage_percent", 100.0 * (tracking + relocalized) / frames},
        {"full_frame_searches", full_searches},
        {"mean_markers_used",
         tracking + relocalized > 0 ? double(markers_used) / (tracking + relocalized) : 0.0},
        {"outlier_reports", outlier_reports},
        {"latency_ms",
         {{"detect_and_pose", LatencyJson(total_ms)},
          {"detect", LatencyJson(detect_ms)},
          {"pose", LatencyJson(pose_ms)}}},
        {"wall_s", wall_s}};
    s = WriteFileAtomically(stats_path, j.dump(2) + "\n");
    if (!s.ok()) return fail(s);
  }
  std::printf(
      "kerf track: %lld frames, %lld tracking, %lld relocalized, %lld lost; median %.2f ms "
      "(p99 %.2f) detection+pose; wrote %s\n",
      static_cast<long long>(frames), static_cast<long long>(tracking),
      static_cast<long long>(relocalized), static_cast<long long>(lost), Percentile(total_ms, 0.5),
      Percentile(total_ms, 0.99), out_path.c_str());
  if (tracking + relocalized == 0) {
    std::fprintf(stderr, "kerf track: no frame could be tracked against %s\n", map_path.c_str());
    return 1;
  }
  return 0;
}

}  // namespace kerf::cli
