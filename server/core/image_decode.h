// Image files and buffers decoded with OpenCV behind a size check: the width
// and height are read from the file's own header first, and an image whose
// header claims absurd dimensions is refused before a single pixel buffer is
// allocated (a ~100-byte PNG can claim 60000 x 60000 pixels: 10 GB of BGR,
// and OpenCV's own limit answers with an exception that used to abort
// kerfd). Every OpenCV call is exception-safe: a file that does not decode is
// an error naming the file, never an abort.
//
// Formats: those Kerf's image folders take (PNG, JPEG, BMP, TIFF, PGM/PPM/PBM,
// WebP), recognised by their signature, not by the file name's extension
// (OpenCV decodes by signature too). Anything else OpenCV might read (EXR,
// HDR, JPEG 2000, PAM, ...) is refused: Kerf cannot check its size.
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <string_view>

#include "server/core/status.h"

namespace kerf {

// The largest image Kerf decodes. The defaults take every camera and still
// camera a workshop uses (8K video is 33 MP, a 61 MP still is 9504 x 6336)
// and cap one decoded BGR frame at 192 MB.
struct ImageLimits {
  int64_t max_side = 16384;            // width and height each, pixels
  int64_t max_pixels = 64'000'000;     // width x height
  int64_t max_file_bytes = 512 << 20;  // the encoded file

  Status Check() const;
};

struct ImageHeader {
  std::string format;  // "PNG", "JPEG", "BMP", "TIFF", "PNM", "WebP"
  int64_t width = 0;
  int64_t height = 0;
};

// The format and dimensions from the first bytes of an encoded image. Errors:
// too short, an unknown signature, a header without dimensions.
Status ReadImageHeader(std::string_view bytes, ImageHeader* header);

// Checks `header` against `limits`; the error says the claimed size and the
// limit.
Status CheckImageSize(const ImageHeader& header, const ImageLimits& limits);

// Decodes an encoded image (cv::imdecode flags: cv::IMREAD_COLOR,
// cv::IMREAD_GRAYSCALE, ...) after ReadImageHeader + CheckImageSize. `name`
// (a file name, "MJPEG frame") starts every error message.
Status DecodeImage(std::string_view bytes, const std::string& name, int flags, cv::Mat* image,
                   const ImageLimits& limits = {});

// Reads and decodes an image file: DecodeImage over the file's bytes. An
// empty file, a missing one and one larger than limits.max_file_bytes are
// errors naming the path.
Status ReadImageFile(const std::string& path, int flags, cv::Mat* image,
                     const ImageLimits& limits = {});

}  // namespace kerf
