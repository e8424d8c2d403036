// Helpers shared by the fuzz targets (tests/fuzz/*_fuzz.cc). Each target
// defines LLVMFuzzerTestOneInput and links either libFuzzer (clang, the
// `fuzz` preset: coverage-guided) or mutation_driver.cc (any compiler, the
// default build: corpus replay plus random mutations for a bounded time, what
// `make test` runs). docs/fuzzing.md says how to run them longer.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

namespace kerf::fuzz {

inline std::string Bytes(const uint8_t* data, size_t size) {
  return std::string(reinterpret_cast<const char*>(data), size);
}

// The input as a file, for readers that take a path: one file per process
// (rewritten per input) under $TMPDIR.
inline std::string InputFile(const uint8_t* data, size_t size, const std::string& extension) {
  const char* tmp = std::getenv("TMPDIR");
  const std::string path = std::string(tmp && *tmp ? tmp : "/tmp") + "/kerf-fuzz-" +
                           std::to_string(::getpid()) + extension;
  std::ofstream(path, std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return path;
}

// An invariant the parser broke (accepted something it cannot stand behind):
// a finding, reported like a crash.
#define KERF_FUZZ_CHECK(condition, message)                                           \
  do {                                                                                \
    if (!(condition)) {                                                               \
      std::fprintf(stderr, "fuzz invariant broken: %s: %s\n", #condition, (message)); \
      std::abort();                                                                   \
    }                                                                                 \
  } while (0)

}  // namespace kerf::fuzz
