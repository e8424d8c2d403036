#include "server/service/tool_factory.h"

#include <cstdlib>

#include "server/service/pose_sources.h"

namespace kerf::service {

Status MakeToolSpec(const ToolConfig& c, ToolSpec* spec, const ImagePipelineFactory& images) {
  const std::string where = "tool '" + c.tool_id + "' source '" + c.source + "'";
  spec->session.tool_id = c.tool_id;
  spec->session.queue_capacity = static_cast<size_t>(c.queue);
  spec->session.initial_beam = c.beam;
  spec->session.fps = c.fps;
  PoseSourceOptions po;
  po.fps = c.fps;
  po.marker_ids = c.markers;
  po.num_frames = c.frames;
  if (c.source == "orbit" || c.source.rfind("orbit:", 0) == 0) {
    double radius = 0.5;
    if (c.source.size() > 6) {
      char* end = nullptr;
      radius = std::strtod(c.source.c_str() + 6, &end);
      if (!end || *end != '\0' || !(radius > 0)) {
        return Status::Error(where + ": expected orbit:RADIUS_M with a radius > 0");
      }
    }
    if (!(c.fps > 0)) return Status::Error(where + ": fps must be > 0 for orbit");
    spec->source = std::make_unique<OrbitSource>(radius, po);
  } else if (c.source.rfind("tum:", 0) == 0) {
    spec->source = std::make_unique<TumReplaySource>(c.source.substr(4), po);
  } else if (images) {
    return images(c, spec).WithContext(where);
  } else {
    return Status::Error(where +
                         ": image sources (v4l2:, video files, image folders) need the marker "
                         "tracker, which this caller did not provide (kerfd does); pose-only "
                         "sources are orbit and tum:FILE");
  }
  spec->tracker = std::make_unique<PassThroughTracker>();
  return Status::Ok();
}

}  // namespace kerf::service
