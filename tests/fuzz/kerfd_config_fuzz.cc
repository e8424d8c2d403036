// kerfd.yaml (server/service/kerfd_config.h): an accepted configuration has
// bounded, finite values.
#include <cmath>

#include "server/service/kerfd_config.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  kerf::service::KerfdConfig config;
  if (!kerf::service::ParseKerfdConfig(kerf::fuzz::Bytes(data, size), "kerfd.yaml", "/base",
                                       &config)
           .ok()) {
    return 0;
  }
  KERF_FUZZ_CHECK(!config.tools.empty(), "accepted no tools");
  KERF_FUZZ_CHECK(std::isfinite(config.status_period_s) && config.status_period_s > 0, "period");
  for (const auto& t : config.tools) {
    KERF_FUZZ_CHECK(std::isfinite(t.fps) && t.fps >= 0 && t.fps <= kerf::service::kMaxToolFps,
                    "fps");
    KERF_FUZZ_CHECK(std::isfinite(t.tag_size) && t.tag_size > 0, "tag_size");
    for (int id : t.markers) KERF_FUZZ_CHECK(id >= 0, "negative marker id");
  }
  return 0;
}
