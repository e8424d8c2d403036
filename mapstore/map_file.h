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

#include <algorithm>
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

// Bounds of a valid map (docs/formats.md, "What a reader checks").
inline constexpr double kMaxMapTagSize = 1.0;     // metres
inline constexpr double kMaxMapExtent = 1000.0;   // metres from the beam origin
inline constexpr double kMaxObservedPixel = 1e5;  // |u|, |v| of an observed corner
// How far (metres) a marker's stored corners may lie from the corners its
// pose and the map's tag size give: 1 mm, or 5 % of the tag side if larger
// (TSLAM's corners are fitted per corner, ours are exactly the pose's).
inline double CornerPoseTolerance(double tag_size) { return std::max(0.001, 0.05 * tag_size); }

// Checks what a reader relies on, and that the map means something: a known
// marker family, 0 < tag_size <= 1 m, at least one marker, unique
// non-negative marker ids, rigid poses and corners within 1 km of the beam,
// each marker's corners agreeing with its pose (CornerPoseTolerance),
// observations of the map's own markers only, keypoint indices and ORB
// descriptors, camera params valid for the model. Errors name the field.
Status ValidateBeamMap(const BeamMap& map);

}  // namespace kerf
