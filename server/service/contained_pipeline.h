// Exception barriers around a tool's source and tracker. Decoding, detection
// and tracking run third-party code (OpenCV, libapriltag, Ceres) on frames
// that come from outside; an exception escaping a tool's thread would abort
// kerfd and every other tool with it. ToolSession wraps every source and
// tracker it is given: an exception becomes a camera fault (Open/Read: the
// source is reopened after the retry delay) or a LOST frame (Track), is
// logged with the tool's id and counted, and the tool goes on.
#pragma once

#include <functional>
#include <memory>
#include <string>

#include "server/service/frame_source.h"

namespace kerf::service {

// Logs one event (syslog level, message).
using ContainedLogFn = std::function<void(int level, const std::string& message)>;

std::unique_ptr<FrameSource> ContainFrameSource(std::unique_ptr<FrameSource> source,
                                                std::string tool_id, ContainedLogFn log);
std::unique_ptr<FrameTracker> ContainFrameTracker(std::unique_ptr<FrameTracker> tracker,
                                                  std::string tool_id, ContainedLogFn log);

}  // namespace kerf::service
