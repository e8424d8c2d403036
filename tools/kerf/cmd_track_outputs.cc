#include "tools/kerf/cmd_track_outputs.h"

#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <numbers>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "server/core/atomic_file.h"
#include "server/core/sample_stats.h"
#include "server/core/tum_trajectory.h"
#include "server/tracking/overlay.h"
#include "server/tracking/pose_covariance.h"

namespace kerf::cli {
namespace {

namespace fs = std::filesystem;

// -o: T_beam_camera per frame with a pose, TUM (8 columns) with Kerf's extras
// in the OUTPUT.frames.csv sidecar (server/core/tum_trajectory.h).
class TumPosesOutput : public TrackOutput {
 public:
  TumPosesOutput(std::string path, std::vector<std::string> header)
      : path_(std::move(path)), header_(std::move(header)) {}
  Status Add(const Frame& frame, const TrackingResult& r) override {
    if (!r.has_pose()) return Status::Ok();
    TumPose p;
    p.timestamp = frame.timestamp;
    p.T = r.T_beam_camera;
    p.extra = TrackingTumColumns(r);
    poses_.push_back(std::move(p));
    return Status::Ok();
  }
  Status Finish(const TrackSequenceSummary&) override {
    return WriteTumTrajectory(path_, poses_, header_, TrackingTumColumnNames());
  }

 private:
  std::string path_;
  std::vector<std::string> header_;
  std::vector<TumPose> poses_;
};

// --frame-log: one JSON line per frame, lost ones included.
class FrameLogOutput : public TrackOutput {
 public:
  explicit FrameLogOutput(std::string path) : path_(std::move(path)) {}
  Status Add(const Frame& frame, const TrackingResult& r) override {
    const nlohmann::json line = {
        {"frame", frame.index},
        {"timestamp", frame.timestamp},
        {"state", ToString(r.state)},
        {"message", r.message},
        {"detections", r.num_detections},
        {"inliers", r.inlier_marker_ids},
        {"outliers", r.outlier_marker_ids},
        {"rms_px", r.rms_px},
        {"position_sigma_mm", 1000.0 * PositionSigma(r.covariance)},
        {"rotation_sigma_deg", RotationSigma(r.covariance) * 180.0 / std::numbers::pi},
        {"full_frame_search", r.full_frame_search},
        {"detect_ms", r.detect_ms},
        {"pose_ms", r.pose_ms}};
    log_ += line.dump() + "\n";
    return Status::Ok();
  }
  Status Finish(const TrackSequenceSummary&) override { return WriteFileAtomically(path_, log_); }

 private:
  std::string path_;
  std::string log_;
};

// --overlay: the AR view to a video file (by extension) or, for a path
// without an extension, to a folder of PNGs. Video is written under a
// temporary name and renamed when complete.
class OverlayOutput : public TrackOutput {
 public:
  OverlayOutput(std::string path, double fps, const TrackInputs& inputs)
      : path_(std::move(path)), fps_(fps), inputs_(inputs) {}
  Status Add(const Frame& frame, const TrackingResult& r) override {
    if (!open_) {
      KERF_RETURN_IF_ERROR(Open(frame.image.size()));
      open_ = true;
    }
    cv::Mat view = frame.image.channels() == 1 ? cv::Mat() : frame.image.clone();
    if (view.empty()) cv::cvtColor(frame.image, view, cv::COLOR_GRAY2BGR);
    DrawOverlay({}, inputs_.camera, r, inputs_.has_mesh ? &inputs_.contours : nullptr,
                inputs_.map.get(), &view);
    return Write(view, frame.index);
  }
  Status Finish(const TrackSequenceSummary&) override {
    if (folder_ || !writer_.isOpened()) return Status::Ok();
    writer_.release();
    std::error_code ec;
    fs::rename(tmp_, path_, ec);
    if (ec) return Status::Error(path_ + ": cannot rename the finished video: " + ec.message());
    return Status::Ok();
  }

 private:
  Status Open(const cv::Size& size) {
    if (fs::path(path_).extension().empty()) {
      folder_ = true;
      std::error_code ec;
      fs::create_directories(path_, ec);
      if (ec) return Status::Error(path_ + ": cannot create overlay folder: " + ec.message());
      return Status::Ok();
    }
    tmp_ = (fs::path(path_).parent_path() /
            (".tmp-" + fs::path(path_).stem().string() + fs::path(path_).extension().string()))
               .string();
    const std::string ext = fs::path(path_).extension().string();
    const int fourcc = ext == ".avi" ? cv::VideoWriter::fourcc('M', 'J', 'P', 'G')
                                     : cv::VideoWriter::fourcc('m', 'p', '4', 'v');
    if (!writer_.open(tmp_, fourcc, fps_ > 0 ? fps_ : 30.0, size, true)) {
      return Status::Error(path_ + ": cannot open a video writer (extension " + ext + ")");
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

  std::string path_, tmp_;
  double fps_;
  const TrackInputs& inputs_;
  bool open_ = false;
  bool folder_ = false;
  cv::VideoWriter writer_;
};

nlohmann::json LatencyJson(const std::vector<double>& v) {
  const SampleSummary s = Summarize(v);
  return {{"count", s.count}, {"mean", s.mean}, {"median", s.median},
          {"p90", s.p90},     {"p99", s.p99},   {"max", s.max}};
}

// --stats: state counts and latency percentiles (JSON).
class StatsOutput : public TrackOutput {
 public:
  StatsOutput(std::string path, std::string input, std::string map_path)
      : path_(std::move(path)), input_(std::move(input)), map_path_(std::move(map_path)) {}
  Status Add(const Frame&, const TrackingResult&) override { return Status::Ok(); }
  Status Finish(const TrackSequenceSummary& s) override {
    const nlohmann::json j = {{"input", input_},
                              {"map", map_path_},
                              {"frames", s.frames},
                              {"tracking", s.tracking},
                              {"relocalized", s.relocalized},
                              {"lost", s.lost},
                              {"coverage_percent", s.coverage_percent()},
                              {"full_frame_searches", s.full_frame_searches},
                              {"mean_markers_used", s.mean_markers_used()},
                              {"outlier_reports", s.outlier_reports},
                              {"bad_frames", s.bad_frames},
                              {"latency_ms",
                               {{"detect_and_pose", LatencyJson(s.detect_and_pose_ms)},
                                {"detect", LatencyJson(s.detect_ms)},
                                {"pose", LatencyJson(s.pose_ms)}}},
                              {"wall_s", s.wall_s}};
    return WriteFileAtomically(path_, j.dump(2) + "\n");
  }

 private:
  std::string path_, input_, map_path_;
};

// The progress line on stderr, every 30 frames.
class ProgressOutput : public TrackOutput {
 public:
  explicit ProgressOutput(int64_t expected) : expected_(expected) {}
  Status Add(const Frame&, const TrackingResult& r) override {
    ++frames_;
    (r.has_pose() ? tracked_ : lost_)++;
    if (frames_ % 30 == 0) {
      char of[32] = "";
      if (expected_ > 0) std::snprintf(of, sizeof(of), "/%lld", static_cast<long long>(expected_));
      std::fprintf(stderr, "\rkerf track: frame %lld%s  tracked %lld  lost %lld",
                   static_cast<long long>(frames_), of, static_cast<long long>(tracked_),
                   static_cast<long long>(lost_));
    }
    return Status::Ok();
  }
  Status Finish(const TrackSequenceSummary&) override {
    if (frames_ >= 30) std::fprintf(stderr, "\n");
    return Status::Ok();
  }

 private:
  int64_t expected_;
  int64_t frames_ = 0, tracked_ = 0, lost_ = 0;
};

}  // namespace

std::vector<std::unique_ptr<TrackOutput>> MakeTrackOutputs(const TrackCommandOptions& options,
                                                           const TrackInputs& inputs) {
  std::vector<std::unique_ptr<TrackOutput>> outputs;
  if (!options.quiet) {
    outputs.push_back(std::make_unique<ProgressOutput>(inputs.source->FrameCount()));
  }
  if (!options.overlay_path.empty()) {
    outputs.push_back(
        std::make_unique<OverlayOutput>(options.overlay_path, options.source.fps, inputs));
  }
  outputs.push_back(std::make_unique<TumPosesOutput>(
      options.out_path,
      std::vector<std::string>{
          "kerf track: T_beam_camera of " + inputs.map->beam_id + " (" + options.map_path + ")",
          "timestamp tx ty tz qx qy qz qw"}));
  if (!options.frame_log_path.empty()) {
    outputs.push_back(std::make_unique<FrameLogOutput>(options.frame_log_path));
  }
  if (!options.stats_path.empty()) {
    outputs.push_back(
        std::make_unique<StatsOutput>(options.stats_path, options.input, options.map_path));
  }
  return outputs;
}

}  // namespace kerf::cli
