// The `record:` section of kerfd.yaml: kerfd records its own session (every
// DDS sample it writes, and the camera frames it tracked, which no client
// sees) into a ROS 2 bag (server/record, docs/formats.md). Plain data so the
// configuration parser (kerf_service) does not depend on the recorder.
#pragma once

#include <string>
#include <vector>

#include "server/core/status.h"

namespace kerf::service {

struct RecordConfig {
  bool enabled = false;  // the section is present
  // The folder holding the sessions (relative paths: from kerfd.yaml's folder).
  std::string path = "recordings";
  // The bag's folder name under `path`; "" = kerfd-YYYYmmdd-HHMMSS (UTC) at
  // start. An existing name gets -1, -2 ... appended: a bag is never overwritten.
  std::string session;
  // Camera frames of image tools: all of them (true), none (false), or the
  // tools listed (`images: [drill, saw]`).
  bool images = true;
  std::vector<std::string> image_tools;  // empty with images = every image tool
  std::string image_format = "jpeg";     // jpeg | png (lossless: re-tracks bit-exact)
  int jpeg_quality = 90;                 // 1..100
  double max_file_mb = 0.0;              // a new .db3 past this size (0 = never)
  double max_file_duration_s = 0.0;      // ... or after this long (0 = never)
  double queue_mb = 256.0;  // frames and messages waiting for the writer (raw frame size)

  // Errors name the key ("record.image_format: ...").
  Status Check() const;
};

}  // namespace kerf::service
