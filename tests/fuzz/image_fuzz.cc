// Image header + decode (server/core/image_decode.h): never a crash or an
// allocation beyond the limits, whatever the bytes claim.
#include <opencv2/imgcodecs.hpp>

#include "server/core/image_decode.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string bytes = kerf::fuzz::Bytes(data, size);
  // Small limits keep each run fast; the checks are the same at any limit.
  kerf::ImageLimits limits;
  limits.max_side = 2048;
  limits.max_pixels = 1 << 20;
  cv::Mat image;
  const kerf::Status s = kerf::DecodeImage(bytes, "input", cv::IMREAD_COLOR, &image, limits);
  if (s.ok()) {
    KERF_FUZZ_CHECK(!image.empty(), "decoded but empty");
    KERF_FUZZ_CHECK(image.cols <= limits.max_side && image.rows <= limits.max_side &&
                        int64_t{image.cols} * image.rows <= limits.max_pixels,
                    "decoded an image larger than the limits");
  } else {
    KERF_FUZZ_CHECK(image.empty(), "an error left pixels behind");
  }
  return 0;
}
