// MapStore::ExportBeam / ImportArchive (beam archives) and ImportTslamYaml.
#include <algorithm>
#include <filesystem>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>

#include "mapstore/crc32.h"
#include "mapstore/map_file.h"
#include "mapstore/store/beam_archive.h"
#include "mapstore/store/beam_lock.h"
#include "mapstore/store/catalog.h"
#include "mapstore/store/map_store.h"
#include "mapstore/store/store_internal.h"
#include "mapstore/store/store_paths.h"
#include "mapstore/store/version_meta.h"
#include "mapstore/tslam/tslam_markers.h"
#include "server/core/atomic_file.h"
#include "server/core/mesh_check.h"
#include "server/core/triangle_mesh.h"

namespace kerf {

namespace fs = std::filesystem;

Status MapStore::ExportBeam(const std::string& beam_id, const std::string& archive_path) const {
  std::lock_guard<std::recursive_mutex> guard(mutex_);
  KERF_RETURN_IF_ERROR(ValidateBeamId(beam_id));
  std::optional<BeamRow> row;
  KERF_RETURN_IF_ERROR(catalog_->GetBeam(beam_id, &row));
  if (!row) return Status::Error("beam '" + beam_id + "' is not in the store " + root_);
  std::vector<VersionInfo> versions;
  KERF_RETURN_IF_ERROR(catalog_->ListVersions(beam_id, &versions));
  std::vector<ArchiveEntry> entries;
  const nlohmann::json beam = {{"beam_id", beam_id},
                               {"current_version", row->current_version},
                               {"next_version", row->next_version},
                               {"created_unix", row->created_unix}};
  entries.push_back({"beam.json", beam.dump(2) + "\n"});
  std::error_code ec;
  for (const VersionInfo& v : versions) {
    const std::string dir = VersionDir(beam_id, v.version);
    std::vector<std::string> names;
    for (const auto& entry : fs::directory_iterator(dir, ec)) {
      names.push_back(entry.path().filename().string());
    }
    if (ec) return Status::Error(dir + ": cannot list: " + ec.message());
    std::sort(names.begin(), names.end());
    for (const std::string& name : names) {
      ArchiveEntry e;
      e.name = VersionDirName(v.version) + "/" + name;
      KERF_RETURN_IF_ERROR(ReadFileToString((fs::path(dir) / name).string(), &e.data));
      entries.push_back(std::move(e));
    }
  }
  std::string bytes;
  KERF_RETURN_IF_ERROR(EncodeBeamArchive(entries, &bytes));
  return WriteFileAtomically(archive_path, bytes);
}

Status MapStore::ImportArchive(const std::string& archive_path, const std::string& as_beam,
                               std::string* beam_id_out, int* num_versions) {
  std::lock_guard<std::recursive_mutex> guard(mutex_);
  std::string bytes;
  KERF_RETURN_IF_ERROR(ReadFileToString(archive_path, &bytes));
  std::vector<ArchiveEntry> entries;
  KERF_RETURN_IF_ERROR(DecodeBeamArchive(bytes, archive_path, &entries));
  const auto beam_entry = std::find_if(entries.begin(), entries.end(),
                                       [](const ArchiveEntry& e) { return e.name == "beam.json"; });
  if (beam_entry == entries.end()) return Status::Error(archive_path + ": no beam.json entry");
  std::string archived_beam;
  int current = 0;
  int next = 0;
  int64_t created = 0;
  try {
    const nlohmann::json j = nlohmann::json::parse(beam_entry->data);
    archived_beam = j.at("beam_id").get<std::string>();
    current = j.at("current_version").get<int>();
    next = j.at("next_version").get<int>();
    created = j.at("created_unix").get<int64_t>();
  } catch (const nlohmann::json::exception& e) {
    return Status::Error(archive_path + ": beam.json: " + e.what());
  }
  const std::string beam_id = as_beam.empty() ? archived_beam : as_beam;
  KERF_RETURN_IF_ERROR(ValidateBeamId(beam_id).WithContext(archive_path));

  // Group files per version, check every map and meta before writing anything.
  struct Pending {
    VersionMeta meta;
    std::map<std::string, std::string> files;
    std::vector<int> ids;
  };
  std::map<int, Pending> pending;
  for (const ArchiveEntry& e : entries) {
    if (e.name == "beam.json") continue;
    const size_t slash = e.name.find('/');
    const int version =
        slash == std::string::npos ? 0 : ParseVersionDirName(e.name.substr(0, slash));
    const std::string file = slash == std::string::npos ? "" : e.name.substr(slash + 1);
    if (version == 0 || file.empty() || file.find('/') != std::string::npos) {
      return Status::Error(archive_path + ": unexpected entry '" + e.name + "'");
    }
    pending[version].files[file] = e.data;
  }
  if (pending.empty()) return Status::Error(archive_path + ": holds no versions");
  if (!pending.count(current)) {
    return Status::Error(archive_path + ": current version " + std::to_string(current) +
                         " is not in the archive");
  }
  for (auto& [version, p] : pending) {
    const std::string where = archive_path + ": " + VersionDirName(version);
    if (!p.files.count(kMapFileName)) return Status::Error(where + ": no map.kmap");
    if (!p.files.count(kMetaFileName)) return Status::Error(where + ": no meta.json");
    KERF_RETURN_IF_ERROR(
        VersionMetaFromJson(p.files[kMetaFileName], where + "/meta.json", &p.meta));
    for (const auto& [name, digest] : p.meta.files) {
      auto it = p.files.find(name);
      if (it == p.files.end() || it->second.size() != digest.bytes ||
          Crc32(it->second) != digest.crc32) {
        return Status::Error(where + "/" + name + ": missing or differs from meta.json");
      }
    }
    BeamMap map;
    KERF_RETURN_IF_ERROR(DecodeMap(p.files[kMapFileName], where + "/map.kmap", &map));
    if (p.files.count(kMeshFileName)) {  // the same checks as a version added here
      TriangleMesh mesh;
      const std::string mesh_where = where + "/" + kMeshFileName;
      KERF_RETURN_IF_ERROR(ParsePly(p.files[kMeshFileName], mesh_where, &mesh));
      KERF_RETURN_IF_ERROR(ValidateBeamMesh(mesh).WithContext(mesh_where));
    }
    p.ids = internal::MarkerIds(map);
    if (map.beam_id != beam_id) {  // imported under another name: keep files consistent
      map.beam_id = beam_id;
      KERF_RETURN_IF_ERROR(EncodeMap(map, &p.files[kMapFileName]));
      p.meta.files[kMapFileName] =
          FileDigest{p.files[kMapFileName].size(), Crc32(p.files[kMapFileName])};
    }
    p.meta.info.beam_id = beam_id;
    p.meta.info.version = version;
    p.files[kMetaFileName] = VersionMetaToJson(p.meta);
  }

  std::unique_ptr<BeamLock> lock;
  KERF_RETURN_IF_ERROR(BeamLock::Acquire(LockPath(beam_id), &lock));
  std::optional<BeamRow> row;
  KERF_RETURN_IF_ERROR(catalog_->GetBeam(beam_id, &row));
  if (row) {
    return Status::Error(archive_path + ": beam '" + beam_id +
                         "' already exists in the store (import it under another name)");
  }
  std::error_code ec;
  if (fs::exists(BeamDir(beam_id), ec)) {
    return Status::Error(archive_path + ": " + BeamDir(beam_id) +
                         " exists without a catalogue entry; run `kerf maps check --repair`");
  }
  std::string stage;
  KERF_RETURN_IF_ERROR(NewScratchDir("staging", beam_id, &stage));
  Status status;
  for (auto& [version, p] : pending) {
    const fs::path dir = fs::path(stage) / VersionDirName(version);
    fs::create_directory(dir, ec);
    if (ec) status = Status::Error(dir.string() + ": cannot create: " + ec.message());
    for (const auto& [name, data] : p.files) {
      if (status.ok()) status = WriteFileDurable((dir / name).string(), data);
    }
    if (status.ok()) status = FsyncDirectory(dir.string());
    if (!status.ok()) break;
  }
  if (status.ok()) status = FsyncDirectory(stage);
  // The staging folder becomes the beam folder in one rename.
  if (status.ok()) status = internal::RenameDurably(stage, BeamDir(beam_id));
  if (!status.ok()) {
    fs::remove_all(stage, ec);
    return status.WithContext("importing " + archive_path);
  }
  {
    CatalogTransaction txn(catalog_.get());
    status = txn.Begin();
    const int max_version = pending.rbegin()->first;
    if (status.ok()) {
      status = catalog_->PutBeam(
          BeamRow{beam_id, current, std::max(next, max_version + 1), created, internal::NowUnix()});
    }
    for (auto& [version, p] : pending) {
      if (status.ok()) status = catalog_->InsertVersion(p.meta.info, p.ids);
    }
    if (status.ok()) status = txn.Commit();
  }
  if (!status.ok()) {
    fs::remove_all(BeamDir(beam_id), ec);
    return status.WithContext("importing " + archive_path);
  }
  if (beam_id_out) *beam_id_out = beam_id;
  if (num_versions) *num_versions = static_cast<int>(pending.size());
  return Status::Ok();
}

Status MapStore::ImportTslamYaml(const std::string& yaml_path, const std::string& beam_id,
                                 double tag_size_m, const std::string& family,
                                 AddVersionResult* result) {
  std::lock_guard<std::recursive_mutex> guard(mutex_);
  if (!(tag_size_m > 0)) return Status::Error(yaml_path + ": tag size must be > 0 metres");
  std::vector<TslamMarker> markers;
  KERF_RETURN_IF_ERROR(ReadTslamMarkers(yaml_path, tag_size_m, &markers));
  AddVersionRequest request;
  request.map.beam_id = beam_id;
  request.map.family = family;
  request.map.tag_size = tag_size_m;
  request.map.markers = ToMapMarkers(markers, tag_size_m);
  request.tool = "import tslam";
  request.note = "imported from " + fs::path(yaml_path).filename().string();
  return AddVersion(beam_id, request, result);
}

}  // namespace kerf
