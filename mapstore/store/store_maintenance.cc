// MapStore::Check (fsck), Gc and RemoveBeam.
#include <algorithm>
#include <cstring>
#include <filesystem>
#include <map>
#include <mutex>
#include <set>

#include "mapstore/crc32.h"
#include "mapstore/map_file.h"
#include "mapstore/store/beam_lock.h"
#include "mapstore/store/catalog.h"
#include "mapstore/store/fault_injection.h"
#include "mapstore/store/map_store.h"
#include "mapstore/store/store_internal.h"
#include "mapstore/store/store_paths.h"
#include "mapstore/store/version_meta.h"
#include "server/core/atomic_file.h"

namespace kerf {

namespace fs = std::filesystem;

namespace {

// Verifies one committed version folder; returns the first problem found.
Status VerifyVersionFolder(const std::string& dir, const VersionInfo& info) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return Status::Error(dir + ": folder is missing");
  std::string json;
  KERF_RETURN_IF_ERROR(ReadFileToString((fs::path(dir) / kMetaFileName).string(), &json));
  VersionMeta meta;
  KERF_RETURN_IF_ERROR(VersionMetaFromJson(json, (fs::path(dir) / kMetaFileName).string(), &meta));
  if (meta.info.beam_id != info.beam_id || meta.info.version != info.version) {
    return Status::Error(dir + "/meta.json: describes '" + meta.info.beam_id + "' version " +
                         std::to_string(meta.info.version));
  }
  if (!meta.files.count(kMapFileName)) return Status::Error(dir + "/meta.json: lists no map.kmap");
  if (info.has_mesh && !meta.files.count(kMeshFileName)) {
    return Status::Error(dir +
                         "/meta.json: the catalogue says there is a mesh, meta.json lists none");
  }
  for (const auto& [name, digest] : meta.files) {
    const std::string path = (fs::path(dir) / name).string();
    std::string bytes;
    KERF_RETURN_IF_ERROR(ReadFileToString(path, &bytes));
    if (bytes.size() != digest.bytes || Crc32(bytes) != digest.crc32) {
      return Status::Error(path + ": size or checksum differs from meta.json (" +
                           std::to_string(bytes.size()) + " bytes, expected " +
                           std::to_string(digest.bytes) + ")");
    }
    if (name == kMapFileName) {
      BeamMap map;
      KERF_RETURN_IF_ERROR(DecodeMap(bytes, path, &map));
    }
  }
  return Status::Ok();
}

}  // namespace

namespace {

// rm's mark (store_internal.h): a folder left by a killed rm is told from a
// killed first add.
using internal::kRemovingSuffix;

bool IsStagingOf(const std::string& name, const std::string& beam_id) {
  return name.substr(0, name.find('+')) == beam_id;
}

}  // namespace

std::string MapStore::UnfinishedRemoval(const std::string& beam_id) const {
  std::error_code ec;
  const std::string suffix = kRemovingSuffix;
  for (const auto& entry : fs::directory_iterator(fs::path(root_) / "trash", ec)) {
    const std::string name = entry.path().filename().string();
    if (!IsStagingOf(name, beam_id) || name.size() <= suffix.size() ||
        name.compare(name.size() - suffix.size(), suffix.size(), suffix) != 0) {
      continue;
    }
    const std::string path = entry.path().string();
    return path.substr(0, path.size() - suffix.size());
  }
  return "";
}

Status MapStore::RemoveLeftovers(const std::string& beam_id, const std::vector<int>& committed,
                                 std::vector<std::string>* removed) {
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(fs::path(root_) / "staging", ec)) {
    if (!IsStagingOf(entry.path().filename().string(), beam_id)) continue;
    fs::remove_all(entry.path(), ec);
    if (ec) return Status::Error(entry.path().string() + ": cannot remove: " + ec.message());
    removed->push_back(entry.path().string());
  }
  // An rm that did not commit: the beam is intact, its reservation is not needed.
  for (std::string reserved = UnfinishedRemoval(beam_id); !reserved.empty();
       reserved = UnfinishedRemoval(beam_id)) {
    fs::remove(reserved, ec);  // empty: the rm never moved anything into it
    fs::remove(reserved + kRemovingSuffix, ec);
    if (ec) return Status::Error(reserved + kRemovingSuffix + ": cannot remove: " + ec.message());
    removed->push_back(reserved + kRemovingSuffix);
  }
  const fs::path beam_dir = BeamDir(beam_id);
  if (!fs::is_directory(beam_dir, ec)) return Status::Ok();
  bool any = false;
  for (const auto& entry : fs::directory_iterator(beam_dir, ec)) {
    const int version = ParseVersionDirName(entry.path().filename().string());
    if (version == 0 || std::count(committed.begin(), committed.end(), version)) continue;
    fs::remove_all(entry.path(), ec);
    if (ec) return Status::Error(entry.path().string() + ": cannot remove: " + ec.message());
    removed->push_back(entry.path().string());
    any = true;
  }
  return any ? FsyncDirectory(beam_dir.string()) : Status::Ok();
}

Status MapStore::CheckBeamFolder(const std::string& beam_id, bool repair, CheckReport* report) {
  // Under the beam's lock no writer of the beam is in flight, so what the
  // catalogue does not list was left by one that died, not one about to
  // commit.
  std::unique_ptr<BeamLock> lock;
  KERF_RETURN_IF_ERROR(BeamLock::Acquire(LockPath(beam_id), &lock));
  std::optional<BeamRow> row;
  KERF_RETURN_IF_ERROR(catalog_->GetBeam(beam_id, &row));
  std::vector<VersionInfo> versions;
  KERF_RETURN_IF_ERROR(catalog_->ListVersions(beam_id, &versions));
  std::vector<int> committed;
  for (const VersionInfo& v : versions) committed.push_back(v.version);
  std::error_code ec;

  for (const auto& entry : fs::directory_iterator(fs::path(root_) / "staging", ec)) {
    if (!IsStagingOf(entry.path().filename().string(), beam_id)) continue;
    report->leftovers.push_back("stale staging folder " + entry.path().string() +
                                " (an add or import that did not finish)");
  }
  const std::string removal = UnfinishedRemoval(beam_id);
  const fs::path beam_dir = BeamDir(beam_id);
  const bool has_folder = fs::is_directory(beam_dir, ec);

  if (!row) {
    if (repair) {
      // A beam that never committed: no add of it is in flight (the lock),
      // so its staging folders are what killed first adds left.
      for (const auto& entry : fs::directory_iterator(fs::path(root_) / "staging", ec)) {
        if (!IsStagingOf(entry.path().filename().string(), beam_id)) continue;
        fs::remove_all(entry.path(), ec);
        if (ec) return Status::Error(entry.path().string() + ": cannot remove: " + ec.message());
        report->repairs.push_back("removed " + entry.path().string());
      }
    }
    if (!removal.empty() && has_folder) {
      // rm committed (the beam is gone from the catalogue) and died before
      // moving the folder: finishing it moves the folder to the trash.
      report->leftovers.push_back(
          "beam folder " + beam_dir.string() + ": an rm of '" + beam_id +
          "' that did not finish (the beam is removed from the catalogue; its folder was not yet "
          "moved to the trash)");
      if (repair) {
        fs::remove(removal, ec);  // the empty reservation: renamed onto
        KERF_RETURN_IF_ERROR(internal::RenameDurably(beam_dir.string(), removal));
        fs::remove_all(removal + kRemovingSuffix, ec);
        report->repairs.push_back("finished the rm of '" + beam_id + "': moved " +
                                  beam_dir.string() + " to " + removal);
      }
      return Status::Ok();
    }
    if (!removal.empty()) {
      report->leftovers.push_back("trash reservation " + removal + kRemovingSuffix +
                                  " of an rm of '" + beam_id + "' that finished");
      if (repair) {
        fs::remove_all(removal + kRemovingSuffix, ec);
        report->repairs.push_back("removed " + removal + kRemovingSuffix);
      }
    }
    if (!has_folder) return Status::Ok();
    std::vector<int> found;
    for (const auto& entry : fs::directory_iterator(beam_dir, ec)) {
      found.push_back(ParseVersionDirName(entry.path().filename().string()));
    }
    // A killed first add leaves an empty folder (killed before it made its
    // version's) or exactly its version 1; anything else in an uncatalogued
    // folder is a catalogue that lost the beam.
    const bool first_add = found.empty() || found == std::vector<int>{1};
    const std::string what = "beam folder " + beam_dir.string() + " is not in the catalogue";
    if (first_add) {
      report->leftovers.push_back(what + ": the first add of '" + beam_id +
                                  "' that did not commit");
    } else {
      report->problems.push_back(what + " (" + std::to_string(found.size()) +
                                 " entries: a lost or replaced catalogue? `kerf maps check "
                                 "--rebuild` registers it again)");
    }
    if (repair) {
      // Kept in the trash rather than deleted.
      std::string trash;
      KERF_RETURN_IF_ERROR(NewScratchDir("trash", beam_id, &trash));
      fs::remove(trash, ec);
      KERF_RETURN_IF_ERROR(internal::RenameDurably(beam_dir.string(), trash));
      report->repairs.push_back("moved uncatalogued " + beam_dir.string() + " to " + trash);
    }
    return Status::Ok();
  }

  if (!removal.empty()) {
    report->leftovers.push_back("trash reservation " + removal + kRemovingSuffix +
                                " of an rm of '" + beam_id +
                                "' that did not commit (the beam is intact)");
  }
  if (has_folder) {
    std::vector<fs::path> orphans;
    for (const auto& entry : fs::directory_iterator(beam_dir, ec)) {
      const int version = ParseVersionDirName(entry.path().filename().string());
      if (version == 0) {
        report->problems.push_back("unexpected entry " + entry.path().string());
        continue;
      }
      if (!std::count(committed.begin(), committed.end(), version)) orphans.push_back(entry.path());
    }
    std::sort(orphans.begin(), orphans.end());
    for (const fs::path& orphan : orphans) {
      const int version = ParseVersionDirName(orphan.filename().string());
      report->leftovers.push_back(
          "uncommitted version folder " + orphan.string() +
          (version >= row->next_version
               ? " (an add that did not commit)"
               : " (a version gc or check --repair removed from the catalogue, not yet deleted)"));
    }
  }
  if (!repair) return Status::Ok();
  std::vector<std::string> removed;
  KERF_RETURN_IF_ERROR(RemoveLeftovers(beam_id, committed, &removed));
  for (const std::string& path : removed) report->repairs.push_back("removed " + path);
  return Status::Ok();
}

Status MapStore::Check(bool repair, CheckReport* report) {
  std::lock_guard<std::recursive_mutex> guard(mutex_);
  *report = CheckReport();
  KERF_RETURN_IF_ERROR(catalog_->Verify(&report->problems));

  // Every committed version: folder, checksums, decodable map.
  std::vector<VersionInfo> versions;
  KERF_RETURN_IF_ERROR(catalog_->ListAllVersions(&versions));
  std::map<std::string, std::vector<int>> broken;
  for (const VersionInfo& v : versions) {
    ++report->versions_checked;
    const Status status = VerifyVersionFolder(VersionDir(v.beam_id, v.version), v);
    if (!status.ok()) {
      report->problems.push_back("beam '" + v.beam_id + "' version " + std::to_string(v.version) +
                                 ": " + status.message());
      broken[v.beam_id].push_back(v.version);
    }
  }

  // Folders and staging entries the catalogue does not know.
  std::set<std::string> beams;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(fs::path(root_) / "beams", ec)) {
    beams.insert(entry.path().filename().string());
  }
  for (const char* area : {"staging", "trash"}) {
    for (const auto& entry : fs::directory_iterator(fs::path(root_) / area, ec)) {
      const std::string name = entry.path().filename().string();
      const bool removing = name.size() > std::strlen(kRemovingSuffix) &&
                            name.compare(name.size() - std::strlen(kRemovingSuffix),
                                         std::string::npos, kRemovingSuffix) == 0;
      if (std::string(area) == "staging" || removing) beams.insert(name.substr(0, name.find('+')));
    }
  }
  for (const std::string& beam : beams) {
    if (!ValidateBeamId(beam).ok()) {
      report->problems.push_back("unexpected entry '" + beam + "' in beams/ or staging/");
      continue;
    }
    KERF_RETURN_IF_ERROR(CheckBeamFolder(beam, repair, report));
  }

  if (!repair) return Status::Ok();
  // Broken versions go to the trash; current falls back to the newest intact one.
  for (const auto& [beam, bad] : broken) {
    std::unique_ptr<BeamLock> lock;
    KERF_RETURN_IF_ERROR(BeamLock::Acquire(LockPath(beam), &lock));
    CatalogTransaction txn(catalog_.get());
    KERF_RETURN_IF_ERROR(txn.Begin());
    std::optional<BeamRow> row;
    KERF_RETURN_IF_ERROR(catalog_->GetBeam(beam, &row));
    std::vector<VersionInfo> all;
    KERF_RETURN_IF_ERROR(catalog_->ListVersions(beam, &all));
    int newest_good = 0;
    for (const VersionInfo& v : all) {
      if (std::find(bad.begin(), bad.end(), v.version) == bad.end()) newest_good = v.version;
    }
    for (int version : bad) KERF_RETURN_IF_ERROR(catalog_->DeleteVersion(beam, version));
    if (row && newest_good == 0) {
      KERF_RETURN_IF_ERROR(catalog_->DeleteBeam(beam));
      report->repairs.push_back("beam '" + beam +
                                "' had no intact version: removed from the catalogue");
    } else if (row && std::find(bad.begin(), bad.end(), row->current_version) != bad.end()) {
      row->current_version = newest_good;
      row->updated_unix = internal::NowUnix();
      KERF_RETURN_IF_ERROR(catalog_->PutBeam(*row));
      report->repairs.push_back("beam '" + beam + "': current version is now " +
                                std::to_string(newest_good));
    }
    KERF_RETURN_IF_ERROR(txn.Commit());
    for (int version : bad) {
      const std::string dir = VersionDir(beam, version);
      if (!fs::exists(dir, ec)) continue;
      std::string trash;
      KERF_RETURN_IF_ERROR(NewScratchDir("trash", beam, &trash));
      KERF_RETURN_IF_ERROR(internal::RenameDurably(dir, trash + "/" + VersionDirName(version)));
      report->repairs.push_back("moved broken " + dir + " to " + trash);
    }
  }
  return Status::Ok();
}

Status MapStore::RebuildCatalogue(CheckReport* report) {
  std::lock_guard<std::recursive_mutex> guard(mutex_);
  *report = CheckReport();
  std::error_code ec;
  std::vector<std::string> beams;
  for (const auto& entry : fs::directory_iterator(fs::path(root_) / "beams", ec)) {
    beams.push_back(entry.path().filename().string());
  }
  std::sort(beams.begin(), beams.end());
  for (const std::string& beam : beams) {
    if (!ValidateBeamId(beam).ok()) continue;
    std::unique_ptr<BeamLock> lock;
    KERF_RETURN_IF_ERROR(BeamLock::Acquire(LockPath(beam), &lock));
    std::optional<BeamRow> row;
    KERF_RETURN_IF_ERROR(catalog_->GetBeam(beam, &row));
    if (row) continue;  // known beams: Check() handles their folders
    if (!UnfinishedRemoval(beam).empty()) {
      report->problems.push_back("not restored: '" + beam +
                                 "' was being removed (an rm that did not finish; check --repair "
                                 "finishes it)");
      continue;
    }
    std::vector<std::pair<VersionInfo, std::vector<int>>> found;
    for (const auto& entry : fs::directory_iterator(BeamDir(beam), ec)) {
      const int version = ParseVersionDirName(entry.path().filename().string());
      if (version == 0) continue;
      const std::string dir = entry.path().string();
      const std::string meta_path = (entry.path() / kMetaFileName).string();
      std::string json, map_bytes;
      VersionMeta meta;
      BeamMap map;
      Status status = ReadFileToString(meta_path, &json);
      if (status.ok()) status = VersionMetaFromJson(json, meta_path, &meta);
      if (status.ok() && (meta.info.beam_id != beam || meta.info.version != version)) {
        status = Status::Error(meta_path + ": describes another beam or version");
      }
      if (status.ok()) status = VerifyVersionFolder(dir, meta.info);
      if (status.ok()) {
        status = ReadFileToString((entry.path() / kMapFileName).string(), &map_bytes);
      }
      if (status.ok()) status = DecodeMap(map_bytes, dir, &map);
      if (!status.ok()) {
        report->problems.push_back("not restored: " + status.message());
        continue;
      }
      found.emplace_back(meta.info, internal::MarkerIds(map));
    }
    if (found.empty()) continue;
    std::sort(found.begin(), found.end(),
              [](const auto& a, const auto& b) { return a.first.version < b.first.version; });
    CatalogTransaction txn(catalog_.get());
    KERF_RETURN_IF_ERROR(txn.Begin());
    const int newest = found.back().first.version;
    KERF_RETURN_IF_ERROR(catalog_->PutBeam(
        BeamRow{beam, newest, newest + 1, found.front().first.created_unix, internal::NowUnix()}));
    for (const auto& [info, ids] : found) KERF_RETURN_IF_ERROR(catalog_->InsertVersion(info, ids));
    KERF_RETURN_IF_ERROR(txn.Commit());
    report->repairs.push_back("restored beam '" + beam + "': " + std::to_string(found.size()) +
                              " versions, current v" + std::to_string(newest));
  }
  return Status::Ok();
}

Status MapStore::Gc(int keep_versions, GcReport* report) {
  std::lock_guard<std::recursive_mutex> guard(mutex_);
  *report = GcReport();
  const int keep = keep_versions > 0 ? keep_versions : options_.keep_versions;
  std::vector<BeamInfo> beams;
  KERF_RETURN_IF_ERROR(catalog_->ListBeams(&beams));
  std::error_code ec;
  for (const BeamInfo& beam : beams) {
    std::unique_ptr<BeamLock> lock;
    KERF_RETURN_IF_ERROR(BeamLock::Acquire(LockPath(beam.beam_id), &lock));
    std::vector<int> doomed;
    {
      CatalogTransaction txn(catalog_.get());
      KERF_RETURN_IF_ERROR(txn.Begin());
      std::optional<BeamRow> row;
      KERF_RETURN_IF_ERROR(catalog_->GetBeam(beam.beam_id, &row));
      if (!row) continue;
      std::vector<VersionInfo> versions;
      KERF_RETURN_IF_ERROR(catalog_->ListVersions(beam.beam_id, &versions));
      const int n = static_cast<int>(versions.size());
      for (int i = 0; i + keep < n; ++i) {  // oldest first
        if (versions[i].version == row->current_version) continue;
        doomed.push_back(versions[i].version);
        KERF_RETURN_IF_ERROR(catalog_->DeleteVersion(beam.beam_id, versions[i].version));
      }
      // Rows go first: a crash before the folders are gone leaves orphans
      // (removed by check), never a row pointing to a missing folder.
      KERF_RETURN_IF_ERROR(txn.Commit());
    }
    FaultPoint("gc:committed");
    for (int version : doomed) {
      fs::remove_all(VersionDir(beam.beam_id, version), ec);
      report->removed.push_back(beam.beam_id + " v" + std::to_string(version));
    }
  }
  for (const auto& entry : fs::directory_iterator(fs::path(root_) / "trash", ec)) {
    fs::remove_all(entry.path(), ec);
    ++report->trash_emptied;
  }
  return Status::Ok();
}

Status MapStore::RemoveBeam(const std::string& beam_id, std::string* trash_path) {
  std::lock_guard<std::recursive_mutex> guard(mutex_);
  KERF_RETURN_IF_ERROR(ValidateBeamId(beam_id));
  std::unique_ptr<BeamLock> lock;
  KERF_RETURN_IF_ERROR(BeamLock::Acquire(LockPath(beam_id), &lock));
  std::optional<BeamRow> row;
  KERF_RETURN_IF_ERROR(catalog_->GetBeam(beam_id, &row));
  if (!row) return Status::Error("beam '" + beam_id + "' is not in the store " + root_);
  // The trash folder is reserved and marked before the commit: a crash
  // between the commit and the move leaves a folder check can name as an
  // unfinished rm (and finish), not mistake for an add that did not commit.
  std::string trash;
  KERF_RETURN_IF_ERROR(NewScratchDir("trash", beam_id, &trash));
  const std::string marker = trash + kRemovingSuffix;
  std::error_code ec;
  if (!fs::create_directory(marker, ec) || ec) {
    return Status::Error(marker + ": cannot create: " + ec.message());
  }
  KERF_RETURN_IF_ERROR(FsyncDirectory((fs::path(root_) / "trash").string()));
  FaultPoint("rm:reserved");
  {
    CatalogTransaction txn(catalog_.get());
    KERF_RETURN_IF_ERROR(txn.Begin());
    KERF_RETURN_IF_ERROR(catalog_->DeleteBeam(beam_id));
    KERF_RETURN_IF_ERROR(txn.Commit());
  }
  FaultPoint("rm:committed");
  if (fs::exists(BeamDir(beam_id), ec)) {
    fs::remove(trash, ec);  // rename onto the reserved name
    KERF_RETURN_IF_ERROR(internal::RenameDurably(BeamDir(beam_id), trash));
  }
  FaultPoint("rm:moved");
  fs::remove(marker, ec);
  if (trash_path) *trash_path = trash;
  return Status::Ok();
}

}  // namespace kerf
