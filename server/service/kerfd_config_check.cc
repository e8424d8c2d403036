#include "server/service/kerfd_config_check.h"

#include <filesystem>

namespace kerf::service {
namespace {

namespace fs = std::filesystem;

Status MustBeFile(const std::string& field, const std::string& path) {
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (!fs::exists(st)) return Status::Error(field + ": " + path + " does not exist");
  if (fs::is_directory(st)) return Status::Error(field + ": " + path + " is a folder, not a file");
  if (!fs::is_regular_file(st))
    return Status::Error(field + ": " + path + " is not a regular file");
  return Status::Ok();
}

// An image folder, a DIR/*.png pattern (its folder must exist) or a video.
Status MustBeImageInput(const std::string& field, const std::string& source) {
  std::error_code ec;
  if (fs::exists(source, ec)) return Status::Ok();
  const fs::path p(source);
  if (p.filename().string().find_first_of("*?[") != std::string::npos) {
    const fs::path folder = p.parent_path().empty() ? fs::path(".") : p.parent_path();
    if (fs::is_directory(folder, ec)) return Status::Ok();
    return Status::Error(field + ": " + source + ": no such folder " + folder.string());
  }
  return Status::Error(field + ": " + source + " does not exist (an image folder, DIR/*.png or " +
                       "a video file)");
}

Status CheckSource(const ToolConfig& t, const std::string& field) {
  const std::string& s = t.source;
  if (s == "orbit" || s.rfind("orbit:", 0) == 0 || s.rfind("v4l2:", 0) == 0 || IsSourceUrl(s)) {
    return Status::Ok();
  }
  if (s.rfind("tum:", 0) == 0) return MustBeFile(field, s.substr(4));
  if (s.rfind("synthetic:builtin:", 0) == 0) return Status::Ok();  // opened by the probe
  if (s.rfind("synthetic:", 0) == 0) return MustBeFile(field, s.substr(10));
  const size_t colon = s.find(':');
  if (colon != std::string::npos && colon >= 2 && s.find('/') > colon) {
    // "scheme:rest" of a scheme registered at start: the probe opens it.
    return Status::Ok();
  }
  return MustBeImageInput(field, s);
}

}  // namespace

Status CheckKerfdConfigFiles(const KerfdConfig& c, const std::string& name) {
  const std::string top = name + ": ";
  if (!c.dds_config.empty()) KERF_RETURN_IF_ERROR(MustBeFile(top + "dds.config", c.dds_config));
  std::error_code ec;
  if (!c.store.empty() && fs::exists(c.store, ec) && !fs::is_directory(c.store, ec)) {
    return Status::Error(top + "store: " + c.store +
                         " is not a folder (a map store or a folder "
                         "of PLY meshes)");
  }
  for (size_t i = 0; i < c.tools.size(); ++i) {
    const ToolConfig& t = c.tools[i];
    const std::string where = top + "tools[" + std::to_string(i) + "].";
    KERF_RETURN_IF_ERROR(CheckSource(t, where + "source"));
    if (!t.calibration.empty()) {
      KERF_RETURN_IF_ERROR(MustBeFile(where + "calibration", t.calibration));
    }
  }
  return Status::Ok();
}

Status ProbeToolSource(FrameSource* source, std::string* note) {
  note->clear();
  KERF_RETURN_IF_ERROR(source->Open().WithContext("opening " + source->uri()));
  Frame frame;
  std::string message;
  switch (source->Read(&frame, &message)) {
    case ReadResult::kFrame:
      return Status::Ok();
    case ReadResult::kBadFrame:
      *note = "its first frame does not decode and will be skipped: " + message;
      return Status::Ok();
    case ReadResult::kEnd:
      return Status::Error(source->uri() + ": no frames (" + message + ")");
    case ReadResult::kFault:
      break;
  }
  return Status::Error(source->uri() + ": reading the first frame failed: " + message);
}

}  // namespace kerf::service
