#include "tools/kerf/version_text.h"

#include "kerf_version.h"
#include "mapstore/map_file.h"

namespace kerf::cli {

static_assert(kMapFormatMajor == KERF_MAP_FORMAT_MAJOR && kMapFormatMinor == KERF_MAP_FORMAT_MINOR,
              "cmake/KerfVersion.cmake reads the map format from mapstore/map_file.h");

std::string VersionText() {
  return std::string("kerf ") + KERF_RELEASE_VERSION + "\nprotocol (kerf.idl) " +
         std::to_string(KERF_PROTOCOL_VERSION) + ", map format (.kmap) " +
         std::to_string(kMapFormatMajor) + "." + std::to_string(kMapFormatMinor) +
         ", client library " + KERF_CLIENT_SONAME + "\n";
}

}  // namespace kerf::cli
