// Video files (anything OpenCV videoio reads) as image sources.
#pragma once

#include <memory>
#include <string>

#include "server/core/image_source.h"

namespace kerf {

// Frame i is stamped start_time + i / fps, with the file's own frame rate
// when it has one (options.fps otherwise): container timestamps are not
// reliable across OpenCV backends, and files carry no exposure information.
Status OpenVideoFile(const std::string& path, const ImageSourceOptions& options,
                     std::unique_ptr<ImageSource>* source);

// A network stream ("rtsp://camera/stream", "http://..."), FFmpeg only, with
// bounded waits (kStreamTimeoutMs to open and per frame). Frames are stamped
// with the wall clock on arrival (Unix seconds): a live camera, not a replay.
inline constexpr int kStreamTimeoutMs = 5000;
Status OpenVideoStream(const std::string& url, const ImageSourceOptions& options,
                       std::unique_ptr<ImageSource>* source);

}  // namespace kerf
