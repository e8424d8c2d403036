#include "server/web/store_tags.h"

#include <filesystem>

#include "mapstore/store/map_store.h"

namespace kerf::web {

Status LoadStoreTags(const std::string& root, const std::string& beam_id, uint32_t version,
                     std::vector<TagCorners>* tags) {
  tags->clear();
  if (root.empty() || !std::filesystem::exists(std::filesystem::path(root) / "catalog.sqlite"))
    return Status::Ok();  // a folder of meshes has no maps: no tags to show
  std::unique_ptr<MapStore> store;
  StoreOptions options;
  options.create = false;
  KERF_RETURN_IF_ERROR(MapStore::Open(root, options, &store));
  BeamMap map;
  KERF_RETURN_IF_ERROR(store->LoadMap(beam_id, static_cast<int>(version), &map));
  for (const MapMarker& m : map.markers) tags->push_back(TagCorners{m.id, m.corners});
  return Status::Ok();
}

}  // namespace kerf::web
