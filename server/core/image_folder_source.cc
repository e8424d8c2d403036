#include "server/core/image_folder_source.h"

#include <fnmatch.h>

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>

#include "server/core/image_decode.h"

namespace kerf {
namespace {

namespace fs = std::filesystem;

bool HasImageExtension(const fs::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  static const char* kExtensions[] = {".png",  ".jpg", ".jpeg", ".bmp", ".tif",
                                      ".tiff", ".pgm", ".ppm",  ".webp"};
  return std::any_of(std::begin(kExtensions), std::end(kExtensions),
                     [&](const char* e) { return ext == e; });
}

class ImageFolderSource : public ImageSource {
 public:
  ImageFolderSource(std::string uri, std::vector<std::string> files, ImageSourceOptions options)
      : uri_(std::move(uri)), files_(std::move(files)), options_(std::move(options)) {}

  Status Next(Frame* frame, bool* end_of_stream) override {
    *end_of_stream = false;
    if (next_ >= files_.size()) {
      *end_of_stream = true;
      return Status::Ok();
    }
    const std::string& file = files_[next_];
    cv::Mat image;
    const Status decoded =
        ReadImageFile(file, options_.grayscale ? cv::IMREAD_GRAYSCALE : cv::IMREAD_COLOR, &image);
    skipped_bad_frame_ = !decoded.ok();
    if (!decoded.ok()) {
      // One bad file costs one frame: the next call reads the file after it.
      ++next_;
      return decoded.WithContext("frame " + std::to_string(next_ - 1));
    }
    frame->index = static_cast<int64_t>(next_);
    frame->timestamp = options_.start_time + static_cast<double>(next_) / options_.fps;
    frame->image = std::move(image);
    frame->name = fs::path(file).filename().string();
    ++next_;
    return Status::Ok();
  }

  std::string Description() const override {
    return "folder " + uri_ + " (" + std::to_string(files_.size()) + " images)";
  }
  int64_t FrameCount() const override { return static_cast<int64_t>(files_.size()); }
  bool SkippedBadFrame() const override { return skipped_bad_frame_; }

 private:
  std::string uri_;
  std::vector<std::string> files_;
  ImageSourceOptions options_;
  size_t next_ = 0;
  bool skipped_bad_frame_ = false;
};

}  // namespace

Status ListImageFiles(const std::string& folder_or_pattern, std::vector<std::string>* files) {
  files->clear();
  std::error_code ec;
  fs::path folder(folder_or_pattern);
  std::string pattern;
  if (!fs::is_directory(folder, ec)) {
    pattern = folder.filename().string();
    folder = folder.parent_path();
    if (folder.empty()) folder = ".";
    if (pattern.find_first_of("*?[") == std::string::npos) {
      return Status::Error(folder_or_pattern + ": not a folder or a file pattern");
    }
    if (fs::path(folder).string().find_first_of("*?[") != std::string::npos) {
      return Status::Error(folder_or_pattern + ": wildcards are only supported in the file name");
    }
    if (!fs::is_directory(folder, ec)) {
      return Status::Error(folder_or_pattern + ": no such folder " + folder.string());
    }
  }
  fs::directory_iterator it(folder, ec);
  if (ec) return Status::Error(folder.string() + ": cannot list folder: " + ec.message());
  for (const fs::directory_entry& entry : it) {
    if (!entry.is_regular_file(ec)) continue;
    const std::string name = entry.path().filename().string();
    const bool match = pattern.empty() ? HasImageExtension(entry.path())
                                       : ::fnmatch(pattern.c_str(), name.c_str(), FNM_PERIOD) == 0;
    if (match) files->push_back(entry.path().string());
  }
  std::sort(files->begin(), files->end(), [](const std::string& a, const std::string& b) {
    return NaturalLess(fs::path(a).filename().string(), fs::path(b).filename().string());
  });
  if (files->empty()) {
    return Status::Error(folder_or_pattern + (pattern.empty() ? ": no image files in folder"
                                                              : ": no files match the pattern"));
  }
  return Status::Ok();
}

Status OpenImageFolder(const std::string& folder_or_pattern, const ImageSourceOptions& options,
                       std::unique_ptr<ImageSource>* source) {
  KERF_RETURN_IF_ERROR(options.Check().WithContext(folder_or_pattern));
  std::vector<std::string> files;
  KERF_RETURN_IF_ERROR(ListImageFiles(folder_or_pattern, &files));
  *source = std::make_unique<ImageFolderSource>(folder_or_pattern, std::move(files), options);
  return Status::Ok();
}

}  // namespace kerf
