// Helpers shared by the store's .cc files (not part of the API).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "mapstore/beam_map.h"
#include "mapstore/store/store_types.h"
#include "mapstore/store/version_meta.h"
#include "server/core/status.h"

namespace kerf::internal {

// rm reserves its trash folder <name> and marks it with an empty folder
// "<name>.removing" before it commits (store_maintenance.cc).
inline constexpr char kRemovingSuffix[] = ".removing";

int64_t NowUnix();
Status DigestFile(const std::string& path, FileDigest* digest);
// rename(2), then fsync of both parent folders.
Status RenameDurably(const std::string& from, const std::string& to);
// Sorted marker ids of a map.
std::vector<int> MarkerIds(const BeamMap& map);
// Owners of other beams grouped per id, with `own_beam` added to each list.
std::vector<TagConflict> GroupConflicts(const std::vector<TagOwner>& owners,
                                        const std::string& own_beam);

}  // namespace kerf::internal
