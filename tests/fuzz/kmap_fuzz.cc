// .kmap maps (mapstore/map_file.h): a decoded map validates, writes, and
// reads back to the same map.
#include "mapstore/map_file.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  kerf::BeamMap map;
  if (!kerf::DecodeMap(kerf::fuzz::Bytes(data, size), "input", &map).ok()) return 0;
  KERF_FUZZ_CHECK(kerf::ValidateBeamMap(map).ok(), "decoded a map that does not validate");
  std::string bytes;
  const kerf::Status encoded = kerf::EncodeMap(map, &bytes);
  KERF_FUZZ_CHECK(encoded.ok(), encoded.message().c_str());
  kerf::BeamMap again;
  KERF_FUZZ_CHECK(kerf::DecodeMap(bytes, "re-encoded", &again).ok(), "cannot read back");
  KERF_FUZZ_CHECK(
      again.markers.size() == map.markers.size() && again.keyframes.size() == map.keyframes.size(),
      "round trip changed the map");
  return 0;
}
