// kerfd's configuration file (YAML; deploy/kerfd.yaml is the commented
// example). Parsing checks every field and names it in errors
// ("kerfd.yaml: tools[1].fps: must be > 0").
#pragma once

#include <string>
#include <vector>

#include "server/core/status.h"
#include "server/service/record_config.h"
#include "server/service/web_config.h"

namespace kerf::service {

struct ToolConfig {
  std::string tool_id;
  // orbit[:RADIUS_M] | tum:PATH | v4l2:/dev/videoN | synthetic:SCENE.json |
  // a video file | an image folder.
  std::string source;
  double fps = 30.0;        // pacing of replay/synthetic sources
  std::string calibration;  // OpenCV FileStorage YAML (image sources)
  std::string family = "stag-hd11";
  double tag_size = 0.020;   // metres
  std::string beam;          // beam tracked at start: "", "auto" or an id
  std::vector<int> markers;  // tags a pose-only source reports as seen
  int queue = 2;             // frames between capture and tracking
  int64_t frames = 0;        // pose-only sources: frames before "end" (0 = all)
  // Image folders / video files: decode every frame once at open and replay
  // from memory (benchmarks, demos: 1280x720 PNG decoding at 30 fps costs
  // more CPU than detection). Memory: frames x width x height x 3 bytes.
  bool preload = false;
};

struct KerfdConfig {
  std::string server_id = "kerfd";
  std::string log_level = "info";  // debug | info | notice | warning | error
  int domain = -1;                 // DDS domain; -1 = Cyclone's default
  std::string dds_config;          // Cyclone XML (becomes CYCLONEDDS_URI); "" = environment's
  bool ros2 = true;
  std::string store;  // store folder ("" = empty in-memory store)
  double status_period_s = 1.0;
  bool mapping_keypoints = true;  // hybrid ORB keypoints in live mapping
  // `scheduling:` (thread_priority.h): the tools' capture and processing
  // threads first (a negative nice needs CAP_SYS_NICE or RLIMIT_NICE; refused,
  // they stay at 0 and the log says so), mapping sessions and map finishing
  // below them as SCHED_BATCH; frames waiting for a live mapping session.
  int tool_nice = -5;
  int tool_realtime = 0;  // SCHED_RR priority of the tools' threads (0: off)
  int mapping_nice = 5;
  int mapping_queue = 64;
  std::vector<ToolConfig> tools;
  WebConfig web;  // `web:` (the workshop screen); off when the section is absent
  RecordConfig record;  // `record:` (kerfd records its session); off when absent
};

// Relative paths in the file (store, dds config, sources, calibrations) are
// resolved against the file's folder.
Status LoadKerfdConfig(const std::string& path, KerfdConfig* config);
Status ParseKerfdConfig(const std::string& yaml_text, const std::string& name,
                        const std::string& base_dir, KerfdConfig* config);

// The largest `fps` a tool may ask for (frames/s).
inline constexpr double kMaxToolFps = 1000.0;

// "rtsp://host/stream", "http://...": a URL (SCHEME://...), handed to the
// video backend as it is (never resolved as a path).
bool IsSourceUrl(const std::string& source);

// Syslog level number of a name ("info" -> 6); -1 for an unknown name.
int LogLevelFromName(const std::string& name);

}  // namespace kerf::service
