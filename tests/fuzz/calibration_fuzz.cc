// Calibration YAML (server/core/calibration_io.h, owned by calibration;
// this harness checks it never crashes, hangs or accepts an invalid camera).
#include "server/core/calibration_io.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  kerf::Camera camera;
  const kerf::Status s = kerf::ParseCalibration(kerf::fuzz::Bytes(data, size), "input", &camera);
  if (s.ok()) {
    std::string error;
    KERF_FUZZ_CHECK(camera.IsValid(&error), error.c_str());
    std::string text;
    KERF_FUZZ_CHECK(kerf::FormatCalibration(camera, &text).ok(), "accepted but cannot write");
  }
  return 0;
}
