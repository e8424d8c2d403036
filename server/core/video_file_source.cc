#include "server/core/video_file_source.h"

#include <chrono>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "server/core/image_decode.h"

namespace kerf {
namespace {

class VideoFileSource : public ImageSource {
 public:
  VideoFileSource(std::string path, cv::VideoCapture capture, double fps, int64_t count,
                  ImageSourceOptions options, bool live = false)
      : path_(std::move(path)),
        capture_(std::move(capture)),
        fps_(fps),
        count_(count),
        options_(std::move(options)),
        live_(live) {}

  Status Next(Frame* frame, bool* end_of_stream) override {
    *end_of_stream = false;
    skipped_bad_frame_ = false;
    cv::Mat image;
    try {
      if (!capture_.read(image) || image.empty()) {
        *end_of_stream = true;
        return Status::Ok();
      }
    } catch (const cv::Exception& e) {
      // A frame that does not decode is skipped (the demuxer has moved on);
      // a run of them means the file or the decoder is broken.
      const int64_t frame = next_++;
      skipped_bad_frame_ = ++consecutive_failures_ < kMaxConsecutiveBadFrames;
      return Status::Error(path_ + ": decoding frame " + std::to_string(frame) +
                           " failed: " + e.err);
    }
    consecutive_failures_ = 0;
    if (options_.grayscale && image.channels() == 3) {
      cv::cvtColor(image, image, cv::COLOR_BGR2GRAY);
    } else if (!options_.grayscale && image.channels() == 1) {
      cv::cvtColor(image, image, cv::COLOR_GRAY2BGR);
    }
    frame->index = next_;
    frame->timestamp =
        live_ ? std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch())
                    .count()
              : options_.start_time + static_cast<double>(next_) / fps_;
    frame->image = std::move(image);
    frame->name.clear();
    ++next_;
    return Status::Ok();
  }

  std::string Description() const override {
    if (live_) return "stream " + path_;
    return "video " + path_ + " (" + (count_ >= 0 ? std::to_string(count_) : "?") + " frames, " +
           std::to_string(fps_) + " fps)";
  }
  int64_t FrameCount() const override { return count_; }
  bool SkippedBadFrame() const override { return skipped_bad_frame_; }

 private:
  static constexpr int kMaxConsecutiveBadFrames = 30;
  std::string path_;
  cv::VideoCapture capture_;
  double fps_;
  int64_t count_;
  ImageSourceOptions options_;
  int64_t next_ = 0;
  bool live_;
  int consecutive_failures_ = 0;
  bool skipped_bad_frame_ = false;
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
  // The container's frame size, against the same limits as image files (the
  // decoder allocates frames of that size).
  ImageHeader header;
  header.format = "video";
  header.width = static_cast<int64_t>(capture.get(cv::CAP_PROP_FRAME_WIDTH));
  header.height = static_cast<int64_t>(capture.get(cv::CAP_PROP_FRAME_HEIGHT));
  if (header.width != 0 || header.height != 0) {
    KERF_RETURN_IF_ERROR(CheckImageSize(header, ImageLimits{}).WithContext(path));
  }
  double fps = capture.get(cv::CAP_PROP_FPS);
  if (!(fps > 0.0) || !std::isfinite(fps) || fps > 10000.0) fps = options.fps;
  const double count = capture.get(cv::CAP_PROP_FRAME_COUNT);
  const int64_t frames = count > 0 && std::isfinite(count) ? static_cast<int64_t>(count) : -1;
  *source = std::make_unique<VideoFileSource>(path, std::move(capture), fps, frames, options);
  return Status::Ok();
}

Status OpenVideoStream(const std::string& url, const ImageSourceOptions& options,
                       std::unique_ptr<ImageSource>* source) {
  KERF_RETURN_IF_ERROR(options.Check().WithContext(url));
  cv::VideoCapture capture;
  try {
    const std::vector<int> params = {cv::CAP_PROP_OPEN_TIMEOUT_MSEC, kStreamTimeoutMs,
                                     cv::CAP_PROP_READ_TIMEOUT_MSEC, kStreamTimeoutMs};
    if (!capture.open(url, cv::CAP_FFMPEG, params)) {
      return Status::Error(url +
                           ": cannot open the stream (FFmpeg; unreachable, refused or "
                           "not a video stream)");
    }
  } catch (const cv::Exception& e) {
    return Status::Error(url + ": cannot open the stream: " + e.err);
  }
  double fps = capture.get(cv::CAP_PROP_FPS);
  if (!(fps > 0.0) || !std::isfinite(fps) || fps > 10000.0) fps = options.fps;
  *source = std::make_unique<VideoFileSource>(url, std::move(capture), fps, -1, options,
                                              /*live=*/true);
  return Status::Ok();
}

}  // namespace kerf
