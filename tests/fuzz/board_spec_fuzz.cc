// `kerf calibrate --board` specs (server/core/calibrate.h).
#include "server/core/calibrate.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  kerf::BoardSpec board;
  (void)kerf::ParseBoardSpec(kerf::fuzz::Bytes(data, size), &board);
  return 0;
}
