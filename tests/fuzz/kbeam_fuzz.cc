// .kbeam store archives (mapstore/store/beam_archive.h), and the files
// `kerf maps import` checks inside them (every version's map and mesh).
#include "mapstore/map_file.h"
#include "mapstore/store/beam_archive.h"
#include "server/core/mesh_check.h"
#include "server/core/triangle_mesh.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::vector<kerf::ArchiveEntry> entries;
  if (!kerf::DecodeBeamArchive(kerf::fuzz::Bytes(data, size), "input", &entries).ok()) return 0;
  for (const kerf::ArchiveEntry& e : entries) {
    KERF_FUZZ_CHECK(!e.name.empty() && e.name[0] != '/' && e.name.find("..") == std::string::npos,
                    e.name.c_str());
    const auto ends_with = [&](const std::string& suffix) {
      return e.name.size() >= suffix.size() &&
             e.name.compare(e.name.size() - suffix.size(), suffix.size(), suffix) == 0;
    };
    if (ends_with("/map.kmap")) {
      kerf::BeamMap map;
      (void)kerf::DecodeMap(e.data, e.name, &map);
    } else if (ends_with("/mesh.ply")) {
      kerf::TriangleMesh mesh;
      if (kerf::ParsePly(e.data, e.name, &mesh).ok()) (void)kerf::ValidateBeamMesh(mesh);
    }
  }
  std::string bytes;
  KERF_FUZZ_CHECK(kerf::EncodeBeamArchive(entries, &bytes).ok(), "accepted but cannot write");
  std::vector<kerf::ArchiveEntry> again;
  KERF_FUZZ_CHECK(
      kerf::DecodeBeamArchive(bytes, "re-encoded", &again).ok() && again.size() == entries.size(),
      "round trip changed the archive");
  return 0;
}
