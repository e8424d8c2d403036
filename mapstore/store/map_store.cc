#include "mapstore/store/map_store.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>

#include "mapstore/crc32.h"
#include "mapstore/map_file.h"
#include "mapstore/store/beam_lock.h"
#include "mapstore/store/catalog.h"
#include "mapstore/store/fault_injection.h"
#include "mapstore/store/store_internal.h"
#include "mapstore/store/store_paths.h"
#include "mapstore/store/version_meta.h"
#include "mapstore/tslam/tslam_markers.h"
#include "server/core/atomic_file.h"
#include "server/core/mesh_check.h"

namespace kerf {

namespace fs = std::filesystem;

Status StoreOptions::Check() const {
  if (busy_timeout_ms < 0) return Status::Error("busy_timeout_ms must be >= 0");
  return current_policy.Check().WithContext("current_policy");
}

MapStore::MapStore(std::string root, StoreOptions options, std::unique_ptr<Catalog> catalog)
    : root_(std::move(root)), options_(options), catalog_(std::move(catalog)) {}

MapStore::~MapStore() = default;

Status MapStore::Open(const std::string& root, const StoreOptions& options,
                      std::unique_ptr<MapStore>* store) {
  KERF_RETURN_IF_ERROR(options.Check().WithContext("store options"));
  std::error_code ec;
  if (!fs::is_directory(root, ec)) {
    if (!options.create) return Status::Error("store " + root + ": no such folder");
    fs::create_directories(root, ec);
    if (ec) return Status::Error("store " + root + ": cannot create: " + ec.message());
  }
  for (const char* sub : {"beams", "locks", "staging", "trash"}) {
    fs::create_directories(fs::path(root) / sub, ec);
    if (ec) return Status::Error("store " + root + ": cannot create " + sub + "/: " + ec.message());
  }
  std::unique_ptr<Catalog> catalog;
  KERF_RETURN_IF_ERROR(Catalog::Open((fs::path(root) / "catalog.sqlite").string(),
                                     options.busy_timeout_ms, &catalog));
  store->reset(new MapStore(root, options, std::move(catalog)));
  return Status::Ok();
}

std::string MapStore::BeamDir(const std::string& beam_id) const {
  return (fs::path(root_) / "beams" / beam_id).string();
}
std::string MapStore::VersionDir(const std::string& beam_id, int version) const {
  return (fs::path(BeamDir(beam_id)) / VersionDirName(version)).string();
}
std::string MapStore::LockPath(const std::string& beam_id) const {
  return (fs::path(root_) / "locks" / (beam_id + ".lock")).string();
}

Status MapStore::NewScratchDir(const std::string& area, const std::string& beam_id,
                               std::string* path) const {
  // '+' never occurs in a beam id, so the beam can be parsed back out.
  static std::atomic<unsigned> counter{0};
  for (int attempt = 0; attempt < 100; ++attempt) {
    const std::string name = beam_id + "+" + std::to_string(::getpid()) + "+" +
                             std::to_string(std::time(nullptr)) + "+" +
                             std::to_string(counter.fetch_add(1));
    const fs::path candidate = fs::path(root_) / area / name;
    std::error_code ec;
    if (fs::create_directory(candidate, ec)) {
      *path = candidate.string();
      return Status::Ok();
    }
    if (ec) return Status::Error(candidate.string() + ": cannot create: " + ec.message());
  }
  return Status::Error("store " + root_ + ": cannot find a free " + area + " folder name");
}

namespace internal {

int64_t NowUnix() { return static_cast<int64_t>(std::time(nullptr)); }

Status DigestFile(const std::string& path, FileDigest* digest) {
  std::string bytes;
  KERF_RETURN_IF_ERROR(ReadFileToString(path, &bytes));
  *digest = FileDigest{bytes.size(), Crc32(bytes)};
  return Status::Ok();
}

Status RenameDurably(const std::string& from, const std::string& to) {
  if (::rename(from.c_str(), to.c_str()) != 0) {
    return Status::Error("rename " + from + " -> " + to + " failed: " + std::strerror(errno));
  }
  KERF_RETURN_IF_ERROR(FsyncDirectory(fs::path(to).parent_path().string()));
  return FsyncDirectory(fs::path(from).parent_path().string());
}

std::vector<int> MarkerIds(const BeamMap& map) {
  std::vector<int> ids;
  ids.reserve(map.markers.size());
  for (const MapMarker& m : map.markers) ids.push_back(m.id);
  std::sort(ids.begin(), ids.end());
  return ids;
}

std::vector<TagConflict> GroupConflicts(const std::vector<TagOwner>& owners,
                                        const std::string& own_beam) {
  std::map<std::pair<std::string, int>, std::vector<std::string>> grouped;
  for (const TagOwner& o : owners) {
    if (o.beam_id != own_beam) grouped[{o.family, o.tag_id}].push_back(o.beam_id);
  }
  std::vector<TagConflict> out;
  for (auto& [key, beams] : grouped) {
    beams.push_back(own_beam);
    std::sort(beams.begin(), beams.end());
    out.push_back(TagConflict{key.first, key.second, beams});
  }
  return out;
}

}  // namespace internal

using internal::NowUnix;

Status MapStore::AddVersion(const std::string& beam_id, const AddVersionRequest& request,
                            AddVersionResult* result) {
  std::lock_guard<std::recursive_mutex> guard(mutex_);
  KERF_RETURN_IF_ERROR(ValidateBeamId(beam_id));
  const std::string context = "adding a version of beam '" + beam_id + "'";
  const int64_t now = NowUnix();
  BeamMap map = request.map;
  map.beam_id = beam_id;
  if (map.created_unix == 0) map.created_unix = now;
  if (map.software_version.empty()) map.software_version = KERF_VERSION;
  // Everything that can be checked is checked before the store is touched.
  std::string map_bytes;
  KERF_RETURN_IF_ERROR(EncodeMap(map, &map_bytes).WithContext(context));
  std::string mesh_bytes;
  if (!request.mesh_path.empty()) {
    TriangleMesh probe;
    KERF_RETURN_IF_ERROR(ReadPly(request.mesh_path, &probe).WithContext(context + ": mesh"));
    KERF_RETURN_IF_ERROR(ValidateBeamMesh(probe).WithContext(context + ": " + request.mesh_path));
    KERF_RETURN_IF_ERROR(ReadFileToString(request.mesh_path, &mesh_bytes));
  }
  if (request.mesh) KERF_RETURN_IF_ERROR(ValidateBeamMesh(*request.mesh).WithContext(context));
  if (!request.report_json.empty() && !nlohmann::json::accept(request.report_json)) {
    return Status::Error(context + ": the reconstruction report is not valid JSON");
  }
  const std::vector<int> ids = internal::MarkerIds(map);

  std::unique_ptr<BeamLock> lock;
  KERF_RETURN_IF_ERROR(BeamLock::Acquire(LockPath(beam_id), &lock));
  std::optional<BeamRow> row;
  KERF_RETURN_IF_ERROR(catalog_->GetBeam(beam_id, &row));
  const int version = row ? row->next_version : 1;

  std::vector<TagOwner> owners;
  KERF_RETURN_IF_ERROR(catalog_->Owners(map.family, ids, &owners));
  result->conflicts = internal::GroupConflicts(owners, beam_id);
  if (request.conflicts == ConflictPolicy::kRefuse && !result->conflicts.empty()) {
    std::string list;
    for (const TagConflict& c : result->conflicts) {
      if (list.size() > 200) {
        list += " ...";
        break;
      }
      list += (list.empty() ? "" : ", ") + std::to_string(c.tag_id) + " (";
      std::string others;
      for (const std::string& b : c.beams) {
        if (b != beam_id) others += (others.empty() ? "" : " ") + b;
      }
      list += others + ")";
    }
    return Status::Error(context + ": " + std::to_string(result->conflicts.size()) + " " +
                         map.family + " ids are owned by other beams: " + list);
  }

  // Which version will be current: decided before anything is written, from
  // the current version's catalogue row, tag ids and meta.json.
  VersionQuality quality;
  quality.tags = static_cast<int>(map.markers.size());
  quality.reconstructed = !mesh_bytes.empty() || request.mesh.has_value();
  quality.residual_rms_px = request.residual_rms_px;
  const int previous_current = row ? row->current_version : 0;
  VersionQuality previous_quality;
  std::vector<int> previous_ids;
  if (previous_current > 0) {
    KERF_RETURN_IF_ERROR(CurrentQuality(beam_id, previous_current, &previous_quality, &previous_ids)
                             .WithContext(context));
  }
  const CurrentDecision decision =
      DecideCurrent(request.current, options_.current_policy, version, quality, ids,
                    previous_current, previous_quality, previous_ids);

  std::error_code ec;
  if (!row && fs::exists(BeamDir(beam_id), ec)) {
    // A folder without a catalogue row (an rm or a first add that crashed, a
    // lost catalogue): kept in the trash, never overwritten.
    std::string trash = UnfinishedRemoval(beam_id);  // finish an interrupted rm
    if (trash.empty()) KERF_RETURN_IF_ERROR(NewScratchDir("trash", beam_id, &trash));
    fs::remove_all(trash, ec);
    KERF_RETURN_IF_ERROR(internal::RenameDurably(BeamDir(beam_id), trash).WithContext(context));
    fs::remove(trash + internal::kRemovingSuffix, ec);
  }
  // Under the beam lock no other writer of the beam is in flight: staging
  // folders, uncommitted version folders and rm reservations of the beam
  // were left by writers that died, and go now.
  std::vector<int> committed;
  if (row) {
    std::vector<VersionInfo> versions;
    KERF_RETURN_IF_ERROR(catalog_->ListVersions(beam_id, &versions));
    for (const VersionInfo& v : versions) committed.push_back(v.version);
  }
  std::vector<std::string> removed;
  KERF_RETURN_IF_ERROR(RemoveLeftovers(beam_id, committed, &removed).WithContext(context));
  const std::string target = VersionDir(beam_id, version);

  std::string stage;
  KERF_RETURN_IF_ERROR(NewScratchDir("staging", beam_id, &stage));
  auto cleanup_stage = [&] { fs::remove_all(stage, ec); };
  auto staged = [&](const char* name) { return (fs::path(stage) / name).string(); };

  VersionMeta meta;
  VersionInfo& info = meta.info;
  info.beam_id = beam_id;
  info.version = version;
  info.created_unix = now;
  info.tool = request.tool;
  info.camera = request.camera;
  info.software_version = map.software_version;
  info.parent_version = row ? row->current_version : 0;
  info.note = request.note;
  info.family = map.family;
  info.tag_size = map.tag_size;
  info.num_markers = static_cast<int>(map.markers.size());
  info.num_keyframes = static_cast<int>(map.keyframes.size());
  info.has_mesh = !mesh_bytes.empty() || request.mesh.has_value();
  info.has_report = !request.report_json.empty();
  info.residual_rms_px = request.residual_rms_px >= 0.0 ? request.residual_rms_px : -1.0;

  Status status = WriteFileDurable(staged(kMapFileName), map_bytes);
  FaultPoint("add:map_staged");
  if (status.ok() && !mesh_bytes.empty())
    status = WriteFileDurable(staged(kMeshFileName), mesh_bytes);
  if (status.ok() && request.mesh) status = WritePly(staged(kMeshFileName), *request.mesh);
  if (status.ok() && info.has_report) {
    status = WriteFileDurable(staged(kReportFileName), request.report_json);
  }
  if (status.ok() && request.export_tslam) {
    status = WriteTslamMarkers(staged(kTslamFileName), FromMapMarkers(map.markers), map.tag_size);
  }
  for (const char* name : {kMapFileName, kMeshFileName, kReportFileName, kTslamFileName}) {
    if (!status.ok()) break;
    if (fs::exists(staged(name), ec))
      status = internal::DigestFile(staged(name), &meta.files[name]);
  }
  if (status.ok()) status = WriteFileDurable(staged(kMetaFileName), VersionMetaToJson(meta));
  if (status.ok()) status = FsyncDirectory(stage);
  FaultPoint("add:staged");
  if (status.ok()) {
    fs::create_directories(BeamDir(beam_id), ec);
    if (ec) status = Status::Error(BeamDir(beam_id) + ": cannot create: " + ec.message());
  }
  if (status.ok()) status = FsyncDirectory((fs::path(root_) / "beams").string());
  FaultPoint("add:beam_folder");  // a new beam's folder exists, still empty
  if (status.ok()) status = internal::RenameDurably(stage, target);
  if (!status.ok()) {
    cleanup_stage();
    return status.WithContext(context);
  }
  FaultPoint("add:renamed");

  // The commit point: until this transaction commits, the new folder is an
  // orphan that nobody reads.
  bool commit_attempted = false;
  {
    CatalogTransaction txn(catalog_.get());
    status = txn.Begin();
    BeamRow new_row = row.value_or(BeamRow{beam_id, 0, 1, now, now});
    if (!row || decision.make_current) new_row.current_version = version;
    new_row.next_version = version + 1;
    new_row.updated_unix = now;
    if (status.ok()) status = catalog_->PutBeam(new_row);
    if (status.ok()) status = catalog_->InsertVersion(info, ids);
    FaultPoint("add:before_commit");
    if (status.ok()) {
      commit_attempted = true;
      status = txn.Commit();
    }
  }
  if (!status.ok()) {
    // Rolled back for sure: the folder is an orphan, remove it now. A failed
    // COMMIT (an I/O error) may still have reached the disk, so then the
    // folder stays; the next add or Check() decides against the catalogue.
    if (!commit_attempted) fs::remove_all(target, ec);
    return status.WithContext(context);
  }
  FaultPoint("add:committed");
  result->version = version;
  result->made_current = !row || decision.make_current;
  result->previous_current = previous_current;
  result->current_version = result->made_current ? version : previous_current;
  result->current_reason = decision.reason;
  result->coverage = decision.coverage;
  result->quality = quality;
  result->previous_quality = previous_quality;
  return Status::Ok();
}

Status MapStore::CurrentQuality(const std::string& beam_id, int version, VersionQuality* quality,
                                std::vector<int>* tag_ids) const {
  std::vector<VersionInfo> versions;
  KERF_RETURN_IF_ERROR(catalog_->ListVersions(beam_id, &versions));
  auto it = std::find_if(versions.begin(), versions.end(),
                         [&](const VersionInfo& v) { return v.version == version; });
  if (it == versions.end()) {
    return Status::Error("the current version " + std::to_string(version) + " has no row");
  }
  quality->tags = it->num_markers;
  quality->reconstructed = it->has_mesh;
  KERF_RETURN_IF_ERROR(catalog_->TagIds(beam_id, version, tag_ids));
  std::sort(tag_ids->begin(), tag_ids->end());
  // The residual is in meta.json only; a version without one (older stores,
  // imports) is compared on the other measures.
  std::string json;
  VersionMeta meta;
  const std::string meta_path = (fs::path(VersionDir(beam_id, version)) / kMetaFileName).string();
  if (ReadFileToString(meta_path, &json).ok() && VersionMetaFromJson(json, meta_path, &meta).ok()) {
    quality->residual_rms_px = meta.info.residual_rms_px;
  }
  return Status::Ok();
}

Status MapStore::SetCurrent(const std::string& beam_id, int version) {
  std::lock_guard<std::recursive_mutex> guard(mutex_);
  KERF_RETURN_IF_ERROR(ValidateBeamId(beam_id));
  std::unique_ptr<BeamLock> lock;
  KERF_RETURN_IF_ERROR(BeamLock::Acquire(LockPath(beam_id), &lock));
  CatalogTransaction txn(catalog_.get());
  KERF_RETURN_IF_ERROR(txn.Begin());
  std::optional<BeamRow> row;
  KERF_RETURN_IF_ERROR(catalog_->GetBeam(beam_id, &row));
  if (!row) return Status::Error("beam '" + beam_id + "' is not in the store");
  std::vector<VersionInfo> versions;
  KERF_RETURN_IF_ERROR(catalog_->ListVersions(beam_id, &versions));
  if (std::none_of(versions.begin(), versions.end(),
                   [&](const VersionInfo& v) { return v.version == version; })) {
    return Status::Error("beam '" + beam_id + "' has no version " + std::to_string(version));
  }
  row->current_version = version;
  row->updated_unix = NowUnix();
  KERF_RETURN_IF_ERROR(catalog_->PutBeam(*row));
  return txn.Commit();
}

Status MapStore::ListBeams(std::vector<BeamInfo>* beams) const {
  std::lock_guard<std::recursive_mutex> guard(mutex_);
  return catalog_->ListBeams(beams);
}

Status MapStore::GetBeam(const std::string& beam_id, BeamInfo* beam,
                         std::vector<VersionInfo>* history) const {
  std::lock_guard<std::recursive_mutex> guard(mutex_);
  std::vector<BeamInfo> beams;
  KERF_RETURN_IF_ERROR(catalog_->ListBeams(&beams));
  auto it = std::find_if(beams.begin(), beams.end(),
                         [&](const BeamInfo& b) { return b.beam_id == beam_id; });
  if (it == beams.end())
    return Status::Error("beam '" + beam_id + "' is not in the store " + root_);
  *beam = *it;
  if (history) KERF_RETURN_IF_ERROR(catalog_->ListVersions(beam_id, history));
  return Status::Ok();
}

int MapStore::ResolveVersion(const std::string& beam_id, int version) const {
  std::lock_guard<std::recursive_mutex> guard(mutex_);
  if (version > 0) return version;
  std::optional<BeamRow> row;
  if (!catalog_->GetBeam(beam_id, &row).ok() || !row) return 0;
  return row->current_version;
}

Status MapStore::VersionFile(const std::string& beam_id, int version, const std::string& name,
                             std::string* path) const {
  std::lock_guard<std::recursive_mutex> guard(mutex_);
  KERF_RETURN_IF_ERROR(ValidateBeamId(beam_id));
  const int resolved = ResolveVersion(beam_id, version);
  if (resolved == 0) return Status::Error("beam '" + beam_id + "' is not in the store " + root_);
  std::vector<VersionInfo> versions;
  KERF_RETURN_IF_ERROR(catalog_->ListVersions(beam_id, &versions));
  if (std::none_of(versions.begin(), versions.end(),
                   [&](const VersionInfo& v) { return v.version == resolved; })) {
    return Status::Error("beam '" + beam_id + "' has no version " + std::to_string(resolved));
  }
  const std::string file = (fs::path(VersionDir(beam_id, resolved)) / name).string();
  std::error_code ec;
  if (!fs::exists(file, ec)) {
    return Status::Error("beam '" + beam_id + "' version " + std::to_string(resolved) + " has no " +
                         name + " (" + file + ")");
  }
  *path = file;
  return Status::Ok();
}

Status MapStore::LoadMap(const std::string& beam_id, int version, BeamMap* map) const {
  std::lock_guard<std::recursive_mutex> guard(mutex_);
  std::string path;
  KERF_RETURN_IF_ERROR(VersionFile(beam_id, version, kMapFileName, &path));
  return ReadMapFile(path, map);
}

Status MapStore::LoadMesh(const std::string& beam_id, int version, TriangleMesh* mesh) const {
  std::lock_guard<std::recursive_mutex> guard(mutex_);
  std::string path;
  KERF_RETURN_IF_ERROR(VersionFile(beam_id, version, kMeshFileName, &path));
  return ReadPly(path, mesh);
}

Status MapStore::TagIds(const std::string& beam_id, int version, std::vector<int>* tag_ids) const {
  std::lock_guard<std::recursive_mutex> guard(mutex_);
  const int resolved = ResolveVersion(beam_id, version);
  if (resolved == 0) return Status::Error("beam '" + beam_id + "' is not in the store " + root_);
  return catalog_->TagIds(beam_id, resolved, tag_ids);
}

Status MapStore::Owners(const std::string& family, const std::vector<int>& tag_ids,
                        std::vector<TagOwner>* owners) const {
  std::lock_guard<std::recursive_mutex> guard(mutex_);
  return catalog_->Owners(family, tag_ids, owners);
}

Status MapStore::IdentifyBeam(const std::string& family, const std::vector<int>& tag_ids,
                              std::vector<BeamCandidate>* candidates) const {
  std::lock_guard<std::recursive_mutex> guard(mutex_);
  std::vector<int> unique = tag_ids;
  std::sort(unique.begin(), unique.end());
  unique.erase(std::unique(unique.begin(), unique.end()), unique.end());
  std::vector<TagOwner> owners;
  KERF_RETURN_IF_ERROR(catalog_->Owners(family, unique, &owners));
  std::map<std::string, BeamCandidate> by_beam;
  for (const TagOwner& o : owners) {
    BeamCandidate& c = by_beam[o.beam_id];
    c.beam_id = o.beam_id;
    c.version = o.version;
    ++c.matched_ids;
  }
  candidates->clear();
  for (auto& [beam, c] : by_beam) candidates->push_back(c);
  std::stable_sort(
      candidates->begin(), candidates->end(),
      [](const BeamCandidate& a, const BeamCandidate& b) { return a.matched_ids > b.matched_ids; });
  return Status::Ok();
}

Status MapStore::Conflicts(std::vector<TagConflict>* conflicts) const {
  std::lock_guard<std::recursive_mutex> guard(mutex_);
  return catalog_->Conflicts(conflicts);
}

}  // namespace kerf
