#include "server/core/v4l2_support.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string_view>

#include "server/core/image_decode.h"

namespace kerf {
namespace {

bool IsMjpeg(uint32_t fourcc) { return fourcc == kFourccMjpg || fourcc == kFourccJpeg; }

bool Decodable(uint32_t fourcc, const std::string& preference) {
  if (preference == "mjpg") return IsMjpeg(fourcc);
  if (preference == "yuyv") return fourcc == kFourccYuyv;
  return IsMjpeg(fourcc) || fourcc == kFourccYuyv;
}

// Rates within half a frame per second count as equal (drivers report
// 29.97 for 30).
constexpr double kFpsSlack = 0.5;

}  // namespace

std::string FourccToString(uint32_t fourcc) {
  std::string s(4, ' ');
  for (int i = 0; i < 4; ++i) {
    const char c = static_cast<char>((fourcc >> (8 * i)) & 0xff);
    s[i] = (c >= 32 && c < 127) ? c : '?';
  }
  return s;
}

Status ChooseV4l2Mode(const std::vector<V4l2Mode>& offered, const V4l2Request& request,
                      size_t* chosen) {
  std::vector<size_t> usable;
  for (size_t i = 0; i < offered.size(); ++i) {
    if (offered[i].width > 0 && offered[i].height > 0 &&
        Decodable(offered[i].fourcc, request.pixel_format)) {
      usable.push_back(i);
    }
  }
  if (usable.empty()) {
    std::string list;
    for (const V4l2Mode& m : offered) {
      if (!list.empty()) list += ", ";
      list +=
          FourccToString(m.fourcc) + " " + std::to_string(m.width) + "x" + std::to_string(m.height);
    }
    return Status::Error(
        "no " +
        std::string(request.pixel_format == "auto" ? "MJPEG or YUYV" : request.pixel_format) +
        " mode offered (offered: " + (list.empty() ? "nothing" : list) + ")");
  }

  // 1. The size.
  auto area = [&](size_t i) { return int64_t{offered[i].width} * offered[i].height; };
  int width = 0, height = 0;
  auto pick_size = [&](size_t i) {
    width = offered[i].width;
    height = offered[i].height;
  };
  const bool size_requested = request.width > 0 && request.height > 0;
  bool found = false;
  if (size_requested) {
    for (size_t i : usable) {
      if (offered[i].width == request.width && offered[i].height == request.height) {
        pick_size(i);
        found = true;
        break;
      }
    }
    if (!found) {
      int64_t best = -1;
      for (size_t i : usable) {
        if (offered[i].width >= request.width && offered[i].height >= request.height &&
            (best < 0 || area(i) < best)) {
          best = area(i);
          pick_size(i);
          found = true;
        }
      }
    }
  }
  if (!found) {
    int64_t best = -1;
    for (size_t i : usable) {
      if (area(i) > best) {
        best = area(i);
        pick_size(i);
      }
    }
  }

  // 2 and 3. The rate, then the format.
  auto better = [&](size_t a, size_t b) {  // is mode a preferable to mode b?
    const double fa = offered[a].fps, fb = offered[b].fps;
    if (request.fps > 0.0) {
      const bool ma = fa >= request.fps - kFpsSlack, mb = fb >= request.fps - kFpsSlack;
      if (ma != mb) return ma;
      if (std::abs(fa - fb) > kFpsSlack) return ma ? fa < fb : fa > fb;
    } else if (std::abs(fa - fb) > kFpsSlack) {
      return fa > fb;
    }
    const bool ya = offered[a].fourcc == kFourccYuyv, yb = offered[b].fourcc == kFourccYuyv;
    if (ya != yb) return ya;
    return false;
  };
  bool have = false;
  size_t best = 0;
  for (size_t i : usable) {
    if (offered[i].width != width || offered[i].height != height) continue;
    if (!have || better(i, best)) {
      best = i;
      have = true;
    }
  }
  *chosen = best;
  return Status::Ok();
}

double V4l2MidExposureUnixTime(double driver_time, bool clock_monotonic, V4l2TimestampSource source,
                               double exposure, double readout, double monotonic_now,
                               double realtime_now) {
  double t;
  if (clock_monotonic) {
    t = driver_time + (realtime_now - monotonic_now);
  } else {
    t = realtime_now;
    source = V4l2TimestampSource::kEndOfFrame;
  }
  const double half_exposure = exposure >= 0.0 ? 0.5 * exposure : 0.0;
  if (source == V4l2TimestampSource::kStartOfExposure) return t + half_exposure;
  return t - readout - half_exposure;
}

Status DecodeV4l2Frame(uint32_t fourcc, int width, int height, int bytes_per_line,
                       const uint8_t* data, size_t size, bool grayscale, cv::Mat* image) {
  if (data == nullptr || size == 0) return Status::Error("empty frame buffer");
  if (width <= 0 || height <= 0) return Status::Error("invalid frame size");
  if (IsMjpeg(fourcc)) {
    // The JPEG header's size is checked before decoding: a corrupt frame
    // claiming a huge size must not allocate it.
    const std::string_view bytes(reinterpret_cast<const char*>(data), size);
    ImageHeader header;
    if (ReadImageHeader(bytes, &header).ok() &&
        (header.width != width || header.height != height)) {
      return Status::Error("MJPEG frame header claims " + std::to_string(header.width) + "x" +
                           std::to_string(header.height) + ", expected " + std::to_string(width) +
                           "x" + std::to_string(height));
    }
    cv::Mat decoded;
    KERF_RETURN_IF_ERROR(DecodeImage(
        bytes, "MJPEG frame", grayscale ? cv::IMREAD_GRAYSCALE : cv::IMREAD_COLOR, &decoded));
    if (decoded.cols != width || decoded.rows != height) {
      return Status::Error("MJPEG frame is " + std::to_string(decoded.cols) + "x" +
                           std::to_string(decoded.rows) + ", expected " + std::to_string(width) +
                           "x" + std::to_string(height));
    }
    *image = std::move(decoded);
    return Status::Ok();
  }
  if (fourcc == kFourccYuyv) {
    if (bytes_per_line < 2 * width) {
      return Status::Error("YUYV bytes_per_line " + std::to_string(bytes_per_line) +
                           " is less than 2 x width " + std::to_string(width));
    }
    if (size < static_cast<size_t>(bytes_per_line) * static_cast<size_t>(height)) {
      return Status::Error("YUYV frame has " + std::to_string(size) + " bytes, expected " +
                           std::to_string(static_cast<size_t>(bytes_per_line) * height));
    }
    const cv::Mat yuyv(height, width, CV_8UC2, const_cast<uint8_t*>(data),
                       static_cast<size_t>(bytes_per_line));
    cv::cvtColor(yuyv, *image, grayscale ? cv::COLOR_YUV2GRAY_YUYV : cv::COLOR_YUV2BGR_YUYV);
    return Status::Ok();
  }
  return Status::Error("pixel format " + FourccToString(fourcc) + " is not decoded by Kerf");
}

}  // namespace kerf
