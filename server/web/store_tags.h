// The 3D view's tags from a MapStore folder: each beam version's map markers.
#pragma once

#include <string>
#include <vector>

#include "server/core/status.h"
#include "server/web/web_messages.h"

namespace kerf::web {

// A WebBackend::tags function over the store at `root` (opened per call, read
// only: a map is loaded once per mesh version, not per frame).
Status LoadStoreTags(const std::string& root, const std::string& beam_id, uint32_t version,
                     std::vector<TagCorners>* tags);

}  // namespace kerf::web
