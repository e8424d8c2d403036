// TSLAM marker maps (mapstore/tslam/tslam_markers.h, aruco_bc_markers YAML).
#include "mapstore/tslam/tslam_markers.h"

#include <cmath>
#include <set>

#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = kerf::fuzz::InputFile(data, size, ".yml");
  kerf::TslamMarkerMap map;
  if (!kerf::ReadTslamMarkers(path, 0.02, &map).ok()) return 0;
  KERF_FUZZ_CHECK(!map.markers.empty(), "accepted an empty marker list");
  std::set<int> ids;
  for (const kerf::TslamMarker& m : map.markers) {
    KERF_FUZZ_CHECK(m.id >= 0 && ids.insert(m.id).second, "negative or duplicate id");
    for (const auto& c : m.corners) KERF_FUZZ_CHECK(c.allFinite(), "non-finite corner");
  }
  return 0;
}
