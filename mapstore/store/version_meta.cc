#include "mapstore/store/version_meta.h"

#include <nlohmann/json.hpp>

namespace kerf {

nlohmann::json VersionInfoToJson(const VersionInfo& v) {
  return {{"beam_id", v.beam_id},
          {"version", v.version},
          {"created_unix", v.created_unix},
          {"tool", v.tool},
          {"camera", v.camera},
          {"software_version", v.software_version},
          {"parent_version", v.parent_version},
          {"note", v.note},
          {"family", v.family},
          {"tag_size_m", v.tag_size},
          {"num_markers", v.num_markers},
          {"num_keyframes", v.num_keyframes},
          {"has_mesh", v.has_mesh},
          {"has_report", v.has_report}};
}

std::string VersionMetaToJson(const VersionMeta& meta) {
  nlohmann::json j = VersionInfoToJson(meta.info);
  nlohmann::json files = nlohmann::json::object();
  for (const auto& [name, digest] : meta.files) {
    files[name] = {{"bytes", digest.bytes}, {"crc32", digest.crc32}};
  }
  if (meta.info.residual_rms_px >= 0.0) j["residual_rms_px"] = meta.info.residual_rms_px;
  j["files"] = files;
  return j.dump(2) + "\n";
}

Status VersionMetaFromJson(const std::string& json, const std::string& source, VersionMeta* meta) {
  try {
    const nlohmann::json j = nlohmann::json::parse(json);
    VersionMeta m;
    VersionInfo& v = m.info;
    v.beam_id = j.at("beam_id").get<std::string>();
    v.version = j.at("version").get<int>();
    v.created_unix = j.at("created_unix").get<int64_t>();
    v.tool = j.value("tool", "");
    v.camera = j.value("camera", "");
    v.software_version = j.value("software_version", "");
    v.parent_version = j.value("parent_version", 0);
    v.note = j.value("note", "");
    v.family = j.at("family").get<std::string>();
    v.tag_size = j.at("tag_size_m").get<double>();
    v.num_markers = j.value("num_markers", 0);
    v.num_keyframes = j.value("num_keyframes", 0);
    v.has_mesh = j.value("has_mesh", false);
    v.has_report = j.value("has_report", false);
    v.residual_rms_px = j.value("residual_rms_px", -1.0);
    for (const auto& [name, digest] : j.at("files").items()) {
      m.files[name] =
          FileDigest{digest.at("bytes").get<uint64_t>(), digest.at("crc32").get<uint32_t>()};
    }
    *meta = std::move(m);
  } catch (const nlohmann::json::exception& e) {
    return Status::Error(source + ": " + e.what());
  }
  return Status::Ok();
}

}  // namespace kerf
