// What `kerf --version` prints: the release and the versions tied to it.
#pragma once

#include <string>

namespace kerf::cli {

// "kerf 0.2.0\nprotocol (kerf.idl) 2, map format (.kmap) 1.1, client library
// libkerf_client.so.0.2\n"
std::string VersionText();

}  // namespace kerf::cli
