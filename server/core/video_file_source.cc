#include "server/core/video_file_source.h"

#include <cmath>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

namespace kerf {
namespace {

class VideoFileSource : public ImageSource {
 public:
  VideoFileSource(std::string path, cv::VideoCapture capture, double fps, int64_t count,
                  ImageSourceOptions options)
      : path_(std::move(path)),
        capture_(std::move(capture)),
        fps_(fps),
        count_(count),
        options_(std::move(options)) {}

  Status Next(Frame* frame, bool* end_of_stream) override {
    *end_of_stream = false;
    cv::Mat image;
    try {
      if (!capture_.read(image) || image.empty()) {
        *end_of_stream = true;
        return Status::Ok();
      }
    } catch (const cv::Exception& e) {
      return Status::Error(path_ + ": decoding frame " + std::to_string(next_) +
                           " failed: " + e.err);
    }
    if (options_.grayscale && image.channels() == 3) {
      cv::cvtColor(image, image, cv::COLOR_BGR2GRAY);
    } else if (!options_.grayscale && image.channels() == 1) {
      cv::cvtColor(image, image, cv::COLOR_GRAY2BGR);
    }
    frame->index = next_;
    frame->timestamp = options_.start_time + static_cast<double>(next_) / fps_;
    frame->image = std::move(image);
    frame->name.clear();
    ++next_;
    return Status::Ok();
  }

  std::string Description() const override {
    return "video " + path_ + " (" + (count_ >= 0 ? std::to_string(count_) : "?") + " frames, " +
           std::to_string(fps_) + " fps)";
  }
  int64_t FrameCount() const override { return count_; }

 private:
  std::string path_;
  cv::VideoCapture capture_;
  double fps_;
  int64_t count_;
  ImageSourceOptions options_;
  int64_t next_ = 0;
};

}  // namespace

Status OpenVideoFile(const std::string& path, const ImageSourceOptions& options,
                     std::unique_ptr<ImageSource>* source) {
  KERF_RETURN_IF_ERROR(options.Check().WithContext(path));
  cv::VideoCapture capture;
  try {
    // FFmpeg, then GStreamer; never CAP_ANY: it also probes cameras (gphoto2
    // scans USB, seconds per failed open, and leaks inside libgphoto2).
    if (!capture.open(path, cv::CAP_FFMPEG) && !capture.open(path, cv::CAP_GSTREAMER)) {
      return Status::Error(path + ": not a video file OpenCV can read");
    }
  } catch (const cv::Exception& e) {
    return Status::Error(path + ": cannot open video: " + e.err);
  }
  double fps = capture.get(cv::CAP_PROP_FPS);
  if (!(fps > 0.0) || !std::isfinite(fps) || fps > 10000.0) fps = options.fps;
  const double count = capture.get(cv::CAP_PROP_FRAME_COUNT);
  const int64_t frames = count > 0 && std::isfinite(count) ? static_cast<int64_t>(count) : -1;
  *source = std::make_unique<VideoFileSource>(path, std::move(capture), fps, frames, options);
  return Status::Ok();
}

}  // namespace kerf
