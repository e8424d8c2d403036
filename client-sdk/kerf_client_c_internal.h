// Internal to the C ABI's implementation (kerf_client_c*.cc).
#pragma once

#include <algorithm>
#include <cstring>
#include <memory>
#include <string>

#include "client-sdk/client.h"

struct kerf_client {
  std::unique_ptr<kerf::Client> client;
};

namespace kerf::client_c {

// NUL-terminated copy, truncated to len - 1 bytes.
inline void Copy(const std::string& s, char* out, size_t len) {
  if (!out || len == 0) return;
  const size_t n = std::min(len - 1, s.size());
  std::memcpy(out, s.data(), n);
  out[n] = '\0';
}

}  // namespace kerf::client_c
