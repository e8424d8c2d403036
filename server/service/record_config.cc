#include "server/service/record_config.h"

namespace kerf::service {

Status RecordConfig::Check() const {
  if (!enabled) return Status::Ok();
  if (path.empty()) return Status::Error("record.path: empty");
  if (session.find('/') != std::string::npos || session == "." || session == "..")
    return Status::Error("record.session: '" + session + "' must be a plain folder name");
  if (image_format != "jpeg" && image_format != "png")
    return Status::Error("record.image_format: '" + image_format + "' (expected jpeg or png)");
  if (jpeg_quality < 1 || jpeg_quality > 100)
    return Status::Error("record.jpeg_quality: must be 1..100");
  if (max_file_mb < 0) return Status::Error("record.max_file_mb: must be >= 0");
  if (max_file_duration_s < 0) return Status::Error("record.max_file_duration_s: must be >= 0");
  if (!(queue_mb > 0)) return Status::Error("record.queue_mb: must be > 0");
  return Status::Ok();
}

}  // namespace kerf::service
