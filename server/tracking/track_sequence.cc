#include "server/tracking/track_sequence.h"

#include <time.h>

#include <chrono>
#include <exception>
#include <string>

#include "server/markers/marker_detector.h"

namespace kerf {
namespace {

double ThreadCpuMs() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

std::string Size(int width, int height) {
  return std::to_string(width) + "x" + std::to_string(height);
}

}  // namespace

Status TrackSequenceOptions::Check() const {
  if (max_frames < -1) {
    return Status::Error("track sequence options: max_frames must be -1 (all) or >= 0");
  }
  return Status::Ok();
}

void TrackSequenceSummary::Add(const TrackingResult& r, double frame_cpu_ms, double frame_wall_ms) {
  ++frames;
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
  full_frame_searches += r.full_frame_search ? 1 : 0;
  if (r.has_pose()) markers_used += r.markers_used();
  outlier_reports += static_cast<int64_t>(r.outlier_marker_ids.size());
  detect_ms.push_back(r.detect_ms);
  pose_ms.push_back(r.pose_ms);
  detect_and_pose_ms.push_back(r.detect_ms + r.pose_ms);
  cpu_ms.push_back(frame_cpu_ms);
  wall_ms.push_back(frame_wall_ms);
}

Status TrackSequence(const TrackSequenceOptions& options, Tracker* tracker, ImageSource* source,
                     const TrackedFrameFn& on_frame, TrackSequenceSummary* summary) {
  KERF_RETURN_IF_ERROR(options.Check());
  const Camera& camera = tracker->camera();
  const auto wall_start = std::chrono::steady_clock::now();
  Status status = Status::Ok();
  const BadFrameFn count_bad_frame = [&](const Status& why) {
    ++summary->bad_frames;
    options.on_bad_frame(why);
  };
  while (options.max_frames < 0 || summary->frames < options.max_frames) {
    Frame frame;
    bool end = false;
    status = options.on_bad_frame ? NextGoodFrame(source, &frame, &end, count_bad_frame)
                                  : source->Next(&frame, &end);
    if (!status.ok() || end) break;
    if (frame.image.cols != camera.width || frame.image.rows != camera.height) {
      status =
          Status::Error(options.input_name + ": frame " + std::to_string(frame.index) + " is " +
                        Size(frame.image.cols, frame.image.rows) + " but " +
                        options.calibration_name + " is for " + Size(camera.width, camera.height));
      if (!options.on_bad_frame) break;
      count_bad_frame(status);
      status = Status::Ok();
      continue;
    }
    if (!options.timestamps.empty()) {
      if (frame.index < 0 || frame.index >= static_cast<int64_t>(options.timestamps.size())) {
        status = Status::Error(options.timestamps_name + ": has " +
                               std::to_string(options.timestamps.size()) +
                               " lines but the input has more frames");
        break;
      }
      frame.timestamp = options.timestamps[frame.index];
    }
    const cv::Mat gray = ToGray8(frame.image);
    const double cpu_start = ThreadCpuMs();
    const auto frame_start = std::chrono::steady_clock::now();
    TrackingResult result;
    try {
      result = tracker->ProcessImage(gray, frame.timestamp);
    } catch (const std::exception& e) {  // the frame is lost, the sequence goes on
      result = TrackingResult{};
      result.state = TrackingState::kLost;
      result.message = std::string("tracking threw: ") + e.what();
    }
    const double wall_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - frame_start)
            .count();
    summary->Add(result, ThreadCpuMs() - cpu_start, wall_ms);
    if (on_frame) {
      status = on_frame(frame, result);
      if (!status.ok()) break;
    }
  }
  summary->wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  return status;
}

}  // namespace kerf
