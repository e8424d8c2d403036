// A recording's camera frames as an image source: "bag:SESSION:TOOL" reads
// /kerf/<TOOL>/image/compressed from the bag folder SESSION, in order,
// stamped with each image's header stamp (the exposure time kerfd tracked
// it at). So `kerf track --input bag:...`, `kerf map --input bag:...` and a
// kerfd tool `source: bag:...` re-run a recorded session with new code.
#pragma once

#include "server/core/status.h"

namespace kerf::record {

// Registers the "bag" scheme with OpenImageSource (server/core/image_source.h).
// Idempotent: a second call is OK.
Status RegisterBagImageSource();

}  // namespace kerf::record
