#include "server/core/image_source.h"

#include <cctype>
#include <cmath>
#include <filesystem>
#include <map>
#include <mutex>
#include <utility>

#include "server/core/image_folder_source.h"
#include "server/core/v4l2_source.h"
#include "server/core/video_file_source.h"

namespace kerf {
namespace {

struct Registry {
  std::mutex mutex;
  std::map<std::string, ImageSourceFactory> factories;
};

Registry& GetRegistry() {
  static Registry registry;
  return registry;
}

bool IsValidScheme(const std::string& scheme) {
  if (scheme.size() < 2) return false;  // also keeps "C:" style paths out
  for (char c : scheme) {
    if (!(std::islower(static_cast<unsigned char>(c)) ||
          std::isdigit(static_cast<unsigned char>(c)) || c == '_' || c == '-')) {
      return false;
    }
  }
  return true;
}

class MemoryImageSource : public ImageSource {
 public:
  MemoryImageSource(std::shared_ptr<const std::vector<Frame>> frames, std::string description)
      : frames_(std::move(frames)), description_(std::move(description)) {}

  Status Next(Frame* frame, bool* end_of_stream) override {
    *end_of_stream = next_ >= frames_->size();
    if (!*end_of_stream) *frame = (*frames_)[next_++];  // cv::Mat: shared pixels
    return Status::Ok();
  }
  std::string Description() const override { return description_; }
  int64_t FrameCount() const override { return static_cast<int64_t>(frames_->size()); }

 private:
  std::shared_ptr<const std::vector<Frame>> frames_;
  std::string description_;
  size_t next_ = 0;
};

Status OpenUnbuffered(const std::string& uri, const ImageSourceOptions& options,
                      std::unique_ptr<ImageSource>* source);

}  // namespace

Status NextGoodFrame(ImageSource* source, Frame* frame, bool* end_of_stream,
                     const BadFrameFn& on_bad_frame) {
  while (true) {
    const Status s = source->Next(frame, end_of_stream);
    if (s.ok() || !source->SkippedBadFrame()) return s;
    if (on_bad_frame) on_bad_frame(s);
  }
}

Status ReadAllFrames(ImageSource* source, std::vector<Frame>* frames, int64_t max_frames,
                     const BadFrameFn& on_bad_frame) {
  frames->clear();
  while (true) {
    Frame frame;
    bool end = false;
    KERF_RETURN_IF_ERROR(on_bad_frame ? NextGoodFrame(source, &frame, &end, on_bad_frame)
                                      : source->Next(&frame, &end));
    if (end) return Status::Ok();
    if (static_cast<int64_t>(frames->size()) >= max_frames) {
      return Status::Error(source->Description() + ": more than " + std::to_string(max_frames) +
                           " frames, too many to hold in memory");
    }
    frames->push_back(std::move(frame));
  }
}

std::unique_ptr<ImageSource> MakeMemoryImageSource(std::shared_ptr<const std::vector<Frame>> frames,
                                                   std::string description) {
  return std::make_unique<MemoryImageSource>(std::move(frames), std::move(description));
}

Status ImageSourceOptions::Check() const {
  if (!(fps > 0.0) || !std::isfinite(fps)) return Status::Error("fps must be positive");
  if (!std::isfinite(start_time)) return Status::Error("start_time must be finite");
  if (width < 0 || height < 0) return Status::Error("width and height must not be negative");
  if ((width == 0) != (height == 0)) {
    return Status::Error("width and height must be given together");
  }
  if (!(camera_fps >= 0.0) || !std::isfinite(camera_fps)) {
    return Status::Error("camera_fps must be >= 0");
  }
  if (pixel_format != "auto" && pixel_format != "mjpg" && pixel_format != "yuyv") {
    return Status::Error("pixel_format must be auto, mjpg or yuyv, got '" + pixel_format + "'");
  }
  if (!std::isfinite(exposure)) return Status::Error("exposure must be finite");
  if (!(readout >= 0.0) || !std::isfinite(readout)) return Status::Error("readout must be >= 0");
  if (buffer_count < 2 || buffer_count > 32) {
    return Status::Error("buffer_count must be in [2, 32]");
  }
  if (!(timeout > 0.0) || !std::isfinite(timeout)) return Status::Error("timeout must be positive");
  return Status::Ok();
}

Status RegisterImageSourceScheme(const std::string& scheme, ImageSourceFactory factory) {
  if (!IsValidScheme(scheme)) {
    return Status::Error("image source scheme '" + scheme +
                         "' must be 2+ lower-case letters, digits, '_' or '-'");
  }
  if (scheme == "v4l2") return Status::Error("image source scheme 'v4l2' is built in");
  if (!factory) return Status::Error("image source scheme '" + scheme + "': empty factory");
  Registry& registry = GetRegistry();
  std::lock_guard<std::mutex> lock(registry.mutex);
  if (!registry.factories.emplace(scheme, std::move(factory)).second) {
    return Status::Error("image source scheme '" + scheme + "' is already registered");
  }
  return Status::Ok();
}

bool IsImageSourceSchemeRegistered(const std::string& scheme) {
  if (scheme == "v4l2") return true;
  Registry& registry = GetRegistry();
  std::lock_guard<std::mutex> lock(registry.mutex);
  return registry.factories.count(scheme) > 0;
}

Status OpenImageSource(const std::string& uri, const ImageSourceOptions& options,
                       std::unique_ptr<ImageSource>* source) {
  if (source == nullptr) return Status::Error(uri + ": no output given");
  KERF_RETURN_IF_ERROR(options.Check().WithContext(uri + ": image source options"));
  if (uri.empty()) return Status::Error("empty image source URI");
  if (!options.preload) return OpenUnbuffered(uri, options, source);
  if (uri.rfind("v4l2:", 0) == 0 || IsStreamUrl(uri)) {
    return Status::Error(
        uri + ": preload is for finite sources (folders, videos), not cameras or streams");
  }
  std::unique_ptr<ImageSource> unbuffered;
  KERF_RETURN_IF_ERROR(OpenUnbuffered(uri, options, &unbuffered));
  auto frames = std::make_shared<std::vector<Frame>>();
  KERF_RETURN_IF_ERROR(
      ReadAllFrames(unbuffered.get(), frames.get()).WithContext(uri + ": preload"));
  const std::string description =
      unbuffered->Description() + ", " + std::to_string(frames->size()) + " frames preloaded";
  *source = MakeMemoryImageSource(std::move(frames), description);
  return Status::Ok();
}

bool IsStreamUrl(const std::string& uri) {
  const size_t sep = uri.find("://");
  if (sep == std::string::npos || sep < 2) return false;
  for (size_t i = 0; i < sep; ++i) {
    const unsigned char c = static_cast<unsigned char>(uri[i]);
    if (!(std::isalnum(c) || c == '+' || c == '-' || c == '.')) return false;
  }
  return true;
}

namespace {

Status OpenUnbuffered(const std::string& uri, const ImageSourceOptions& options,
                      std::unique_ptr<ImageSource>* source) {
  if (IsStreamUrl(uri)) return OpenVideoStream(uri, options, source);
  const size_t colon = uri.find(':');
  if (colon != std::string::npos) {
    const std::string scheme = uri.substr(0, colon);
    const std::string rest = uri.substr(colon + 1);
    if (scheme == "v4l2") return OpenV4l2Camera(rest, options, source).WithContext(uri);
    if (IsValidScheme(scheme)) {
      ImageSourceFactory factory;
      {
        Registry& registry = GetRegistry();
        std::lock_guard<std::mutex> lock(registry.mutex);
        auto it = registry.factories.find(scheme);
        if (it != registry.factories.end()) factory = it->second;
      }
      if (factory) return factory(rest, options, source).WithContext(uri);
    }
  }

  std::error_code ec;
  const std::filesystem::path path(uri);
  if (std::filesystem::is_directory(path, ec) || uri.find_first_of("*?") != std::string::npos) {
    return OpenImageFolder(uri, options, source);
  }
  if (std::filesystem::is_regular_file(path, ec)) return OpenVideoFile(uri, options, source);
  std::string message = uri + ": no such file or folder";
  if (colon != std::string::npos && IsValidScheme(uri.substr(0, colon))) {
    message += ", and no image source scheme '" + uri.substr(0, colon) + "' is registered";
  }
  return Status::Error(message);
}

}  // namespace

bool NaturalLess(const std::string& a, const std::string& b) {
  size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    const bool da = std::isdigit(static_cast<unsigned char>(a[i]));
    const bool db = std::isdigit(static_cast<unsigned char>(b[j]));
    if (da && db) {
      size_t ie = i, je = j;
      while (ie < a.size() && std::isdigit(static_cast<unsigned char>(a[ie]))) ++ie;
      while (je < b.size() && std::isdigit(static_cast<unsigned char>(b[je]))) ++je;
      // Compare the numbers without leading zeros: by length, then digits.
      size_t is = i, js = j;
      while (is + 1 < ie && a[is] == '0') ++is;
      while (js + 1 < je && b[js] == '0') ++js;
      if (ie - is != je - js) return ie - is < je - js;
      const int cmp = a.compare(is, ie - is, b, js, je - js);
      if (cmp != 0) return cmp < 0;
      // Equal values: fewer leading zeros first, for a total order.
      if (ie - i != je - j) return ie - i < je - j;
      i = ie;
      j = je;
    } else {
      if (a[i] != b[j]) return a[i] < b[j];
      ++i;
      ++j;
    }
  }
  return a.size() - i < b.size() - j;
}

}  // namespace kerf
