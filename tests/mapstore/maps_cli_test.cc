// `kerf maps` end to end: kerf::cli::RunMaps (what the binary's dispatch
// table calls) on a temporary store, with stdout and stderr captured.
#include <fcntl.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "mapstore/map_file.h"
#include "server/core/atomic_file.h"
#include "tests/mapstore/store_test_util.h"
#include "tests/support/test_env.h"
#include "tools/kerf/commands.h"

namespace kerf {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct CliRun {
  int code = -1;
  std::string out;  // stdout and stderr
};

class MapsCli : public ::testing::Test {
 protected:
  void SetUp() override { store_ = (testing::TempDir() / "store").string(); }

  // Runs `kerf maps --store <store> args...`.
  CliRun Kerf(std::vector<std::string> args) {
    args.insert(args.begin(), {"maps", "--store", store_});
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    const std::string capture = (testing::TempDir() / "cli-output.txt").string();
    std::fflush(stdout);
    std::fflush(stderr);
    const int saved_out = dup(1);
    const int saved_err = dup(2);
    const int fd = open(capture.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(fd, 1);
    dup2(fd, 2);
    close(fd);
    CliRun run;
    run.code = cli::RunMaps(static_cast<int>(args.size()), argv.data());
    std::fflush(stdout);
    std::fflush(stderr);
    dup2(saved_out, 1);
    dup2(saved_err, 2);
    close(saved_out);
    close(saved_err);
    EXPECT_TRUE(ReadFileToString(capture, &run.out).ok());
    return run;
  }
  // The same from one line: words split at spaces, '...' quotes a word.
  static std::vector<std::string> Split(const std::string& line) {
    std::vector<std::string> words;
    std::string word;
    bool quoted = false, any = false;
    for (char c : line) {
      if (c == '\'') {
        quoted = !quoted;
        any = true;
      } else if (c == ' ' && !quoted) {
        if (any) words.push_back(word);
        word.clear();
        any = false;
      } else {
        word += c;
        any = true;
      }
    }
    if (any) words.push_back(word);
    return words;
  }
  CliRun Kerf(const std::string& line) { return Kerf(Split(line)); }
  CliRun Kerf(const char* line) { return Kerf(Split(line)); }
  json KerfJson(const std::string& line) { return KerfJson(Split(line)); }
  json KerfJson(const char* line) { return KerfJson(Split(line)); }
  json KerfJson(std::vector<std::string> args) {
    args.insert(args.begin(), "--json");
    const CliRun run = Kerf(args);
    EXPECT_EQ(run.code, 0) << args[1] << "\n" << run.out;
    return json::parse(run.out, nullptr, /*allow_exceptions=*/false);
  }
  std::string store_;
};

TEST_F(MapsCli, ImportQueryAndMaintain) {
  const fs::path real = testing::SharedDataDir() / "tslam-scans" / "real";
  CliRun run = Kerf("import '" + real.string() + "'");
  ASSERT_EQ(run.code, 0) << run.out;
  EXPECT_NE(run.out.find("imported mid_map v1"), std::string::npos) << run.out;

  json beams = KerfJson("list");
  ASSERT_EQ(beams.size(), 4u);
  EXPECT_EQ(beams[3]["beam_id"], "mid_map");
  EXPECT_EQ(beams[3]["num_markers"], 95);

  json owners = KerfJson("owners 100 101 102");
  ASSERT_EQ(owners["candidates"].size(), 1u);
  EXPECT_EQ(owners["candidates"][0]["beam_id"], "mid_map");
  EXPECT_EQ(owners["candidates"][0]["matched_ids"], 3);

  json conflicts = KerfJson("conflicts");
  ASSERT_EQ(conflicts.size(), 2u);  // long_map and medium_cut share two ids
  EXPECT_EQ(conflicts[0]["beams"], json({"long_map", "medium_cut"}));

  // add a .kmap with a mesh as version 2 of mid_map, then roll back
  const fs::path kmap = testing::TempDir() / "beam.kmap";
  ASSERT_TRUE(WriteMapFile(kmap.string(), testing::MakeStoreMap(100, 5)).ok());
  const fs::path ply = testing::TempDir() / "beam.ply";
  {
    std::ofstream out(ply);
    // A closed 1 m x 0.1 m x 0.1 m box (the store refuses meshes that are no solid).
    out << "ply\nformat ascii 1.0\nelement vertex 8\nproperty float x\nproperty float y\n"
           "property float z\nelement face 12\nproperty list uchar int vertex_indices\nend_header\n"
           "0 0 0\n1 0 0\n1 0.1 0\n0 0.1 0\n0 0 0.1\n1 0 0.1\n1 0.1 0.1\n0 0.1 0.1\n"
           "3 0 2 1\n3 0 3 2\n3 4 5 6\n3 4 6 7\n3 0 1 5\n3 0 5 4\n"
           "3 3 7 6\n3 3 6 2\n3 0 4 7\n3 0 7 3\n3 1 2 6\n3 1 6 5\n";
  }
  // (A 5-tag rescan of a 95-tag beam is worse: --replace makes it current.)
  run = Kerf("add mid_map '" + kmap.string() + "' --mesh '" + ply.string() +
             "' --note rescan --replace");
  ASSERT_EQ(run.code, 0) << run.out;
  EXPECT_NE(run.out.find("added mid_map v2"), std::string::npos) << run.out;
  EXPECT_NE(run.out.find("now current"), std::string::npos) << run.out;
  json show = KerfJson("show mid_map");
  EXPECT_EQ(show["current_version"], 2);
  ASSERT_EQ(show["history"].size(), 2u);
  EXPECT_EQ(show["history"][1]["note"], "rescan");
  EXPECT_EQ(show["history"][1]["has_mesh"], true);
  EXPECT_EQ(show["tag_ids"], json({100, 101, 102, 103, 104}));
  ASSERT_EQ(Kerf("set-current mid_map 1").code, 0);
  EXPECT_EQ(KerfJson("show mid_map")["num_markers"], 95);
  EXPECT_NE(Kerf("set-current mid_map 9").code, 0);

  // export, rm, import round trip
  const std::string archive = (testing::TempDir() / "mid.kbeam").string();
  ASSERT_EQ(Kerf("export mid_map -o '" + archive + "'").code, 0);
  ASSERT_EQ(Kerf("rm mid_map").code, 0);
  EXPECT_EQ(KerfJson("list").size(), 3u);
  run = Kerf("import '" + archive + "'");
  ASSERT_EQ(run.code, 0) << run.out;
  show = KerfJson("show mid_map");
  EXPECT_EQ(show["current_version"], 1);
  EXPECT_EQ(show["history"].size(), 2u);

  // check: consistent, then a damaged map is found (exit 1, names the file) and repaired
  run = Kerf("check");
  EXPECT_EQ(run.code, 0) << run.out;
  const fs::path map1 = fs::path(store_) / "beams" / "mid_map" / "v000001" / "map.kmap";
  fs::resize_file(map1, 100);
  run = Kerf("check");
  EXPECT_EQ(run.code, 1) << run.out;
  EXPECT_NE(run.out.find(map1.string()), std::string::npos) << run.out;
  run = Kerf("check --repair");
  EXPECT_EQ(run.code, 0) << run.out;
  EXPECT_EQ(KerfJson("show mid_map")["current_version"], 2);

  // A lost catalogue: check --rebuild brings the beams back from their folders.
  for (const char* f : {"catalog.sqlite", "catalog.sqlite-wal", "catalog.sqlite-shm"}) {
    fs::remove(fs::path(store_) / f);
  }
  EXPECT_EQ(KerfJson("list").size(), 0u);
  run = Kerf("check --rebuild --repair");
  EXPECT_EQ(run.code, 0) << run.out;
  EXPECT_NE(run.out.find("restored beam 'mid_map'"), std::string::npos) << run.out;
  EXPECT_EQ(KerfJson("list").size(), 4u);
  EXPECT_EQ(KerfJson("owners 100")["candidates"][0]["beam_id"], "mid_map");

  json gc = KerfJson("gc --keep 1");
  EXPECT_EQ(gc["trash_emptied"], 2);  // the rm'd beam and the broken version
}

// #13: a worse map never silently replaces the current one. `kerf maps add`
// keeps the better version current and says why with the numbers (text and
// --json); --replace overrides, --no-current keeps.
TEST_F(MapsCli, AddKeepsTheBetterVersionCurrentAndSaysWhy) {
  const fs::path full = testing::TempDir() / "full.kmap";
  const fs::path part = testing::TempDir() / "part.kmap";
  ASSERT_TRUE(WriteMapFile(full.string(), testing::MakeStoreMap(0, 50)).ok());
  ASSERT_TRUE(WriteMapFile(part.string(), testing::MakeStoreMap(0, 20)).ok());
  CliRun run = Kerf("add b '" + full.string() + "'");
  ASSERT_EQ(run.code, 0) << run.out;
  EXPECT_NE(run.out.find("first version"), std::string::npos) << run.out;
  run = Kerf("add b '" + part.string() + "'");
  ASSERT_EQ(run.code, 0) << run.out;
  EXPECT_NE(run.out.find("added b v2 (20 markers), not current (v1 is)"), std::string::npos)
      << run.out;
  EXPECT_NE(run.out.find("v1 stays current: v2 is worse: 20 tags, fewer than 49"),
            std::string::npos)
      << run.out;
  EXPECT_NE(run.out.find("covers 40.0 %"), std::string::npos) << run.out;
  EXPECT_EQ(KerfJson("show b")["current_version"], 1);
  json added = KerfJson("add b '" + part.string() + "'");
  EXPECT_EQ(added["version"], 3);
  EXPECT_EQ(added["made_current"], false);
  EXPECT_EQ(added["current_version"], 1);
  EXPECT_EQ(added["quality"]["tags"], 20);
  EXPECT_EQ(added["previous_quality"]["tags"], 50);
  EXPECT_DOUBLE_EQ(added["coverage"].get<double>(), 0.4);
  // These synthetic maps carry no calibration: their residual is not
  // measured (null), and the other measures decide.
  EXPECT_TRUE(added["quality"]["residual_rms_px"].is_null()) << added.dump();
  run = Kerf("add b '" + part.string() + "' --replace");
  ASSERT_EQ(run.code, 0) << run.out;
  EXPECT_NE(run.out.find("now current"), std::string::npos) << run.out;
  EXPECT_NE(run.out.find("although it is worse"), std::string::npos) << run.out;
  EXPECT_EQ(KerfJson("show b")["current_version"], 4);
  run = Kerf("add b '" + full.string() + "' --no-current");
  ASSERT_EQ(run.code, 0) << run.out;
  EXPECT_NE(run.out.find("v4 stays current as requested"), std::string::npos) << run.out;
  EXPECT_NE(Kerf("add b '" + full.string() + "' --no-current --replace").code, 0);
}

TEST_F(MapsCli, BadInputGivesClearErrors) {
  const fs::path junk = testing::TempDir() / "junk.kmap";
  { std::ofstream(junk) << "definitely not a map"; }
  CliRun run = Kerf("add b '" + junk.string() + "'");
  EXPECT_EQ(run.code, 1);
  EXPECT_NE(run.out.find("junk.kmap: not a Kerf map"), std::string::npos) << run.out;
  run = Kerf("show nothing");
  EXPECT_EQ(run.code, 1);
  EXPECT_NE(run.out.find("'nothing' is not in the store"), std::string::npos) << run.out;
  run = Kerf("import '" + junk.string() + "'");
  EXPECT_EQ(run.code, 1);
  EXPECT_NE(run.out.find("not a Kerf beam archive"), std::string::npos) << run.out;
  run = Kerf("frobnicate");
  EXPECT_NE(run.code, 0);
  run = Kerf("--help");
  EXPECT_EQ(run.code, 0);
  EXPECT_NE(run.out.find("owners"), std::string::npos);
  // A store path that cannot be created.
  const std::string saved = store_;
  store_ = "/proc/kerf-store";
  run = Kerf("list");
  EXPECT_EQ(run.code, 1);
  EXPECT_NE(run.out.find("/proc/kerf-store"), std::string::npos) << run.out;
  store_ = saved;
}

}  // namespace
}  // namespace kerf
