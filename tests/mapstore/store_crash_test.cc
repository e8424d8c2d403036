// Crash safety: a writer process is SIGKILLed at every step of an add (fault
// injection) and at random moments; after each kill the store must be
// consistent, the previous version must still load, and the new version must
// be either fully there (killed after the commit) or absent.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <random>
#include <thread>

#include "mapstore/store/fault_injection.h"
#include "mapstore/store/map_store.h"
#include "tests/mapstore/store_test_util.h"
#include "tests/support/test_env.h"

namespace kerf {
namespace {

namespace fs = std::filesystem;
using testing::ExpectConsistent;
using testing::MakeStoreMap;

// In the child: open the store, add one version, exit. Never returns.
[[noreturn]] void ChildAdd(const std::string& root, const std::string& fault_point, int64_t stamp,
                           int num_adds) {
  SetFaultPoint(fault_point);
  std::unique_ptr<MapStore> store;
  if (!MapStore::Open(root, StoreOptions(), &store).ok()) _exit(3);
  for (int i = 0; i < num_adds; ++i) {
    AddVersionRequest request;
    request.map = MakeStoreMap(static_cast<int>(stamp % 50), 20, stamp + i);
    request.current = CurrentPolicy::kReplace;  // each add replaces: what is tested is the crash
    AddVersionResult result;
    if (!store->AddVersion("beam", request, &result).ok()) _exit(4);
  }
  _exit(0);
}

int CurrentVersion(MapStore* store, int64_t* stamp) {
  BeamInfo info;
  if (!store->GetBeam("beam", &info, nullptr).ok()) return 0;
  BeamMap map;
  EXPECT_TRUE(store->LoadMap("beam", 0, &map).ok());
  *stamp = map.created_unix;
  return info.current_version;
}

TEST(StoreCrash, KillAtEveryStepOfAdd) {
  const std::string root = (testing::TempDir() / "store").string();
  std::unique_ptr<MapStore> store;
  ASSERT_TRUE(MapStore::Open(root, StoreOptions(), &store).ok());
  {
    AddVersionRequest request;
    request.map = MakeStoreMap(0, 20, 1000);
    AddVersionResult result;
    ASSERT_TRUE(store->AddVersion("beam", request, &result).ok());
  }
  const char* kPoints[] = {"add:map_staged", "add:staged", "add:renamed", "add:before_commit",
                           "add:committed"};
  constexpr int kRepetitions = 110;
  for (int rep = 0; rep < kRepetitions; ++rep) {
    const std::string point = kPoints[rep % 5];
    int64_t stamp_before = 0;
    const int version_before = CurrentVersion(store.get(), &stamp_before);
    const int64_t stamp = 2000 + rep;
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) ChildAdd(root, point, stamp, 1);
    int wstatus = 0;
    ASSERT_EQ(waitpid(pid, &wstatus, 0), pid);
    ASSERT_TRUE(WIFSIGNALED(wstatus) && WTERMSIG(wstatus) == SIGKILL)
        << point << ": the writer was not killed (status " << wstatus << ")";

    const std::string when = "after a kill at " + point + " (rep " + std::to_string(rep) + ")";
    ExpectConsistent(store.get(), when, /*allow_orphans=*/true);
    // #13 "Seen" 7: a kill must not leave `kerf maps check` failing: what
    // the writer left is a leftover, not a problem.
    CheckReport check;
    ASSERT_TRUE(store->Check(false, &check).ok());
    EXPECT_TRUE(check.ok()) << when << ": " << (check.problems.empty() ? "" : check.problems[0]);
    int64_t stamp_after = 0;
    const int version_after = CurrentVersion(store.get(), &stamp_after);
    if (point == "add:committed") {
      EXPECT_EQ(version_after, version_before + 1) << when;
      EXPECT_EQ(stamp_after, stamp) << when;
    } else {
      EXPECT_EQ(version_after, version_before) << when;
      EXPECT_EQ(stamp_after, stamp_before) << when;
    }
    BeamMap previous;  // the version before the crash always loads
    ASSERT_TRUE(store->LoadMap("beam", version_before, &previous).ok()) << when;
    EXPECT_EQ(previous.created_unix, stamp_before) << when;
    if (rep % 10 == 9) {  // repair now and then; afterwards nothing at all is left over
      CheckReport report;
      ASSERT_TRUE(store->Check(true, &report).ok());
      ExpectConsistent(store.get(), when + ", repaired");
    }
  }
  // An ordinary add after all that works and continues the numbering.
  AddVersionRequest request;
  request.map = MakeStoreMap(0, 5, 9999);
  AddVersionResult result;
  ASSERT_TRUE(store->AddVersion("beam", request, &result).ok());
  std::vector<VersionInfo> history;
  BeamInfo info;
  ASSERT_TRUE(store->GetBeam("beam", &info, &history).ok());
  EXPECT_EQ(static_cast<int>(history.size()), 1 + kRepetitions / 5 + 1);
  EXPECT_EQ(history.back().version, result.version);
}

TEST(StoreCrash, KillAtRandomMoments) {
  const std::string root = (testing::TempDir() / "store").string();
  std::unique_ptr<MapStore> store;
  ASSERT_TRUE(MapStore::Open(root, StoreOptions(), &store).ok());
  std::mt19937 rng(1234);
  int killed = 0;
  for (int rep = 0; rep < 40; ++rep) {
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) ChildAdd(root, "", 100000 + 100 * rep, 50);
    std::this_thread::sleep_for(std::chrono::microseconds(rng() % 30000));
    kill(pid, SIGKILL);
    int wstatus = 0;
    ASSERT_EQ(waitpid(pid, &wstatus, 0), pid);
    if (WIFSIGNALED(wstatus)) ++killed;
    const std::string when = "after a random kill (rep " + std::to_string(rep) + ")";
    ExpectConsistent(store.get(), when, /*allow_orphans=*/true);
    CheckReport check;
    ASSERT_TRUE(store->Check(false, &check).ok());
    EXPECT_TRUE(check.ok()) << when << ": " << (check.problems.empty() ? "" : check.problems[0]);
    // Every committed version loads, and versions are numbered without gaps.
    BeamInfo info;
    std::vector<VersionInfo> history;
    if (!store->GetBeam("beam", &info, &history).ok()) continue;  // killed before the first commit
    for (size_t i = 0; i < history.size(); ++i) {
      EXPECT_EQ(history[i].version, static_cast<int>(i) + 1) << when;
      BeamMap map;
      ASSERT_TRUE(store->LoadMap("beam", history[i].version, &map).ok()) << when;
    }
  }
  EXPECT_GT(killed, 20);  // most kills landed while the child was still writing
  CheckReport report;
  ASSERT_TRUE(store->Check(true, &report).ok());
  ExpectConsistent(store.get(), "after the final repair");
}

// Runs `body` in a child armed with `point`; expects it to die by SIGKILL there.
template <typename Body>
void KillChildAt(const std::string& root, const std::string& point, Body body) {
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    SetFaultPoint(point);
    std::unique_ptr<MapStore> store;
    if (!MapStore::Open(root, StoreOptions(), &store).ok()) _exit(3);
    body(store.get());
    _exit(0);
  }
  int wstatus = 0;
  ASSERT_EQ(waitpid(pid, &wstatus, 0), pid);
  ASSERT_TRUE(WIFSIGNALED(wstatus) && WTERMSIG(wstatus) == SIGKILL) << point;
}

// #13 "Seen" 7: a stale staging folder (or an uncommitted version folder)
// left by a killed add is removed by the next add of the beam, as the docs
// say; before, staging folders stayed until check --repair.
TEST(StoreCrash, TheNextAddRemovesWhatAKilledAddLeft) {
  const std::string root = (testing::TempDir() / "store").string();
  std::unique_ptr<MapStore> store;
  ASSERT_TRUE(MapStore::Open(root, StoreOptions(), &store).ok());
  AddVersionRequest request;
  request.map = MakeStoreMap(0, 20, 1000);
  AddVersionResult result;
  ASSERT_TRUE(store->AddVersion("beam", request, &result).ok());
  for (const char* point : {"add:map_staged", "add:staged", "add:renamed", "add:before_commit"}) {
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) ChildAdd(root, point, 5000, 1);
    int wstatus = 0;
    ASSERT_EQ(waitpid(pid, &wstatus, 0), pid);
    ASSERT_TRUE(WIFSIGNALED(wstatus)) << point;
    CheckReport report;
    ASSERT_TRUE(store->Check(false, &report).ok());
    EXPECT_TRUE(report.ok()) << point;
    EXPECT_EQ(report.leftovers.size(), 1u) << point;
    request.map = MakeStoreMap(0, 20, 6000);
    ASSERT_TRUE(store->AddVersion("beam", request, &result).ok()) << point;
    ExpectConsistent(store.get(), std::string("an add after a kill at ") + point);
    EXPECT_TRUE(fs::is_empty(fs::path(root) / "staging")) << point;
  }
}

TEST(StoreCrash, KillDuringFirstAddRmAndGc) {
  const std::string root = (testing::TempDir() / "store").string();
  std::unique_ptr<MapStore> store;
  ASSERT_TRUE(MapStore::Open(root, StoreOptions(), &store).ok());
  auto add = [](MapStore* s, const std::string& beam, int64_t stamp) {
    AddVersionRequest request;
    request.map = MakeStoreMap(0, 4, stamp);
    AddVersionResult result;
    return s->AddVersion(beam, request, &result).ok();
  };

  // The first add of a new beam dies after its folder is in place: no beam.
  KillChildAt(root, "add:renamed", [&](MapStore* s) { add(s, "new", 1); });
  ExpectConsistent(store.get(), "after a killed first add", /*allow_orphans=*/true);
  BeamInfo info;
  // ... or before its version is in the folder: an empty uncatalogued folder
  // is a leftover of that add too, not a lost catalogue (a loaded machine's
  // random kills land there).
  KillChildAt(root, "add:beam_folder", [&](MapStore* s) { add(s, "virgin", 1); });
  ExpectConsistent(store.get(), "after a first add killed before its version folder",
                   /*allow_orphans=*/true);
  {
    CheckReport report;
    ASSERT_TRUE(store->Check(false, &report).ok());
    EXPECT_TRUE(report.ok()) << report.problems[0];
    EXPECT_EQ(report.leftovers.size(), 3u);  // new: its version 1; virgin: its folder, its staging
  }
  {
    // Repair clears what the killed first adds left, staging included (it
    // kept virgin's staging while virgin had no catalogue row).
    const std::string copy = (testing::TempDir() / "copy").string();
    fs::copy(root, copy, fs::copy_options::recursive);
    std::unique_ptr<MapStore> other;
    ASSERT_TRUE(MapStore::Open(copy, StoreOptions(), &other).ok());
    CheckReport repaired;
    ASSERT_TRUE(other->Check(true, &repaired).ok());
    ExpectConsistent(other.get(), "after repairing killed first adds");
  }
  ASSERT_TRUE(add(store.get(), "virgin", 2));
  ASSERT_TRUE(store->GetBeam("virgin", &info, nullptr).ok());
  EXPECT_EQ(info.current_version, 1);
  EXPECT_FALSE(store->GetBeam("new", &info, nullptr).ok());
  ASSERT_TRUE(add(store.get(), "new", 2));  // works, starts at version 1
  ASSERT_TRUE(store->GetBeam("new", &info, nullptr).ok());
  EXPECT_EQ(info.current_version, 1);

  // rm dies between its commit and moving the folder: the beam is gone from
  // the catalogue and its files end up in the trash after repair, not lost.
  // Check names it an unfinished rm (#13 "Seen" 7: it said "an add that did
  // not commit").
  ASSERT_TRUE(add(store.get(), "doomed", 3));
  KillChildAt(root, "rm:committed", [&](MapStore* s) {
    std::string trash;
    (void)s->RemoveBeam("doomed", &trash);
  });
  ExpectConsistent(store.get(), "after a killed rm", /*allow_orphans=*/true);
  EXPECT_FALSE(store->GetBeam("doomed", &info, nullptr).ok());
  CheckReport report;
  ASSERT_TRUE(store->Check(false, &report).ok());
  EXPECT_TRUE(report.ok());
  ASSERT_EQ(report.leftovers.size(), 1u);
  EXPECT_NE(report.leftovers[0].find("an rm of 'doomed' that did not finish"), std::string::npos)
      << report.leftovers[0];
  EXPECT_EQ(report.leftovers[0].find("add"), std::string::npos) << report.leftovers[0];
  // A catalogue rebuild must not bring the removed beam back.
  CheckReport rebuilt;
  ASSERT_TRUE(store->RebuildCatalogue(&rebuilt).ok());
  EXPECT_FALSE(store->GetBeam("doomed", &info, nullptr).ok());
  ASSERT_TRUE(store->Check(true, &report).ok());
  ExpectConsistent(store.get(), "after a killed rm, repaired");
  bool in_trash = false;
  for (const auto& entry : fs::directory_iterator(fs::path(root) / "trash")) {
    in_trash |= entry.path().filename().string().rfind("doomed+", 0) == 0 &&
                fs::exists(entry.path() / "v000001" / "map.kmap");
  }
  EXPECT_TRUE(in_trash);

  // rm dies before its commit: the beam is intact; the next add clears the
  // reservation it left. rm dies after moving the folder: only its mark is
  // left, which repair removes.
  ASSERT_TRUE(add(store.get(), "kept", 4));
  KillChildAt(root, "rm:reserved", [&](MapStore* s) {
    std::string trash;
    (void)s->RemoveBeam("kept", &trash);
  });
  ASSERT_TRUE(store->GetBeam("kept", &info, nullptr).ok());
  ASSERT_TRUE(store->Check(false, &report).ok());
  EXPECT_TRUE(report.ok());
  ASSERT_EQ(report.leftovers.size(), 1u);
  EXPECT_NE(report.leftovers[0].find("did not commit (the beam is intact)"), std::string::npos)
      << report.leftovers[0];
  ASSERT_TRUE(add(store.get(), "kept", 5));
  ExpectConsistent(store.get(), "an add after a killed rm");  // no leftovers at all
  KillChildAt(root, "rm:moved", [&](MapStore* s) {
    std::string trash;
    (void)s->RemoveBeam("kept", &trash);
  });
  EXPECT_FALSE(store->GetBeam("kept", &info, nullptr).ok());
  ExpectConsistent(store.get(), "after an rm killed at its end", /*allow_orphans=*/true);
  ASSERT_TRUE(store->Check(true, &report).ok());
  ExpectConsistent(store.get(), "after an rm killed at its end, repaired");

  // gc dies after dropping the rows: the kept versions load, leftovers are orphans.
  for (int v = 0; v < 3; ++v) ASSERT_TRUE(add(store.get(), "g", 10 + v));
  KillChildAt(root, "gc:committed", [&](MapStore* s) {
    GcReport gc;
    (void)s->Gc(1, &gc);
  });
  ExpectConsistent(store.get(), "after a killed gc", /*allow_orphans=*/true);
  std::vector<VersionInfo> history;
  ASSERT_TRUE(store->GetBeam("g", &info, &history).ok());
  EXPECT_EQ(history.size(), 1u);
  BeamMap map;
  ASSERT_TRUE(store->LoadMap("g", 0, &map).ok());
  EXPECT_EQ(map.created_unix, 12);
  ASSERT_TRUE(store->Check(true, &report).ok());
  ExpectConsistent(store.get(), "after a killed gc, repaired");
}

}  // namespace
}  // namespace kerf
