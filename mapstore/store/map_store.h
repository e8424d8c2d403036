// The per-beam map store: every beam's maps and meshes, versioned, with a
// SQLite catalogue that knows which tag ids belong to which beam. The server
// (kerfd) and the `kerf maps` command share it; several processes may use one
// store at once.
//
//   std::unique_ptr<MapStore> store;
//   KERF_RETURN_IF_ERROR(MapStore::Open(DefaultStorePath(), StoreOptions(), &store));
//   AddVersionRequest add;
//   add.map = beam_map;  add.mesh_path = "beam.ply";  add.tool = "kerfd";
//   AddVersionResult added;
//   KERF_RETURN_IF_ERROR(store->AddVersion("rafter-03", add, &added));
//   std::vector<BeamCandidate> beams;
//   store->IdentifyBeam("stag-hd11", {12, 13, 40}, &beams);   // which beam am I looking at?
//
// Crash safety: a version's files are written into a staging folder (each
// file fsynced), the folder is fsynced and renamed into beams/<beam>/vNNNNNN,
// and only then is the catalogue row committed (SQLite WAL, synchronous=FULL).
// A crash at any point leaves the previous state: at worst an orphan folder,
// which the next add of that beam or Check() removes. Committed folders are
// never modified, only deleted by Gc/RemoveBeam (which move them to trash).
//
// Concurrency: writers of one beam serialise on a per-beam flock; catalogue
// transactions take SQLite's write lock (BEGIN IMMEDIATE, busy timeout).
// Readers take no lock: committed files are immutable. One MapStore may be
// shared by threads: its calls are serialised by an internal mutex (the
// catalogue connection is not thread-safe on its own).
#pragma once

#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "mapstore/beam_map.h"
#include "mapstore/store/store_types.h"
#include "mapstore/store/version_quality.h"
#include "server/core/status.h"
#include "server/core/triangle_mesh.h"

namespace kerf {

class Catalog;

struct StoreOptions {
  // Versions per beam that Gc() keeps (the newest, plus always the current one).
  int keep_versions = 10;
  // How long a process waits for another's catalogue write lock, milliseconds.
  int busy_timeout_ms = 30000;
  // Create the store folder and catalogue when missing (false: error instead).
  bool create = true;
  // When a new version becomes current (version_quality.h).
  CurrentPolicyOptions current_policy;

  Status Check() const;
};

enum class ConflictPolicy {
  kWarn,    // add the version and report the shared ids in the result
  kRefuse,  // fail, adding nothing, when another beam's current version owns an id
};

struct AddVersionRequest {
  BeamMap map;                       // its beam_id is set to the beam added to
  std::string mesh_path;             // optional PLY file, copied as is (checked to parse)
  std::optional<TriangleMesh> mesh;  // or a mesh in memory (written as binary PLY)
  std::string report_json;           // optional reconstruction report (must parse as JSON)
  std::string tool;                  // metadata: who made the map ("kerf map", "kerfd", ...)
  std::string camera;                // metadata: camera / calibration name
  std::string note;                  // metadata: free text
  // Whether the new version becomes current: by default only when it is at
  // least as good as the current one (version_quality.h); kReplace always,
  // kKeep never. The first version of a beam is always current.
  CurrentPolicy current = CurrentPolicy::kIfNotWorse;
  // The map's corner reprojection RMS after its global BA (CheckMapResiduals
  // in server/slam/map_quality.h), pixels; < 0: not measured. Recorded in
  // meta.json and compared by the current-version policy.
  double residual_rms_px = -1.0;
  bool export_tslam = true;  // also write markers_tslam.yml (TSLAM units of tag side)
  ConflictPolicy conflicts = ConflictPolicy::kWarn;
};

struct AddVersionResult {
  int version = 0;
  std::vector<TagConflict> conflicts;  // ids other beams' current versions also own
  // Which version is current after the add, and why (with the numbers).
  bool made_current = false;
  int current_version = 0;
  int previous_current = 0;  // 0: the beam was new
  std::string current_reason;
  double coverage = 1.0;            // of the previous current's tag ids in the new map
  VersionQuality quality;           // of the new version
  VersionQuality previous_quality;  // of the previous current version
};

struct CheckReport {
  std::vector<std::string> problems;  // what is wrong (kept or repaired)
  // What an interrupted writer (a killed add, rm or gc) left behind: never
  // read, removed by the next add of the beam or by Check(repair=true). Not
  // problems: the store is consistent with them.
  std::vector<std::string> leftovers;
  std::vector<std::string> repairs;  // what Check(repair=true) did
  int versions_checked = 0;
  bool ok() const { return problems.empty(); }
};

struct GcReport {
  std::vector<std::string> removed;  // "beam vN" per version moved out
  int trash_emptied = 0;             // trash entries deleted (gc empties the trash)
};

class MapStore {
 public:
  // Opens (and with options.create, creates) the store at `root`.
  static Status Open(const std::string& root, const StoreOptions& options,
                     std::unique_ptr<MapStore>* store);
  ~MapStore();

  // Adds a version of `beam_id` (created when new). See the crash-safety note.
  Status AddVersion(const std::string& beam_id, const AddVersionRequest& request,
                    AddVersionResult* result);
  Status SetCurrent(const std::string& beam_id, int version);

  Status ListBeams(std::vector<BeamInfo>* beams) const;
  // A beam and its history, oldest first.
  Status GetBeam(const std::string& beam_id, BeamInfo* beam,
                 std::vector<VersionInfo>* history) const;
  // version 0: the current version.
  Status LoadMap(const std::string& beam_id, int version, BeamMap* map) const;
  Status LoadMesh(const std::string& beam_id, int version, TriangleMesh* mesh) const;
  // Path of a file of a version (version 0: current); error if absent.
  Status VersionFile(const std::string& beam_id, int version, const std::string& name,
                     std::string* path) const;
  // version 0 -> the current version number (0 when the beam is unknown).
  int ResolveVersion(const std::string& beam_id, int version) const;
  // Sorted marker ids of a version (version 0: current).
  Status TagIds(const std::string& beam_id, int version, std::vector<int>* tag_ids) const;

  // Tag ownership over current versions. `family` empty: any family.
  Status Owners(const std::string& family, const std::vector<int>& tag_ids,
                std::vector<TagOwner>* owners) const;
  // Beams owning any of `tag_ids`, most matched ids first (ties: beam id).
  Status IdentifyBeam(const std::string& family, const std::vector<int>& tag_ids,
                      std::vector<BeamCandidate>* candidates) const;
  Status Conflicts(std::vector<TagConflict>* conflicts) const;

  // fsck: catalogue integrity, every version's files (checksums from
  // meta.json, the map decodes) are problems; uncommitted version folders,
  // stale staging folders and the folder of an unfinished rm are leftovers.
  // With `repair`: leftovers removed (an unfinished rm finished), broken
  // versions moved to trash (current falls back to the newest intact version).
  Status Check(bool repair, CheckReport* report);
  // Recovery after a lost or damaged catalogue (delete catalog.sqlite*, open,
  // rebuild): every beam folder the catalogue does not know is registered
  // again from its version folders' meta.json, after the same verification
  // as Check(); the newest intact version becomes current (which version was
  // current is not recorded in the folders). Versions that fail are listed
  // in `report->problems` and left alone. Run before Check(repair=true),
  // which moves uncatalogued beam folders to trash.
  Status RebuildCatalogue(CheckReport* report);
  // Keeps the newest `keep_versions` (<= 0: options().keep_versions) and the
  // current version of each beam; older versions' folders and rows are
  // deleted. Also empties the trash.
  Status Gc(int keep_versions, GcReport* report);
  // Moves the beam's folder to <root>/trash and drops its catalogue rows.
  Status RemoveBeam(const std::string& beam_id, std::string* trash_path);

  // One archive file holding every version of a beam (mapstore/store/beam_archive.h).
  Status ExportBeam(const std::string& beam_id, const std::string& archive_path) const;
  // `as_beam` empty: the archive's beam id. Fails if the beam exists.
  Status ImportArchive(const std::string& archive_path, const std::string& as_beam,
                       std::string* beam_id, int* num_versions);
  // A TSLAM `aruco_bc_markers` YAML (units of the tag side) as a new version.
  Status ImportTslamYaml(const std::string& yaml_path, const std::string& beam_id,
                         double tag_size_m, const std::string& family, AddVersionResult* result);

  const std::string& root() const { return root_; }
  const StoreOptions& options() const { return options_; }
  std::string BeamDir(const std::string& beam_id) const;
  std::string VersionDir(const std::string& beam_id, int version) const;

 private:
  MapStore(std::string root, StoreOptions options, std::unique_ptr<Catalog> catalog);
  std::string LockPath(const std::string& beam_id) const;
  Status NewScratchDir(const std::string& area, const std::string& beam_id,
                       std::string* path) const;
  Status CheckBeamFolder(const std::string& beam_id, bool repair, CheckReport* report);
  // Under the beam's lock: removes what interrupted writers of the beam left
  // (stale staging folders, uncommitted version folders); `committed` is the
  // catalogue's versions. Their paths go to *removed.
  Status RemoveLeftovers(const std::string& beam_id, const std::vector<int>& committed,
                         std::vector<std::string>* removed);
  // The trash folder an unfinished rm of the beam reserved ("" when none).
  std::string UnfinishedRemoval(const std::string& beam_id) const;
  // The measures of a committed version (catalogue row, tag ids, meta.json).
  Status CurrentQuality(const std::string& beam_id, int version, VersionQuality* quality,
                        std::vector<int>* tag_ids) const;

  std::string root_;
  StoreOptions options_;
  std::unique_ptr<Catalog> catalog_;
  mutable std::recursive_mutex mutex_;
};

}  // namespace kerf
