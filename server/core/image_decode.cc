#include "server/core/image_decode.h"

#include <sys/stat.h>

#include <cctype>
#include <cerrno>
#include <cstring>
#include <new>
#include <opencv2/imgcodecs.hpp>

#include "server/core/atomic_file.h"

namespace kerf {
namespace {

using namespace std::literals;  // "MM\0*"sv keeps its NUL

// Byte readers over a buffer that may end anywhere: every read is checked.
class Bytes {
 public:
  explicit Bytes(std::string_view data) : data_(data) {}
  size_t size() const { return data_.size(); }
  bool Has(size_t offset, size_t n) const {
    return offset <= data_.size() && n <= data_.size() - offset;
  }
  uint8_t U8(size_t offset) const { return static_cast<uint8_t>(data_[offset]); }
  uint32_t Be(size_t offset, int n) const {
    uint32_t v = 0;
    for (int i = 0; i < n; ++i) v = (v << 8) | U8(offset + i);
    return v;
  }
  uint32_t Le(size_t offset, int n) const {
    uint32_t v = 0;
    for (int i = n - 1; i >= 0; --i) v = (v << 8) | U8(offset + i);
    return v;
  }
  bool StartsWith(size_t offset, std::string_view s) const {
    return Has(offset, s.size()) && data_.substr(offset, s.size()) == s;
  }

 private:
  std::string_view data_;
};

Status Truncated(const char* format) {
  return Status::Error(std::string("truncated ") + format + " header");
}

Status PngHeader(const Bytes& b, ImageHeader* h) {
  // Signature, then the IHDR chunk first: length, "IHDR", width, height (big-endian).
  if (!b.Has(0, 24)) return Truncated("PNG");
  if (!b.StartsWith(12, "IHDR")) return Status::Error("PNG without an IHDR chunk first");
  h->width = b.Be(16, 4);
  h->height = b.Be(20, 4);
  return Status::Ok();
}

bool IsJpegFrameMarker(uint8_t m) {
  // SOF0..SOF15 except DHT (C4), JPG (C8) and DAC (CC).
  return m >= 0xC0 && m <= 0xCF && m != 0xC4 && m != 0xC8 && m != 0xCC;
}

Status JpegHeader(const Bytes& b, ImageHeader* h) {
  // Segments after SOI: FF <marker> <big-endian length incl. itself> ...; the
  // frame header (SOFn) holds precision, height, width.
  size_t pos = 2;
  while (true) {
    if (!b.Has(pos, 2)) return Truncated("JPEG");
    if (b.U8(pos) != 0xFF) return Status::Error("JPEG: no marker at byte " + std::to_string(pos));
    const uint8_t marker = b.U8(pos + 1);
    if (marker == 0xFF) {  // fill byte
      ++pos;
      continue;
    }
    if (marker == 0x01 || (marker >= 0xD0 && marker <= 0xD8)) {  // no length
      pos += 2;
      continue;
    }
    if (marker == 0xD9 || marker == 0xDA) {
      return Status::Error("JPEG without a frame header before its scan data");
    }
    if (!b.Has(pos + 2, 2)) return Truncated("JPEG");
    const size_t length = b.Be(pos + 2, 2);
    if (length < 2) return Status::Error("JPEG: segment length < 2 at byte " + std::to_string(pos));
    if (IsJpegFrameMarker(marker)) {
      if (!b.Has(pos + 4, 5)) return Truncated("JPEG");
      h->height = b.Be(pos + 5, 2);
      h->width = b.Be(pos + 7, 2);
      return Status::Ok();
    }
    pos += 2 + length;
  }
}

Status BmpHeader(const Bytes& b, ImageHeader* h) {
  if (!b.Has(14, 4)) return Truncated("BMP");
  const uint32_t info_size = b.Le(14, 4);
  if (info_size == 12) {  // OS/2 BITMAPCOREHEADER: 16-bit sizes
    if (!b.Has(18, 4)) return Truncated("BMP");
    h->width = b.Le(18, 2);
    h->height = b.Le(20, 2);
    return Status::Ok();
  }
  if (!b.Has(18, 8)) return Truncated("BMP");
  // Signed 32-bit; a negative height means top-down rows.
  h->width = static_cast<int32_t>(b.Le(18, 4));
  h->height = static_cast<int32_t>(b.Le(22, 4));
  if (h->height < 0) h->height = -h->height;
  return Status::Ok();
}

Status TiffHeader(const Bytes& b, ImageHeader* h) {
  const bool little = b.StartsWith(0, "II");
  auto get = [&](size_t offset, int n) { return little ? b.Le(offset, n) : b.Be(offset, n); };
  if (!b.Has(0, 8)) return Truncated("TIFF");
  if (get(2, 2) == 43) return Status::Error("BigTIFF is not supported");
  const size_t ifd = get(4, 4);
  if (!b.Has(ifd, 2)) return Truncated("TIFF");
  const size_t entries = get(ifd, 2);
  if (!b.Has(ifd + 2, 12 * entries)) return Truncated("TIFF");
  int64_t tile_width = 0, tile_length = 0;
  for (size_t i = 0; i < entries; ++i) {
    const size_t e = ifd + 2 + 12 * i;
    const uint32_t tag = get(e, 2), type = get(e + 2, 2);
    // SHORT (3) values sit in the first two bytes of the value field.
    const int64_t value = type == 3 ? get(e + 8, 2) : type == 4 ? get(e + 8, 4) : -1;
    if (tag == 256) h->width = value;
    if (tag == 257) h->height = value;
    if (tag == 322) tile_width = value;
    if (tag == 323) tile_length = value;
  }
  if (h->width <= 0 || h->height <= 0) {
    return Status::Error("TIFF without a valid ImageWidth/ImageLength in its first directory");
  }
  // The decoder allocates one tile too: a tile larger than the image is as
  // much of a bomb as a large image.
  if (tile_width > h->width || tile_length > h->height) {
    return Status::Error("TIFF tile " + std::to_string(tile_width) + "x" +
                         std::to_string(tile_length) + " is larger than the image");
  }
  return Status::Ok();
}

Status PnmHeader(const Bytes& b, ImageHeader* h) {
  // "P<n>", then width and height as decimal text, with whitespace and
  // '#' comments between the fields.
  size_t pos = 2;
  int64_t fields[2] = {0, 0};
  for (int64_t& field : fields) {
    while (true) {
      if (!b.Has(pos, 1)) return Truncated("PNM");
      const char c = static_cast<char>(b.U8(pos));
      if (c == '#') {
        while (b.Has(pos, 1) && b.U8(pos) != '\n') ++pos;
      } else if (std::isspace(static_cast<unsigned char>(c))) {
        ++pos;
      } else {
        break;
      }
    }
    if (!std::isdigit(b.U8(pos))) return Status::Error("PNM: size is not a number");
    while (b.Has(pos, 1) && std::isdigit(b.U8(pos))) {
      field = field * 10 + (b.U8(pos) - '0');
      if (field > (int64_t{1} << 40)) return Status::Error("PNM: size out of range");
      ++pos;
    }
  }
  h->width = fields[0];
  h->height = fields[1];
  return Status::Ok();
}

Status WebpHeader(const Bytes& b, ImageHeader* h) {
  if (!b.Has(12, 4)) return Truncated("WebP");
  if (b.StartsWith(12, "VP8 ")) {  // lossy: frame tag, start code, 14-bit sizes
    if (!b.Has(26, 4)) return Truncated("WebP");
    h->width = b.Le(26, 2) & 0x3FFF;
    h->height = b.Le(28, 2) & 0x3FFF;
  } else if (b.StartsWith(12, "VP8L")) {  // lossless: 0x2F, then 14 + 14 bits (minus one)
    if (!b.Has(21, 4)) return Truncated("WebP");
    const uint32_t bits = b.Le(21, 4);
    h->width = (bits & 0x3FFF) + 1;
    h->height = ((bits >> 14) & 0x3FFF) + 1;
  } else if (b.StartsWith(12, "VP8X")) {  // extended: 24-bit canvas size (minus one)
    if (!b.Has(24, 6)) return Truncated("WebP");
    h->width = b.Le(24, 3) + 1;
    h->height = b.Le(27, 3) + 1;
  } else {
    return Status::Error("WebP with an unknown first chunk");
  }
  return Status::Ok();
}

Status FileTooLarge(const std::string& name, int64_t bytes, const ImageLimits& limits) {
  return Status::Error(name + ": " + std::to_string(bytes) +
                       " bytes, more than Kerf's image file limit of " +
                       std::to_string(limits.max_file_bytes));
}

}  // namespace

Status ImageLimits::Check() const {
  if (max_side < 1) return Status::Error("max_side must be >= 1");
  if (max_pixels < 1) return Status::Error("max_pixels must be >= 1");
  if (max_file_bytes < 1) return Status::Error("max_file_bytes must be >= 1");
  return Status::Ok();
}

Status ReadImageHeader(std::string_view bytes, ImageHeader* header) {
  const Bytes b(bytes);
  *header = ImageHeader{};
  Status s;
  if (b.StartsWith(0, "\x89PNG\r\n\x1a\n")) {
    header->format = "PNG";
    s = PngHeader(b, header);
  } else if (b.StartsWith(0, "\xFF\xD8")) {
    header->format = "JPEG";
    s = JpegHeader(b, header);
  } else if (b.StartsWith(0, "BM")) {
    header->format = "BMP";
    s = BmpHeader(b, header);
  } else if (b.StartsWith(0, "II*\0"sv) || b.StartsWith(0, "MM\0*"sv) ||
             b.StartsWith(0, "II+\0"sv) || b.StartsWith(0, "MM\0+"sv)) {
    header->format = "TIFF";
    s = TiffHeader(b, header);
  } else if (b.Has(0, 2) && b.U8(0) == 'P' && b.U8(1) >= '1' && b.U8(1) <= '6') {
    header->format = "PNM";
    s = PnmHeader(b, header);
  } else if (b.StartsWith(0, "RIFF") && b.StartsWith(8, "WEBP")) {
    header->format = "WebP";
    s = WebpHeader(b, header);
  } else if (bytes.empty()) {
    return Status::Error("empty file");
  } else {
    return Status::Error(
        "not an image Kerf reads (PNG, JPEG, BMP, TIFF, PGM/PPM/PBM or WebP, by signature)");
  }
  return s.WithContext(header->format);
}

Status CheckImageSize(const ImageHeader& h, const ImageLimits& limits) {
  const std::string claimed =
      h.format + " header claims " + std::to_string(h.width) + "x" + std::to_string(h.height);
  if (h.width <= 0 || h.height <= 0) return Status::Error(claimed + " pixels: not an image size");
  if (h.width > limits.max_side || h.height > limits.max_side) {
    return Status::Error(claimed + " pixels: larger than Kerf's limit of " +
                         std::to_string(limits.max_side) + " pixels per side");
  }
  if (h.width * h.height > limits.max_pixels) {
    return Status::Error(claimed + " pixels: more than Kerf's limit of " +
                         std::to_string(limits.max_pixels) + " pixels");
  }
  return Status::Ok();
}

Status DecodeImage(std::string_view bytes, const std::string& name, int flags, cv::Mat* image,
                   const ImageLimits& limits) {
  image->release();
  if (static_cast<int64_t>(bytes.size()) > limits.max_file_bytes) {
    return FileTooLarge(name, static_cast<int64_t>(bytes.size()), limits);
  }
  ImageHeader header;
  KERF_RETURN_IF_ERROR(ReadImageHeader(bytes, &header).WithContext(name));
  KERF_RETURN_IF_ERROR(CheckImageSize(header, limits).WithContext(name));
  try {
    const cv::Mat buffer(1, static_cast<int>(bytes.size()), CV_8U, const_cast<char*>(bytes.data()));
    *image = cv::imdecode(buffer, flags);
  } catch (const cv::Exception& e) {
    return Status::Error(name + ": " + header.format + " does not decode: " + e.err);
  } catch (const std::bad_alloc&) {
    return Status::Error(name + ": out of memory decoding a " + std::to_string(header.width) + "x" +
                         std::to_string(header.height) + " " + header.format);
  }
  if (image->empty()) {
    return Status::Error(name + ": " + header.format + " (" + std::to_string(header.width) + "x" +
                         std::to_string(header.height) +
                         ") does not decode (corrupt or truncated)");
  }
  return Status::Ok();
}

Status ReadImageFile(const std::string& path, int flags, cv::Mat* image,
                     const ImageLimits& limits) {
  image->release();
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    return Status::Error(path + ": cannot read image: " + std::strerror(errno));
  }
  if (st.st_size == 0) return Status::Error(path + ": empty file (0 bytes), not an image");
  if (st.st_size > limits.max_file_bytes) return FileTooLarge(path, st.st_size, limits);
  std::string bytes;
  KERF_RETURN_IF_ERROR(ReadFileToString(path, &bytes, static_cast<size_t>(limits.max_file_bytes)));
  return DecodeImage(bytes, path, flags, image, limits);
}

}  // namespace kerf
