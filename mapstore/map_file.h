// The .kmap beam map file: a 32-byte header (magic, format version, payload
// length, CRC-32 of the payload, CRC-32 of the header) and a Protobuf payload
// (mapstore/proto/kerf_map.proto). Layout and versioning rules:
// docs/formats.md.
//
//   BeamMap map = ...;                       // from mapping or an import
//   KERF_RETURN_IF_ERROR(WriteMapFile("beam.kmap", map));
//   BeamMap loaded;
//   Status s = ReadMapFile("beam.kmap", &loaded);   // names the file on error
//
// Readers accept every minor version of their major (unknown fields are
// skipped) and refuse a newer major, a truncated file, a checksum mismatch and
// anything that is not a .kmap file, with a message that says which.
#pragma once

#include <cstdint>
#include <string>

#include "mapstore/beam_map.h"
#include "server/core/status.h"

namespace kerf {

// The format version this code writes. Bump the minor when adding fields,
// the major only when old readers would misread a file.
inline constexpr uint32_t kMapFormatMajor = 1;
inline constexpr uint32_t kMapFormatMinor = 1;  // 1.1: keypoint observations per keyframe
inline constexpr size_t kMapHeaderSize = 32;

// Writes atomically: temporary file in the same folder, fsync, rename, fsync
// of the folder. A crash leaves the previous file (if any) intact.
Status WriteMapFile(const std::string& path, const BeamMap& map);
// Reads and validates (checksums, version, field sizes, finite numbers).
Status ReadMapFile(const std::string& path, BeamMap* map);

// The same as bytes in memory (the store and its archives use these).
// `source` names the origin in error messages (a path, "archive entry x").
Status EncodeMap(const BeamMap& map, std::string* bytes);
Status DecodeMap(const std::string& bytes, const std::string& source, BeamMap* map);

// Checks what a reader relies on: a beam id, a family, tag_size > 0, finite
// poses and corners, unique marker ids, camera params matching the model.
Status ValidateBeamMap(const BeamMap& map);

}  // namespace kerf
