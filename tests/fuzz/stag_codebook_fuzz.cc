// STag codebook files (`--stag-codebook PATH`, server/markers/stag_codebook.h).
#include "server/markers/stag_codebook.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = kerf::fuzz::InputFile(data, size, ".txt");
  kerf::StagCodebook codebook;
  (void)kerf::ReadStagCodebookFile(path, 11, &codebook);
  return 0;
}
