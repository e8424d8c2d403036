// Image sources: where frames come from (image folders, video files, V4L2
// cameras, and plug-in schemes such as the synthetic workshop).
//
//   std::unique_ptr<ImageSource> source;
//   KERF_RETURN_IF_ERROR(OpenImageSource("v4l2:/dev/video0", {}, &source));
//   Frame frame;
//   bool end = false;
//   while (source->Next(&frame, &end).ok() && !end) { ... }
//
// URIs:
//   DIR            every image (.png .jpg .jpeg .bmp .tif .tiff .pgm .ppm) in
//                  DIR, in natural order (frame2 before frame10)
//   DIR/*.jpg      the files matching a shell pattern (in the last component)
//   FILE           a video file read with OpenCV videoio
//   v4l2:/dev/videoN   a V4L2 camera (mmap streaming, MJPEG or YUYV)
//   SCHEME://...   a network stream (rtsp://, http://, udp://, ...) read with
//                  OpenCV videoio's FFmpeg backend, stamped on arrival
//   SCHEME:REST    a scheme registered with RegisterImageSourceScheme, e.g.
//                  synthetic:SCENE.json (registered by the synth library)
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "server/core/status.h"

namespace kerf {

struct Frame {
  int64_t index = 0;       // 0, 1, 2, ... in delivery order
  double timestamp = 0.0;  // Unix seconds, mid-exposure (see each source)
  cv::Mat image;           // BGR 8-bit (or 8-bit grey with `grayscale`)
  std::string name;        // file name for folder sources, else empty
};

struct ImageSourceOptions {
  // Frame rate assumed by folders (and by videos that do not say), frames/s:
  // frame i is stamped start_time + i / fps.
  double fps = 30.0;
  // Unix time of frame 0 for folders and videos, seconds.
  double start_time = 0.0;
  // Deliver 8-bit single-channel images instead of BGR.
  bool grayscale = false;
  // Decode every frame of a finite source (folder, video file, plug-in
  // schemes that end) when it is opened and serve them from memory, so a
  // replay at camera rate measures the pipeline, not PNG decoding (a
  // 1280x720 PNG costs about as much CPU as detecting its tags). Memory:
  // frames x width x height x 3 bytes (2.8 MB per 1280x720 BGR frame). Not
  // for V4L2 cameras (an error).
  bool preload = false;

  // ---- V4L2 only ----
  // Requested size, pixels; 0 takes the camera's largest.
  int width = 0;
  int height = 0;
  // Requested rate, frames/s; 0 takes the fastest at the chosen size.
  double camera_fps = 0.0;
  // "auto" (YUYV when it reaches the rate at the size, else MJPEG), "mjpg"
  // or "yuyv".
  std::string pixel_format = "auto";
  // Exposure time, seconds; < 0 reads it from the driver when exposure is
  // manual, and leaves timestamps at the driver's reference point otherwise.
  double exposure = -1.0;
  // Sensor readout time, seconds, for drivers stamping the end of the frame.
  double readout = 0.0;
  int buffer_count = 4;  // mmap buffers
  // Next() gives up after this long without a frame, seconds.
  double timeout = 2.0;

  // Names the offending field, e.g. "fps must be positive".
  Status Check() const;
};

class ImageSource {
 public:
  virtual ~ImageSource() = default;
  // Reads the next frame. At the end of a finite source returns OK with
  // *end_of_stream = true and leaves `frame` untouched. Errors (an unreadable
  // image, a camera that stopped) name the source and what failed.
  virtual Status Next(Frame* frame, bool* end_of_stream) = 0;
  // For logs: "folder DIR (120 images)", "v4l2:/dev/video0 1280x720 MJPG 30 fps".
  virtual std::string Description() const = 0;
  // Number of frames when known in advance, else -1.
  virtual int64_t FrameCount() const { return -1; }
  // True when the error of the last Next() concerned that one frame only (an
  // image file that is empty, corrupt or too large to decode, a video frame
  // that does not decode) and the source has moved past it: the next call
  // reads the following frame. Consumers count, log and skip such frames
  // (NextGoodFrame); any other error means the source itself failed.
  virtual bool SkippedBadFrame() const { return false; }
};

// Called with the error of each bad frame skipped (it names the file or the
// frame and what was wrong).
using BadFrameFn = std::function<void(const Status& error)>;

// Next(), going past bad frames (ImageSource::SkippedBadFrame): each is handed
// to `on_bad_frame`, then the following frame is read. Returns the errors of
// the source itself.
Status NextGoodFrame(ImageSource* source, Frame* frame, bool* end_of_stream,
                     const BadFrameFn& on_bad_frame);

// Creates a source for `rest` (the URI after "SCHEME:").
using ImageSourceFactory = std::function<Status(
    const std::string& rest, const ImageSourceOptions& options, std::unique_ptr<ImageSource>*)>;

// Makes OpenImageSource hand "SCHEME:..." URIs to `factory`. Schemes are
// lower-case letters, digits, '_' or '-', at least two characters; "v4l2" is
// built in. Registering a scheme twice is an error. Thread-safe.
Status RegisterImageSourceScheme(const std::string& scheme, ImageSourceFactory factory);
bool IsImageSourceSchemeRegistered(const std::string& scheme);

// Opens any source above. Errors name the URI.
Status OpenImageSource(const std::string& uri, const ImageSourceOptions& options,
                       std::unique_ptr<ImageSource>* source);

// Reads every frame of `source` to its end (at most `max_frames`; more is an
// error naming the source, so an endless source cannot exhaust memory). With
// `on_bad_frame`, bad frames are skipped and reported to it (NextGoodFrame);
// without, the first one is an error.
Status ReadAllFrames(ImageSource* source, std::vector<Frame>* frames, int64_t max_frames = 100000,
                     const BadFrameFn& on_bad_frame = nullptr);

// Serves `frames` (e.g. from ReadAllFrames) in order, then ends. The images
// are shared, not copied: consumers must not write into them. Several
// sources may share one vector (a replay reopened at its end decodes
// nothing again).
std::unique_ptr<ImageSource> MakeMemoryImageSource(std::shared_ptr<const std::vector<Frame>> frames,
                                                   std::string description);

// True for "SCHEME://..." (SCHEME: 2+ letters, digits, '+', '-', '.'): a
// stream URL, never a path.
bool IsStreamUrl(const std::string& uri);

// Natural-order comparison of file names: runs of digits compare as numbers.
bool NaturalLess(const std::string& a, const std::string& b);

}  // namespace kerf
