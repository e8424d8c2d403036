// TUM trajectories (server/core/tum_trajectory.h): poses and kerfd's `tum:`.
#include <cmath>

#include "server/core/tum_trajectory.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = kerf::fuzz::InputFile(data, size, ".tum");
  std::vector<kerf::TumPose> poses;
  if (!kerf::ReadTumTrajectory(path, &poses).ok()) return 0;
  for (const kerf::TumPose& p : poses) {
    KERF_FUZZ_CHECK(std::isfinite(p.timestamp) && p.T.matrix().allFinite(), "non-finite pose");
  }
  return 0;
}
