#include "server/record/bag_metadata.h"

#include <yaml-cpp/yaml.h>

namespace kerf::record {

std::string FormatBagMetadata(const BagMetadata& m) {
  YAML::Emitter out;
  out << YAML::BeginMap << YAML::Key << "rosbag2_bagfile_information" << YAML::Value
      << YAML::BeginMap;
  out << YAML::Key << "version" << YAML::Value << m.version;
  out << YAML::Key << "storage_identifier" << YAML::Value << m.storage_identifier;
  out << YAML::Key << "duration" << YAML::Value << YAML::BeginMap << YAML::Key << "nanoseconds"
      << YAML::Value << m.duration_ns << YAML::EndMap;
  out << YAML::Key << "starting_time" << YAML::Value << YAML::BeginMap << YAML::Key
      << "nanoseconds_since_epoch" << YAML::Value << m.start_ns << YAML::EndMap;
  out << YAML::Key << "message_count" << YAML::Value << m.message_count;
  out << YAML::Key << "topics_with_message_count" << YAML::Value << YAML::BeginSeq;
  for (const BagMetadata::Topic& t : m.topics) {
    out << YAML::BeginMap << YAML::Key << "topic_metadata" << YAML::Value << YAML::BeginMap;
    out << YAML::Key << "name" << YAML::Value << t.info.name;
    out << YAML::Key << "type" << YAML::Value << t.info.type;
    out << YAML::Key << "serialization_format" << YAML::Value << t.info.serialization_format;
    out << YAML::Key << "offered_qos_profiles" << YAML::Value << YAML::DoubleQuoted
        << t.info.offered_qos_profiles;
    out << YAML::EndMap << YAML::Key << "message_count" << YAML::Value << t.message_count
        << YAML::EndMap;
  }
  out << YAML::EndSeq;
  out << YAML::Key << "compression_format" << YAML::Value << YAML::DoubleQuoted << "";
  out << YAML::Key << "compression_mode" << YAML::Value << YAML::DoubleQuoted << "";
  out << YAML::Key << "relative_file_paths" << YAML::Value << YAML::BeginSeq;
  for (const BagMetadata::File& f : m.files) out << f.path;
  out << YAML::EndSeq;
  out << YAML::Key << "files" << YAML::Value << YAML::BeginSeq;
  for (const BagMetadata::File& f : m.files) {
    out << YAML::BeginMap << YAML::Key << "path" << YAML::Value << f.path;
    out << YAML::Key << "starting_time" << YAML::Value << YAML::BeginMap << YAML::Key
        << "nanoseconds_since_epoch" << YAML::Value << f.start_ns << YAML::EndMap;
    out << YAML::Key << "duration" << YAML::Value << YAML::BeginMap << YAML::Key << "nanoseconds"
        << YAML::Value << f.duration_ns << YAML::EndMap;
    out << YAML::Key << "message_count" << YAML::Value << f.message_count << YAML::EndMap;
  }
  out << YAML::EndSeq << YAML::EndMap;
  out << YAML::Key << "kerf_recording" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "dropped" << YAML::Value << m.counters.dropped;
  out << YAML::Key << "write_failures" << YAML::Value << m.counters.write_failures;
  out << YAML::Key << "last_error" << YAML::Value << YAML::DoubleQuoted << m.counters.last_error;
  out << YAML::Key << "dropped_per_topic" << YAML::Value << YAML::BeginMap;
  for (const auto& [topic, n] : m.counters.dropped_per_topic)
    out << YAML::Key << topic << YAML::Value << n;
  out << YAML::EndMap << YAML::EndMap << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

Status ParseBagMetadata(const std::string& text, const std::string& name, BagMetadata* m) {
  try {
    const YAML::Node root = YAML::Load(text);
    const YAML::Node info = root["rosbag2_bagfile_information"];
    if (!info || !info.IsMap())
      return Status::Error(name + ": no rosbag2_bagfile_information map (not a rosbag2 bag)");
    *m = BagMetadata{};
    m->version = info["version"].as<int>(0);
    m->storage_identifier = info["storage_identifier"].as<std::string>("");
    if (m->storage_identifier != "sqlite3")
      return Status::Error(name + ": storage_identifier '" + m->storage_identifier +
                           "' (Kerf reads sqlite3 bags)");
    if (info["duration"]) m->duration_ns = info["duration"]["nanoseconds"].as<int64_t>(0);
    if (info["starting_time"])
      m->start_ns = info["starting_time"]["nanoseconds_since_epoch"].as<int64_t>(0);
    m->message_count = info["message_count"].as<uint64_t>(0);
    const std::string compression = info["compression_format"].as<std::string>("");
    if (!compression.empty())
      return Status::Error(name + ": compression_format '" + compression +
                           "' (Kerf reads uncompressed bags)");
    for (const YAML::Node& t : info["topics_with_message_count"]) {
      BagMetadata::Topic topic;
      const YAML::Node tm = t["topic_metadata"];
      topic.info.name = tm["name"].as<std::string>("");
      topic.info.type = tm["type"].as<std::string>("");
      topic.info.serialization_format = tm["serialization_format"].as<std::string>("");
      topic.info.offered_qos_profiles = tm["offered_qos_profiles"].as<std::string>("");
      topic.message_count = t["message_count"].as<uint64_t>(0);
      m->topics.push_back(topic);
    }
    for (const YAML::Node& p : info["relative_file_paths"]) {
      BagMetadata::File f;
      f.path = p.as<std::string>();
      m->files.push_back(f);
    }
    const YAML::Node kerf = root["kerf_recording"];
    if (kerf) {
      m->counters.dropped = kerf["dropped"].as<uint64_t>(0);
      m->counters.write_failures = kerf["write_failures"].as<uint64_t>(0);
      m->counters.last_error = kerf["last_error"].as<std::string>("");
      for (const auto& kv : kerf["dropped_per_topic"])
        m->counters.dropped_per_topic[kv.first.as<std::string>()] = kv.second.as<uint64_t>();
    }
  } catch (const YAML::Exception& e) {
    return Status::Error(name + ": " + e.what());
  }
  return Status::Ok();
}

}  // namespace kerf::record
