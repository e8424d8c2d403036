// `kerf maps`: the per-beam map store from the command line. Parsing and
// printing only; the work is in mapstore/store (MapStore, ImportTslam).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "mapstore/map_file.h"
#include "mapstore/store/map_store.h"
#include "mapstore/store/store_paths.h"
#include "mapstore/store/tslam_import.h"
#include "mapstore/store/version_meta.h"
#include "server/core/atomic_file.h"
#include "server/slam/map_quality.h"
#include "tools/kerf/cli_checks.h"
#include "tools/kerf/commands.h"

namespace kerf::cli {
namespace {

using nlohmann::json;

std::string FormatTime(int64_t unix_seconds) {
  if (unix_seconds <= 0) return "-";
  const std::time_t t = static_cast<std::time_t>(unix_seconds);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buffer[32];
  std::strftime(buffer, sizeof(buffer), "%Y-%m-%d %H:%M", &tm);
  return buffer;
}

// A plain text table: columns padded to their widest cell.
void PrintTable(const std::vector<std::string>& header,
                const std::vector<std::vector<std::string>>& rows) {
  std::vector<size_t> width(header.size());
  for (size_t c = 0; c < header.size(); ++c) width[c] = header[c].size();
  for (const auto& row : rows) {
    for (size_t c = 0; c < row.size() && c < width.size(); ++c) {
      width[c] = std::max(width[c], row[c].size());
    }
  }
  auto print_row = [&](const std::vector<std::string>& row) {
    std::string line;
    for (size_t c = 0; c < row.size(); ++c) {
      line += row[c];
      if (c + 1 < row.size()) line += std::string(width[c] - row[c].size() + 2, ' ');
    }
    std::printf("%s\n", line.c_str());
  };
  print_row(header);
  for (const auto& row : rows) print_row(row);
}

json ToJson(const VersionInfo& v) { return VersionInfoToJson(v); }

json ToJson(const BeamInfo& b) {
  return {{"beam_id", b.beam_id},           {"current_version", b.current_version},
          {"num_versions", b.num_versions}, {"created_unix", b.created_unix},
          {"updated_unix", b.updated_unix}, {"family", b.family},
          {"tag_size_m", b.tag_size},       {"num_markers", b.num_markers},
          {"has_mesh", b.has_mesh}};
}

json ToJson(const VersionQuality& q) {
  return {{"tags", q.tags},
          {"reconstructed", q.reconstructed},
          {"residual_rms_px", q.residual_rms_px >= 0.0 ? json(q.residual_rms_px) : json()}};
}

// CheckMapResiduals' map-wide RMS, < 0 for maps without keyframes.
double MapResidualRms(const BeamMap& map) {
  const MapResidualCheck check = CheckMapResiduals(MapQualityOptions(), map);
  return check.keyframes > 0 ? check.rms_px : -1.0;
}

json ToJson(const std::vector<TagConflict>& conflicts) {
  json out = json::array();
  for (const TagConflict& c : conflicts) {
    out.push_back({{"family", c.family}, {"tag_id", c.tag_id}, {"beams", c.beams}});
  }
  return out;
}

int Fail(const Status& status) {
  std::fprintf(stderr, "kerf maps: %s\n", status.message().c_str());
  return 1;
}

void PrintJson(const json& j) { std::printf("%s\n", j.dump(2).c_str()); }

void WarnConflicts(const std::string& beam, const std::vector<TagConflict>& conflicts) {
  if (conflicts.empty()) return;
  std::string ids;
  for (size_t i = 0; i < conflicts.size() && i < 20; ++i) {
    ids += (i ? " " : "") + std::to_string(conflicts[i].tag_id);
  }
  if (conflicts.size() > 20) ids += " ...";
  std::fprintf(stderr,
               "kerf maps: warning: %zu ids of '%s' are also on other beams (%s); see `kerf maps "
               "conflicts`\n",
               conflicts.size(), beam.c_str(), ids.c_str());
}

struct Options {
  std::string store = DefaultStorePath();
  bool json = false;
  std::string beam;
  std::string file;
  std::string mesh;
  std::string report;
  std::string tool = "kerf maps add";
  std::string camera;
  std::string note;
  bool no_current = false;
  bool replace = false;
  bool refuse_conflicts = false;
  int version = 0;
  std::string output;
  std::string as_beam;
  double tag_size = 0.020;
  std::string family;
  std::vector<int> ids;
  bool repair = false;
  bool rebuild = false;
  int keep = 0;
};

int RunList(MapStore* store, const Options& o) {
  std::vector<BeamInfo> beams;
  if (Status s = store->ListBeams(&beams); !s.ok()) return Fail(s);
  if (o.json) {
    json out = json::array();
    for (const BeamInfo& b : beams) out.push_back(ToJson(b));
    PrintJson(out);
    return 0;
  }
  if (beams.empty()) {
    std::printf("no beams in %s\n", store->root().c_str());
    return 0;
  }
  std::vector<std::vector<std::string>> rows;
  for (const BeamInfo& b : beams) {
    rows.push_back({b.beam_id, "v" + std::to_string(b.current_version),
                    std::to_string(b.num_versions), std::to_string(b.num_markers), b.family,
                    b.has_mesh ? "yes" : "no", FormatTime(b.updated_unix)});
  }
  PrintTable({"BEAM", "CURRENT", "VERSIONS", "MARKERS", "FAMILY", "MESH", "UPDATED (UTC)"}, rows);
  return 0;
}

int RunShow(MapStore* store, const Options& o) {
  BeamInfo beam;
  std::vector<VersionInfo> history;
  if (Status s = store->GetBeam(o.beam, &beam, &history); !s.ok()) return Fail(s);
  std::vector<int> ids;
  BeamMap map;
  if (Status s = store->LoadMap(o.beam, 0, &map); !s.ok()) return Fail(s);
  for (const MapMarker& m : map.markers) ids.push_back(m.id);
  if (o.json) {
    json out = ToJson(beam);
    out["folder"] = store->BeamDir(o.beam);
    out["tag_ids"] = ids;
    out["history"] = json::array();
    for (const VersionInfo& v : history) out["history"].push_back(ToJson(v));
    PrintJson(out);
    return 0;
  }
  std::printf("beam %s: current v%d of %d, %s, %.1f mm tags, %zu markers\nfolder %s\n\n",
              beam.beam_id.c_str(), beam.current_version, beam.num_versions, beam.family.c_str(),
              beam.tag_size * 1000.0, ids.size(), store->BeamDir(o.beam).c_str());
  std::vector<std::vector<std::string>> rows;
  for (const VersionInfo& v : history) {
    rows.push_back({(v.version == beam.current_version ? "* v" : "  v") + std::to_string(v.version),
                    FormatTime(v.created_unix), std::to_string(v.num_markers),
                    std::to_string(v.num_keyframes), v.has_mesh ? "yes" : "no",
                    v.parent_version ? "v" + std::to_string(v.parent_version) : "-",
                    v.tool.empty() ? "-" : v.tool, v.camera.empty() ? "-" : v.camera, v.note});
  }
  PrintTable({"VERSION", "CREATED (UTC)", "MARKERS", "KEYFRAMES", "MESH", "PARENT", "TOOL",
              "CAMERA", "NOTE"},
             rows);
  return 0;
}

int RunAdd(MapStore* store, const Options& o) {
  AddVersionRequest request;
  if (Status s = ReadMapFile(o.file, &request.map); !s.ok()) return Fail(s);
  request.mesh_path = o.mesh;
  if (!o.report.empty()) {
    if (Status s = ReadFileToString(o.report, &request.report_json); !s.ok()) return Fail(s);
  }
  request.tool = o.tool;
  request.camera = o.camera;
  request.note = o.note;
  request.current = o.replace      ? CurrentPolicy::kReplace
                    : o.no_current ? CurrentPolicy::kKeep
                                   : CurrentPolicy::kIfNotWorse;
  // The store compares residuals of versions that recorded one.
  request.residual_rms_px = MapResidualRms(request.map);
  request.conflicts = o.refuse_conflicts ? ConflictPolicy::kRefuse : ConflictPolicy::kWarn;
  AddVersionResult result;
  const Status status = store->AddVersion(o.beam, request, &result);
  if (!status.ok()) return Fail(status);
  if (o.json) {
    PrintJson({{"beam_id", o.beam},
               {"version", result.version},
               {"conflicts", ToJson(result.conflicts)},
               {"made_current", result.made_current},
               {"current_version", result.current_version},
               {"previous_current", result.previous_current},
               {"current_reason", result.current_reason},
               {"coverage", result.coverage},
               {"quality", ToJson(result.quality)},
               {"previous_quality", ToJson(result.previous_quality)}});
  } else {
    std::printf("added %s v%d (%zu markers), %s\n  %s\n", o.beam.c_str(), result.version,
                request.map.markers.size(),
                result.made_current
                    ? "now current"
                    : ("not current (v" + std::to_string(result.current_version) + " is)").c_str(),
                result.current_reason.c_str());
  }
  WarnConflicts(o.beam, result.conflicts);
  return 0;
}

int RunImport(MapStore* store, const Options& o) {
  std::error_code ec;
  const std::string ext = std::filesystem::path(o.file).extension().string();
  const bool tslam = std::filesystem::is_directory(o.file, ec) || ext == ".yml" || ext == ".yaml";
  json out = json::array();
  if (!tslam) {
    std::string beam;
    int versions = 0;
    if (Status s = store->ImportArchive(o.file, o.as_beam, &beam, &versions); !s.ok()) {
      return Fail(s);
    }
    out.push_back({{"beam_id", beam}, {"versions", versions}, {"source", o.file}});
    if (!o.json)
      std::printf("imported %s (%d versions) from %s\n", beam.c_str(), versions, o.file.c_str());
  } else {
    TslamImportOptions options;
    options.tag_size_m = o.tag_size;
    if (!o.family.empty()) options.family = o.family;
    options.beam_id = o.as_beam;
    options.conflicts = o.refuse_conflicts ? ConflictPolicy::kRefuse : ConflictPolicy::kWarn;
    std::vector<TslamImported> imported;
    const Status status = ImportTslam(store, o.file, options, &imported);
    for (const TslamImported& item : imported) {
      out.push_back({{"beam_id", item.beam_id},
                     {"version", item.added.version},
                     {"source", item.source},
                     {"with_mesh", item.with_mesh},
                     {"conflicts", ToJson(item.added.conflicts)}});
      if (!o.json) {
        std::printf("imported %s v%d from %s%s\n", item.beam_id.c_str(), item.added.version,
                    item.source.c_str(), item.with_mesh ? " (with mesh)" : "");
      }
      WarnConflicts(item.beam_id, item.added.conflicts);
    }
    if (!status.ok()) return Fail(status);
  }
  if (o.json) PrintJson(out);
  return 0;
}

int RunOwners(MapStore* store, const Options& o) {
  std::vector<TagOwner> owners;
  if (Status s = store->Owners(o.family, o.ids, &owners); !s.ok()) return Fail(s);
  std::vector<BeamCandidate> candidates;
  if (Status s = store->IdentifyBeam(o.family, o.ids, &candidates); !s.ok()) return Fail(s);
  if (o.json) {
    json jo = json::array();
    for (const TagOwner& t : owners) {
      jo.push_back({{"tag_id", t.tag_id},
                    {"family", t.family},
                    {"beam_id", t.beam_id},
                    {"version", t.version}});
    }
    json jc = json::array();
    for (const BeamCandidate& c : candidates) {
      jc.push_back(
          {{"beam_id", c.beam_id}, {"version", c.version}, {"matched_ids", c.matched_ids}});
    }
    PrintJson({{"owners", jo}, {"candidates", jc}});
    return 0;
  }
  std::vector<std::vector<std::string>> rows;
  for (int id : o.ids) {
    bool any = false;
    for (const TagOwner& t : owners) {
      if (t.tag_id != id) continue;
      rows.push_back({std::to_string(id), t.family, t.beam_id, "v" + std::to_string(t.version)});
      any = true;
    }
    if (!any) rows.push_back({std::to_string(id), "-", "(no beam)", "-"});
  }
  PrintTable({"ID", "FAMILY", "BEAM", "VERSION"}, rows);
  if (!candidates.empty()) {
    std::printf("\nbest match: %s (%d of %zu ids)\n", candidates[0].beam_id.c_str(),
                candidates[0].matched_ids, o.ids.size());
  }
  return 0;
}

int RunConflicts(MapStore* store, const Options& o) {
  std::vector<TagConflict> conflicts;
  if (Status s = store->Conflicts(&conflicts); !s.ok()) return Fail(s);
  if (o.json) {
    PrintJson(ToJson(conflicts));
    return 0;
  }
  if (conflicts.empty()) {
    std::printf("no tag id is used by two beams\n");
    return 0;
  }
  std::vector<std::vector<std::string>> rows;
  for (const TagConflict& c : conflicts) {
    std::string beams;
    for (const std::string& b : c.beams) beams += (beams.empty() ? "" : " ") + b;
    rows.push_back({c.family, std::to_string(c.tag_id), beams});
  }
  PrintTable({"FAMILY", "ID", "BEAMS"}, rows);
  std::printf("\n%zu ids are shared between beams\n", conflicts.size());
  return 0;
}

int RunCheck(MapStore* store, const Options& o) {
  CheckReport rebuilt;
  if (o.rebuild) {
    if (Status s = store->RebuildCatalogue(&rebuilt); !s.ok()) return Fail(s);
  }
  CheckReport report;
  if (Status s = store->Check(o.repair, &report); !s.ok()) return Fail(s);
  report.problems.insert(report.problems.begin(), rebuilt.problems.begin(), rebuilt.problems.end());
  report.repairs.insert(report.repairs.begin(), rebuilt.repairs.begin(), rebuilt.repairs.end());
  CheckReport after = report;
  if (o.repair && (!report.ok() || !report.leftovers.empty())) {
    if (Status s = store->Check(false, &after); !s.ok()) return Fail(s);
  }
  if (o.json) {
    PrintJson({{"ok", after.ok()},
               {"versions_checked", report.versions_checked},
               {"problems", report.problems},
               {"leftovers", report.leftovers},
               {"repairs", report.repairs},
               {"remaining", after.problems}});
  } else {
    for (const std::string& p : report.problems) std::printf("problem: %s\n", p.c_str());
    for (const std::string& l : report.leftovers) std::printf("leftover: %s\n", l.c_str());
    for (const std::string& r : report.repairs) std::printf("repaired: %s\n", r.c_str());
    std::string verdict =
        after.ok() ? (report.ok() ? "store is consistent" : "store repaired")
                   : (o.repair ? "problems remain" : "problems found (run with --repair)");
    if (after.ok() && !o.repair && !report.leftovers.empty()) {
      verdict += " (" + std::to_string(report.leftovers.size()) +
                 " leftovers of interrupted writes: never read; the next add of the beam or "
                 "--repair removes them)";
    }
    std::printf("%d versions checked: %s\n", report.versions_checked, verdict.c_str());
  }
  return after.ok() ? 0 : 1;
}

int RunGc(MapStore* store, const Options& o) {
  GcReport report;
  if (Status s = store->Gc(o.keep, &report); !s.ok()) return Fail(s);
  if (o.json) {
    PrintJson({{"removed", report.removed}, {"trash_emptied", report.trash_emptied}});
  } else {
    for (const std::string& r : report.removed) std::printf("removed %s\n", r.c_str());
    std::printf("gc: %zu versions removed, %d trash entries emptied\n", report.removed.size(),
                report.trash_emptied);
  }
  return 0;
}

}  // namespace

int RunMaps(int argc, char** argv) {
  CLI::App app{
      "The per-beam map store: versioned maps and meshes, and which beam owns which tag ids.\n"
      "Store: --store, else $KERF_STORE, else ~/.local/share/kerf/store.",
      "kerf maps"};
  Options o;
  app.add_option("--store", o.store, "store folder")->capture_default_str();
  app.add_flag("--json", o.json, "print JSON instead of tables");
  app.require_subcommand(1);
  app.fallthrough();

  CLI::App* list = app.add_subcommand("list", "list the beams with their current versions");
  CLI::App* show = app.add_subcommand("show", "a beam and its version history");
  show->add_option("beam", o.beam, "beam id")->required();
  CLI::App* add = app.add_subcommand("add", "add a map (.kmap) as a new version of a beam");
  add->add_option("beam", o.beam, "beam id (letters, digits, _ - .)")->required();
  add->add_option("map", o.file, "map file (.kmap)")->required()->check(CLI::ExistingFile);
  add->add_option("--mesh", o.mesh, "mesh (PLY) of this version")->check(CLI::ExistingFile);
  add->add_option("--report", o.report, "reconstruction report (JSON)")->check(CLI::ExistingFile);
  add->add_option("--tool", o.tool, "who made the map")->capture_default_str();
  add->add_option("--camera", o.camera, "camera / calibration the map was made with");
  add->add_option("--note", o.note, "free-text note");
  add->add_flag("--no-current", o.no_current, "keep the current version as it is");
  add->add_flag("--replace", o.replace,
                "make the new version current even when it is worse than the current one (by "
                "default it becomes current only when at least as good: tags, coverage, mesh, "
                "residuals)")
      ->excludes("--no-current");
  add->add_flag("--refuse-conflicts", o.refuse_conflicts,
                "fail when another beam already owns one of the map's ids");
  CLI::App* set_current = app.add_subcommand("set-current", "make a stored version current");
  set_current->add_option("beam", o.beam, "beam id")->required();
  set_current->add_option("version", o.version, "version number")
      ->required()
      ->check(CLI::PositiveNumber);
  CLI::App* rm = app.add_subcommand("rm", "remove a beam (moved to the store's trash until gc)");
  rm->add_option("beam", o.beam, "beam id")->required();
  CLI::App* exp = app.add_subcommand("export", "write a beam, all versions, to one archive");
  exp->add_option("beam", o.beam, "beam id")->required();
  exp->add_option("-o,--output", o.output, "archive file (.kbeam)")->required();
  CLI::App* imp = app.add_subcommand(
      "import", "import a beam archive (.kbeam), a TSLAM marker YAML or a TSLAM-style folder");
  imp->add_option("file", o.file, "archive, .yml or folder")->required()->check(CLI::ExistingPath);
  imp->add_option("--as", o.as_beam, "beam id to import as (default: archive's / file stem)");
  imp->add_option("--tag-size", o.tag_size, "TSLAM YAML: metres per unit (tag side)")
      ->capture_default_str()
      ->check(FinitePositive());
  imp->add_option("--family", o.family, "TSLAM YAML: marker family (default stag-hd11)");
  imp->add_flag("--refuse-conflicts", o.refuse_conflicts,
                "fail when another beam already owns one of the ids");
  CLI::App* owners = app.add_subcommand("owners", "which beams own these tag ids");
  owners->add_option("ids", o.ids, "tag ids")->required();
  owners->add_option("--family", o.family, "only this marker family");
  CLI::App* conflicts = app.add_subcommand("conflicts", "tag ids that two beams both use");
  CLI::App* check = app.add_subcommand(
      "check",
      "verify the store (fsck); exit 1 on problems (leftovers of interrupted writes are listed, "
      "not problems)");
  check->add_flag("--repair", o.repair,
                  "remove leftovers of interrupted writes, finish an interrupted rm, move broken "
                  "versions to trash");
  check->add_flag("--rebuild", o.rebuild,
                  "first re-register beam folders the catalogue lost (after deleting a damaged "
                  "catalog.sqlite)");
  CLI::App* gc = app.add_subcommand("gc", "drop old versions beyond the retention, empty trash");
  gc->add_option("--keep", o.keep, "versions to keep per beam (default 10)")
      ->check(CLI::PositiveNumber);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }

  StoreOptions store_options;
  std::unique_ptr<MapStore> store;
  if (Status s = MapStore::Open(o.store, store_options, &store); !s.ok()) return Fail(s);

  if (*list) return RunList(store.get(), o);
  if (*show) return RunShow(store.get(), o);
  if (*add) return RunAdd(store.get(), o);
  if (*set_current) {
    if (Status s = store->SetCurrent(o.beam, o.version); !s.ok()) return Fail(s);
    if (o.json) {
      PrintJson({{"beam_id", o.beam}, {"current_version", o.version}});
    } else {
      std::printf("%s: current version is now v%d\n", o.beam.c_str(), o.version);
    }
    return 0;
  }
  if (*rm) {
    std::string trash;
    if (Status s = store->RemoveBeam(o.beam, &trash); !s.ok()) return Fail(s);
    if (o.json) {
      PrintJson({{"beam_id", o.beam}, {"trash", trash}});
    } else {
      std::printf("removed %s (kept in %s until `kerf maps gc`)\n", o.beam.c_str(), trash.c_str());
    }
    return 0;
  }
  if (*exp) {
    if (Status s = store->ExportBeam(o.beam, o.output); !s.ok()) return Fail(s);
    if (o.json) {
      PrintJson({{"beam_id", o.beam}, {"archive", o.output}});
    } else {
      std::printf("exported %s to %s\n", o.beam.c_str(), o.output.c_str());
    }
    return 0;
  }
  if (*imp) return RunImport(store.get(), o);
  if (*owners) return RunOwners(store.get(), o);
  if (*conflicts) return RunConflicts(store.get(), o);
  if (*check) return RunCheck(store.get(), o);
  if (*gc) return RunGc(store.get(), o);
  return 2;
}

}  // namespace kerf::cli
