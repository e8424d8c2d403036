// Value types the store's queries return (mapstore/store/map_store.h).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace kerf {

// One stored version of a beam's map: the catalogue row, mirrored in the
// version folder's meta.json.
struct VersionInfo {
  std::string beam_id;
  int version = 0;           // 1, 2, ... per beam, never reused
  int64_t created_unix = 0;  // seconds, when the version was added
  std::string tool;          // who made it (e.g. "kerf map", "kerfd", "import")
  std::string camera;        // camera or calibration it was mapped with
  std::string software_version;
  int parent_version = 0;  // the beam's current version when this one was added; 0: none
  std::string note;
  std::string family;     // marker family of the map
  double tag_size = 0.0;  // metres
  int num_markers = 0;
  int num_keyframes = 0;
  bool has_mesh = false;
  bool has_report = false;
  // Corner reprojection RMS of the map after its global BA, pixels; < 0: not
  // measured. In meta.json only (the catalogue has no column for it).
  double residual_rms_px = -1.0;
};

struct BeamInfo {
  std::string beam_id;
  int current_version = 0;
  int num_versions = 0;
  int64_t created_unix = 0;  // first version
  int64_t updated_unix = 0;  // last add or set-current
  // Of the current version:
  std::string family;
  double tag_size = 0.0;
  int num_markers = 0;
  bool has_mesh = false;
};

// A tag id owned by a beam's current version.
struct TagOwner {
  std::string family;
  int tag_id = -1;
  std::string beam_id;
  int version = 0;
};

// A beam that owns some of the queried ids, best first (automatic beam
// identification: a camera sees ids, the store says which beam they are on).
struct BeamCandidate {
  std::string beam_id;
  int version = 0;
  int matched_ids = 0;  // how many of the queried ids this beam owns
};

// An id that the current versions of two or more beams both use.
struct TagConflict {
  std::string family;
  int tag_id = -1;
  std::vector<std::string> beams;  // sorted
};

}  // namespace kerf
