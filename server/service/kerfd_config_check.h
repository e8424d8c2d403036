// The checks of a parsed kerfd configuration against the machine, shared by
// kerfd's start and `kerfd --check-config` (one function, so the two never
// disagree): every file and folder the configuration names exists and is
// what it should be (the DDS config and calibrations are files, the store is
// a folder, a `tum:` trajectory is a file, a scene file exists, an image
// folder or video exists). Cameras (v4l2:) and URLs are not checked here: a
// camera may appear after boot and is retried by its tool.
//
// `--check-config` then opens every source once and reads its first frame
// (ProbeToolSource): that is where an unplugged camera or an unreachable
// stream shows, and where `synthetic:builtin:NAME` is really rendered.
#pragma once

#include <string>

#include "server/core/status.h"
#include "server/service/frame_source.h"
#include "server/service/kerfd_config.h"

namespace kerf::service {

// Errors name the field ("kerfd.yaml: tools[1].source: tum:/x.tum does not exist").
Status CheckKerfdConfigFiles(const KerfdConfig& config, const std::string& name);

// Opens `source` and reads one frame. A first frame that does not decode
// (ReadResult::kBadFrame) is not an error: *note says so (the tool skips it).
Status ProbeToolSource(FrameSource* source, std::string* note);

}  // namespace kerf::service
