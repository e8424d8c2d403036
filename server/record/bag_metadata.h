// metadata.yaml of a rosbag2 bag: the `rosbag2_bagfile_information` map
// `ros2 bag info` reads (version 5, ROS 2 Humble's layout) plus Kerf's
// `kerf_recording:` counters (drops, write failures) beside it.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "server/core/status.h"
#include "server/record/bag_writer.h"

namespace kerf::record {

inline constexpr int kBagMetadataVersion = 5;

struct BagMetadata {
  int version = kBagMetadataVersion;
  std::string storage_identifier = "sqlite3";
  int64_t start_ns = 0;     // starting_time.nanoseconds_since_epoch
  int64_t duration_ns = 0;  // duration.nanoseconds
  uint64_t message_count = 0;
  struct Topic {
    BagTopicInfo info;
    uint64_t message_count = 0;
  };
  std::vector<Topic> topics;
  struct File {
    std::string path;  // relative to the bag folder
    int64_t start_ns = 0, duration_ns = 0;
    uint64_t message_count = 0;
  };
  std::vector<File> files;
  RecordingCounters counters;
};

std::string FormatBagMetadata(const BagMetadata& metadata);
// Errors name the file and the field.
Status ParseBagMetadata(const std::string& yaml_text, const std::string& name,
                        BagMetadata* metadata);

}  // namespace kerf::record
