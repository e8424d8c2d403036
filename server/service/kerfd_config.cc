#include "server/service/kerfd_config.h"

#include <yaml-cpp/yaml.h>

#include <cctype>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "server/core/image_source.h"
#include "server/core/marker_families.h"
#include "server/service/requests.h"

namespace kerf::service {
namespace {

namespace fs = std::filesystem;

std::string Resolve(const std::string& base_dir, const std::string& path) {
  if (path.empty() || base_dir.empty() || fs::path(path).is_absolute()) return path;
  return (fs::path(base_dir) / path).lexically_normal().string();
}

// "tum:rel/path" -> "tum:<base>/rel/path"; other URIs with a path part too.
// Names that are not paths stay as they are: built-in scenes
// ("synthetic:builtin:NAME"), cameras, and URLs ("rtsp://host/stream").
std::string ResolveSource(const std::string& base_dir, const std::string& source) {
  if (IsSourceUrl(source)) return source;
  if (source.rfind("synthetic:builtin:", 0) == 0) return source;
  for (const char* scheme : {"tum:", "synthetic:", "bag:"}) {
    const std::string s(scheme);
    if (source.rfind(s, 0) == 0) return s + Resolve(base_dir, source.substr(s.size()));
  }
  if (source.rfind("orbit", 0) == 0 || source.rfind("v4l2:", 0) == 0) return source;
  return Resolve(base_dir, source);
}

template <typename T>
Status Get(const YAML::Node& node, const char* key, const std::string& where, T* out) {
  const YAML::Node v = node[key];
  if (!v) return Status::Ok();
  try {
    *out = v.as<T>();
  } catch (const YAML::Exception& e) {
    return Status::Error(where + key + ": " + e.msg);
  }
  return Status::Ok();
}

Status CheckKeys(const YAML::Node& node, const std::set<std::string>& known,
                 const std::string& where) {
  for (const auto& kv : node) {
    // A key that is not a scalar (`{[1, 2]: x}`, found by fuzzing) threw.
    if (!kv.first.IsScalar()) {
      return Status::Error(where + "line " + std::to_string(kv.first.Mark().line + 1) +
                           ": a key must be a plain name");
    }
    const std::string key = kv.first.Scalar();
    if (!known.count(key)) return Status::Error(where + key + ": unknown key");
  }
  return Status::Ok();
}

// `record:` (absent: no recording). `record: {}` records to ./recordings.
Status ParseRecordConfig(const YAML::Node& node, const std::string& top,
                         const std::string& base_dir, RecordConfig* r) {
  if (!node) return Status::Ok();
  const std::string where = top + "record.";
  if (!node.IsMap() && !node.IsNull()) return Status::Error(top + "record: expected a mapping");
  r->enabled = true;
  if (node.IsMap()) {
    KERF_RETURN_IF_ERROR(CheckKeys(node,
                                   {"path", "session", "images", "image_format", "jpeg_quality",
                                    "max_file_mb", "max_file_duration_s", "queue_mb"},
                                   where));
    KERF_RETURN_IF_ERROR(Get(node, "path", where, &r->path));
    KERF_RETURN_IF_ERROR(Get(node, "session", where, &r->session));
    if (const YAML::Node images = node["images"]) {
      if (images.IsSequence()) {
        KERF_RETURN_IF_ERROR(Get(node, "images", where, &r->image_tools));
        r->images = !r->image_tools.empty();
      } else {
        KERF_RETURN_IF_ERROR(Get(node, "images", where, &r->images));
      }
    }
    KERF_RETURN_IF_ERROR(Get(node, "image_format", where, &r->image_format));
    KERF_RETURN_IF_ERROR(Get(node, "jpeg_quality", where, &r->jpeg_quality));
    KERF_RETURN_IF_ERROR(Get(node, "max_file_mb", where, &r->max_file_mb));
    KERF_RETURN_IF_ERROR(Get(node, "max_file_duration_s", where, &r->max_file_duration_s));
    KERF_RETURN_IF_ERROR(Get(node, "queue_mb", where, &r->queue_mb));
  }
  r->path = Resolve(base_dir, r->path);
  const Status checked = r->Check();
  return checked.ok() ? checked : Status::Error(top + checked.message());
}

// `web:` (absent: the web view is off). `web: {}` serves on the defaults.
Status ParseWebConfig(const YAML::Node& web, const std::string& top, const std::string& base_dir,
                      WebConfig* w) {
  if (!web) return Status::Ok();
  const std::string where = top + "web.";
  if (!web.IsMap() && !web.IsNull()) return Status::Error(top + "web: expected a mapping");
  w->enabled = true;
  if (web.IsNull()) return Status::Ok();
  KERF_RETURN_IF_ERROR(
      CheckKeys(web,
                {"listen", "token_file", "tls", "assets", "three_js", "ar_fps", "jpeg_quality",
                 "ar_max_width", "max_clients", "max_message_bytes", "send_timeout_s"},
                where));
  KERF_RETURN_IF_ERROR(Get(web, "listen", where, &w->listen));
  KERF_RETURN_IF_ERROR(Get(web, "token_file", where, &w->token_file));
  KERF_RETURN_IF_ERROR(Get(web, "assets", where, &w->assets));
  KERF_RETURN_IF_ERROR(Get(web, "three_js", where, &w->three_js));
  KERF_RETURN_IF_ERROR(Get(web, "ar_fps", where, &w->ar_fps));
  KERF_RETURN_IF_ERROR(Get(web, "jpeg_quality", where, &w->jpeg_quality));
  KERF_RETURN_IF_ERROR(Get(web, "ar_max_width", where, &w->ar_max_width));
  KERF_RETURN_IF_ERROR(Get(web, "max_clients", where, &w->max_clients));
  KERF_RETURN_IF_ERROR(Get(web, "max_message_bytes", where, &w->max_message_bytes));
  KERF_RETURN_IF_ERROR(Get(web, "send_timeout_s", where, &w->send_timeout_s));
  if (const YAML::Node tls = web["tls"]) {
    if (!tls.IsMap()) return Status::Error(where + "tls: expected a mapping");
    KERF_RETURN_IF_ERROR(CheckKeys(tls, {"certificate", "key"}, where + "tls."));
    KERF_RETURN_IF_ERROR(Get(tls, "certificate", where + "tls.", &w->tls_certificate));
    KERF_RETURN_IF_ERROR(Get(tls, "key", where + "tls.", &w->tls_key));
  }
  w->token_file = Resolve(base_dir, w->token_file);
  w->tls_certificate = Resolve(base_dir, w->tls_certificate);
  w->tls_key = Resolve(base_dir, w->tls_key);
  w->assets = Resolve(base_dir, w->assets);
  w->three_js = Resolve(base_dir, w->three_js);
  const Status checked = w->Check();
  return checked.ok() ? checked : Status::Error(top + checked.message());
}

}  // namespace

// ParseKerfdConfig without its exception barrier.
Status ParseKerfdConfigUnguarded(const std::string& text, const std::string& name,
                                 const std::string& base_dir, KerfdConfig* c);

bool IsSourceUrl(const std::string& source) { return IsStreamUrl(source); }

int LogLevelFromName(const std::string& name) {
  if (name == "debug") return 7;
  if (name == "info") return 6;
  if (name == "notice") return 5;
  if (name == "warning") return 4;
  if (name == "error") return 3;
  return -1;
}

Status ParseKerfdConfig(const std::string& text, const std::string& name,
                        const std::string& base_dir, KerfdConfig* c) {
  // yaml-cpp reports some malformed documents only when a node is used: the
  // last barrier, so no input can end kerfd or --check-config with an abort.
  try {
    return ParseKerfdConfigUnguarded(text, name, base_dir, c);
  } catch (const YAML::Exception& e) {
    return Status::Error(name + ": line " + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
}

Status ParseKerfdConfigUnguarded(const std::string& text, const std::string& name,
                                 const std::string& base_dir, KerfdConfig* c) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    return Status::Error(name + ": line " + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
  if (!root.IsMap()) return Status::Error(name + ": expected a mapping at the top level");
  const std::string top = name + ": ";
  KERF_RETURN_IF_ERROR(
      CheckKeys(root,
                {"server_id", "log_level", "dds", "ros2", "store", "status_period_s",
                 "mapping_keypoints", "scheduling", "tools", "web", "record"},
                top));
  KERF_RETURN_IF_ERROR(Get(root, "server_id", top, &c->server_id));
  KERF_RETURN_IF_ERROR(Get(root, "log_level", top, &c->log_level));
  KERF_RETURN_IF_ERROR(Get(root, "ros2", top, &c->ros2));
  KERF_RETURN_IF_ERROR(Get(root, "store", top, &c->store));
  KERF_RETURN_IF_ERROR(Get(root, "status_period_s", top, &c->status_period_s));
  KERF_RETURN_IF_ERROR(Get(root, "mapping_keypoints", top, &c->mapping_keypoints));
  if (!IsValidId(c->server_id)) return Status::Error(top + "server_id: not a valid id");
  if (LogLevelFromName(c->log_level) < 0) {
    return Status::Error(top + "log_level: '" + c->log_level +
                         "' (expected debug, info, notice, warning or error)");
  }
  if (!(c->status_period_s > 0.0) || !(c->status_period_s <= 3600.0)) {
    return Status::Error(top + "status_period_s: must be in (0, 3600] seconds");
  }
  c->store = Resolve(base_dir, c->store);
  if (const YAML::Node dds = root["dds"]) {
    const std::string where = top + "dds.";
    if (!dds.IsMap()) return Status::Error(top + "dds: expected a mapping");
    KERF_RETURN_IF_ERROR(CheckKeys(dds, {"domain", "config"}, where));
    KERF_RETURN_IF_ERROR(Get(dds, "domain", where, &c->domain));
    KERF_RETURN_IF_ERROR(Get(dds, "config", where, &c->dds_config));
    if (c->domain < -1 || c->domain > 230) return Status::Error(where + "domain: must be 0..230");
    c->dds_config = Resolve(base_dir, c->dds_config);
  }
  if (const YAML::Node sched = root["scheduling"]) {
    const std::string where = top + "scheduling.";
    if (!sched.IsMap()) return Status::Error(top + "scheduling: expected a mapping");
    KERF_RETURN_IF_ERROR(
        CheckKeys(sched, {"tool_nice", "tool_realtime", "mapping_nice", "mapping_queue"}, where));
    KERF_RETURN_IF_ERROR(Get(sched, "tool_nice", where, &c->tool_nice));
    KERF_RETURN_IF_ERROR(Get(sched, "tool_realtime", where, &c->tool_realtime));
    if (c->tool_realtime < 0 || c->tool_realtime > 99) {
      return Status::Error(where + "tool_realtime: must be 0 (off) or a SCHED_RR priority 1..99");
    }
    KERF_RETURN_IF_ERROR(Get(sched, "mapping_nice", where, &c->mapping_nice));
    KERF_RETURN_IF_ERROR(Get(sched, "mapping_queue", where, &c->mapping_queue));
    for (const auto& [key, nice] : {std::pair<const char*, int>{"tool_nice", c->tool_nice},
                                    {"mapping_nice", c->mapping_nice}}) {
      if (nice < -20 || nice > 19) return Status::Error(where + key + ": must be -20..19");
    }
    if (c->mapping_nice < c->tool_nice) {
      return Status::Error(where +
                           "mapping_nice: must be >= tool_nice (mapping runs below the "
                           "tools' pipelines)");
    }
    if (c->mapping_queue < 3 || c->mapping_queue > 4096) {
      return Status::Error(where + "mapping_queue: must be 3..4096 frames");
    }
  }
  KERF_RETURN_IF_ERROR(ParseWebConfig(root["web"], top, base_dir, &c->web));
  KERF_RETURN_IF_ERROR(ParseRecordConfig(root["record"], top, base_dir, &c->record));
  const YAML::Node tools = root["tools"];
  if (!tools || !tools.IsSequence() || tools.size() == 0) {
    return Status::Error(top + "tools: expected a non-empty list");
  }
  std::set<std::string> ids;
  for (size_t i = 0; i < tools.size(); ++i) {
    const YAML::Node t = tools[i];
    const std::string where = top + "tools[" + std::to_string(i) + "].";
    if (!t.IsMap())
      return Status::Error(top + "tools[" + std::to_string(i) + "]: expected a mapping");
    KERF_RETURN_IF_ERROR(CheckKeys(t,
                                   {"tool_id", "source", "fps", "calibration", "family", "tag_size",
                                    "beam", "markers", "queue", "frames", "preload"},
                                   where));
    ToolConfig tc;
    KERF_RETURN_IF_ERROR(Get(t, "tool_id", where, &tc.tool_id));
    KERF_RETURN_IF_ERROR(Get(t, "source", where, &tc.source));
    KERF_RETURN_IF_ERROR(Get(t, "fps", where, &tc.fps));
    KERF_RETURN_IF_ERROR(Get(t, "calibration", where, &tc.calibration));
    KERF_RETURN_IF_ERROR(Get(t, "family", where, &tc.family));
    KERF_RETURN_IF_ERROR(Get(t, "tag_size", where, &tc.tag_size));
    KERF_RETURN_IF_ERROR(Get(t, "beam", where, &tc.beam));
    KERF_RETURN_IF_ERROR(Get(t, "markers", where, &tc.markers));
    KERF_RETURN_IF_ERROR(Get(t, "queue", where, &tc.queue));
    KERF_RETURN_IF_ERROR(Get(t, "frames", where, &tc.frames));
    KERF_RETURN_IF_ERROR(Get(t, "preload", where, &tc.preload));
    if (tc.tool_id.empty()) return Status::Error(where + "tool_id: missing");
    if (!IsValidId(tc.tool_id)) {
      return Status::Error(where + "tool_id: '" + tc.tool_id +
                           "' is not a valid id ([A-Za-z0-9_.-])");
    }
    if (!ids.insert(tc.tool_id).second) {
      return Status::Error(where + "tool_id: '" + tc.tool_id + "' is used twice");
    }
    if (tc.source.empty()) return Status::Error(where + "source: missing");
    // Finite and bounded: `fps: .inf` once published 15,689 poses/s.
    if (!(tc.fps >= 0.0) || !(tc.fps <= kMaxToolFps)) {
      return Status::Error(where + "fps: must be in [0, " + std::to_string(int(kMaxToolFps)) +
                           "] frames/s");
    }
    if (!(tc.tag_size > 0.0) || !(tc.tag_size <= 1.0)) {
      return Status::Error(where + "tag_size: must be in (0, 1] metres");
    }
    for (int id : tc.markers) {
      if (id < 0) {
        return Status::Error(where + "markers: " + std::to_string(id) +
                             " is not a marker id (ids are >= 0)");
      }
    }
    if (tc.frames < 0) return Status::Error(where + "frames: must be >= 0 (0 = all)");
    if (!IsKnownMarkerFamily(tc.family)) {
      return Status::Error(where + "family: '" + tc.family +
                           "' is not a marker family Kerf knows (stag-hd11..stag-hd23, "
                           "apriltag-36h11, aruco-4x4_50, ...)");
    }
    if (tc.queue < 1 || tc.queue > 64) return Status::Error(where + "queue: must be 1..64");
    if (!tc.beam.empty() && tc.beam != "auto" && !IsValidId(tc.beam)) {
      return Status::Error(where + "beam: '" + tc.beam + "' is not a valid id");
    }
    if (tc.preload && (tc.source.rfind("v4l2:", 0) == 0 || IsSourceUrl(tc.source))) {
      return Status::Error(where +
                           "preload: only for image folders and video files, not cameras or "
                           "streams");
    }
    tc.source = ResolveSource(base_dir, tc.source);
    tc.calibration = Resolve(base_dir, tc.calibration);
    c->tools.push_back(std::move(tc));
  }
  return Status::Ok();
}

Status LoadKerfdConfig(const std::string& path, KerfdConfig* config) {
  std::ifstream in(path);
  if (!in) return Status::Error(path + ": cannot open");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string base = fs::absolute(fs::path(path)).parent_path().string();
  return ParseKerfdConfig(ss.str(), path, base, config);
}

}  // namespace kerf::service
