#include "server/service/beam_catalog.h"
#include "server/core/mesh_check.h"

#include <algorithm>
#include <filesystem>
#include <fstream>

#include "idl/wire.h"

namespace kerf::service {

std::vector<BeamRecord> InMemoryBeamCatalog::List() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<BeamRecord> out;
  out.reserve(beams_.size());
  for (const auto& [id, record] : beams_) out.push_back(record);
  return out;
}

std::optional<BeamRecord> InMemoryBeamCatalog::Get(const std::string& beam_id) const {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = beams_.find(beam_id);
  if (it == beams_.end()) return std::nullopt;
  return it->second;
}

Status InMemoryBeamCatalog::Put(BeamRecord record, BeamRecord* stored) {
  if (record.beam_id.empty()) return Status::Error("beam catalog: empty beam_id");
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = beams_.find(record.beam_id);
  if (record.map_version == 0) {
    record.map_version = it == beams_.end() ? 1 : it->second.map_version + 1;
  }
  if (record.updated_unix == 0.0) record.updated_unix = wire::NowUnixSeconds();
  beams_[record.beam_id] = record;
  if (stored) *stored = record;
  return Status::Ok();
}

std::optional<std::string> InMemoryBeamCatalog::Identify(const std::vector<int>& marker_ids,
                                                         int min_markers) const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::string best;
  int best_count = 0;
  bool tie = false;
  for (const auto& [id, record] : beams_) {
    int count = 0;
    for (int m : marker_ids) count += record.marker_ids.count(m) ? 1 : 0;
    if (count > best_count) {
      best = id;
      best_count = count;
      tie = false;
    } else if (count == best_count && count > 0) {
      tie = true;
    }
  }
  if (best_count < std::max(1, min_markers) || tie) return std::nullopt;
  return best;
}

Status LoadMeshFolder(const std::string& folder, BeamCatalog* catalog) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_directory(folder, ec))
    return Status::Error("store folder '" + folder + "' does not exist");
  std::vector<fs::path> plys;
  for (const auto& entry : fs::directory_iterator(folder, ec)) {
    if (entry.path().extension() == ".ply") plys.push_back(entry.path());
  }
  std::sort(plys.begin(), plys.end());
  for (const fs::path& ply : plys) {
    BeamRecord record;
    record.beam_id = ply.stem().string();
    auto mesh = std::make_shared<TriangleMesh>();
    KERF_RETURN_IF_ERROR(ReadPly(ply.string(), mesh.get()).WithContext("store folder " + folder));
    KERF_RETURN_IF_ERROR(ValidateBeamMesh(*mesh).WithContext(ply.string()));
    record.mesh = std::move(mesh);
    fs::path ids = ply;
    ids.replace_extension(".ids");
    std::ifstream in(ids);
    int id = 0;
    while (in >> id) record.marker_ids.insert(id);
    KERF_RETURN_IF_ERROR(catalog->Put(std::move(record), nullptr));
  }
  return Status::Ok();
}

}  // namespace kerf::service
