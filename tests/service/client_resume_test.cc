// Clients across server restarts and faults (#13 "Seen" 6), with kerfd as a
// process: the SDK and `kerf watch` resume by themselves after the server
// has been gone longer than its liveliness lease (kerf watch used to exit
// after ~2.5 s); `kerf watch --status` shows a faulted camera as a fault (it
// used to print no camera state); a tool configured with `beam: B` names B's
// current store version from its first pose (it published 0 until a
// relocalize request).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <mutex>
#include <thread>

#include "client-sdk/client.h"
#include "mapstore/store/map_store.h"
#include "tests/mapstore/store_test_util.h"
#include "tests/service/process_util.h"
#include "tests/service/service_test_util.h"
#include "tests/support/test_env.h"

namespace kerf {
namespace {

namespace fs = std::filesystem;
using namespace kerf::client;

std::string KerfdPath() { return (testing::BinaryDir() / "server/service/kerfd/kerfd").string(); }
std::string KerfPath() { return (testing::BinaryDir() / "tools/kerf/kerf").string(); }
std::string Loopback() {
  return (testing::SourceDir() / "deploy/cyclonedds-loopback.xml").string();
}

std::string ReadAll(const fs::path& path) {
  std::ifstream in(path);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

std::string WriteConfig(int domain, const std::string& tools, const std::string& store = "") {
  const fs::path path = testing::TempDir() / ("kerfd-" + std::to_string(domain) + ".yaml");
  std::ofstream out(path);
  out << "server_id: kerfd-resume\nlog_level: info\nstatus_period_s: 0.2\n"
      << "dds: {domain: " << domain << ", config: '" << Loopback() << "'}\n";
  if (!store.empty()) out << "store: '" << store << "'\n";
  out << "tools:\n" << tools;
  return path.string();
}

std::unique_ptr<Client> Connect(int domain) {
  ClientOptions co;
  co.domain_id = domain;
  std::string error;
  auto client = Client::Create(co, &error);
  EXPECT_TRUE(client) << error;
  return client;
}

TEST(ClientResume, SdkAndWatchResumeAfterALongOutage) {
  constexpr int kDomain = 55;
  const std::string config =
      WriteConfig(kDomain, "  - {tool_id: drill, source: 'orbit:0.4', fps: 50, markers: [1]}\n");
  const std::string log = (testing::TempDir() / "kerfd.log").string();
  testing::ChildProcess kerfd;
  ASSERT_TRUE(kerfd.Start({KerfdPath(), "--config", config}, {}, log));

  auto client = Connect(kDomain);
  ASSERT_TRUE(client && client->WaitForServer(20.0));
  const fs::path watch_out = testing::TempDir() / "watch.txt";
  const fs::path watch_err = testing::TempDir() / "watch.err";
  testing::ChildProcess watch;
  ASSERT_TRUE(watch.Start({"/bin/sh", "-c",
                           "exec '" + KerfPath() + "' watch --domain " + std::to_string(kDomain) +
                               " --tool drill --duration 30 --wait 20 >'" + watch_out.string() +
                               "' 2>'" + watch_err.string() + "'"},
                          {"CYCLONEDDS_URI=file://" + Loopback()}));
  ASSERT_TRUE(testing::WaitUntil(
      [&] { return ReadAll(watch_out).find("\ndrill ") != std::string::npos; }, 20.0));

  // The server dies (no clean shutdown) and stays away well past the 3 s
  // liveliness lease.
  kerfd.Signal(SIGKILL);
  kerfd.Wait(10.0);
  ASSERT_TRUE(testing::WaitUntil([&] { return !client->ServerAlive(); }, 10.0));
  std::this_thread::sleep_for(std::chrono::seconds(5));
  ASSERT_FALSE(watch.Wait(0.0).has_value()) << "kerf watch exited while the server was away:\n"
                                            << ReadAll(watch_err);
  const double restarted = NowUnixSeconds();
  testing::ChildProcess again;
  ASSERT_TRUE(again.Start({KerfdPath(), "--config", config}, {}, log,
                          testing::ChildProcess::LogMode::kAppend));

  // The SDK resumes: liveliness, status and poses from the new server.
  ASSERT_TRUE(client->WaitForServer(20.0));
  ASSERT_TRUE(testing::WaitUntil(
      [&] {
        auto p = client->Latest("drill");
        return p && p->publish_time > restarted;
      },
      20.0));
  ASSERT_TRUE(testing::WaitUntil(
      [&] {
        auto st = client->Status();
        return st && st->stamp > restarted;
      },
      10.0));
  EXPECT_TRUE(client->ListBeams(10.0).get().ok);
  // kerf watch resumes too, says so, and prints the new server's poses.
  ASSERT_TRUE(testing::WaitUntil(
      [&] { return ReadAll(watch_err).find("the server is back") != std::string::npos; }, 20.0))
      << ReadAll(watch_err);
  const size_t printed = ReadAll(watch_out).size();
  ASSERT_TRUE(testing::WaitUntil([&] { return ReadAll(watch_out).size() > printed + 200; }, 10.0));
  EXPECT_NE(ReadAll(watch_err).find("liveliness was lost; waiting"), std::string::npos);
  again.Signal(SIGTERM);
  EXPECT_EQ(again.Wait(10.0), std::optional<int>(0));
  watch.Signal(SIGTERM);
  EXPECT_EQ(watch.Wait(10.0), std::optional<int>(0));
}

TEST(ClientResume, WatchStatusShowsCameraFaultsAndBeamVersions) {
  constexpr int kDomain = 56;
  // A store whose beam is at version 2; a pose-only tool configured with it.
  const fs::path store_root = testing::TempDir() / "store";
  {
    std::unique_ptr<MapStore> store;
    ASSERT_TRUE(MapStore::Open(store_root.string(), StoreOptions(), &store).ok());
    for (int v = 0; v < 2; ++v) {
      AddVersionRequest add;
      add.map = testing::MakeStoreMap(1, 5 + v, 100 + v);
      AddVersionResult added;
      ASSERT_TRUE(store->AddVersion("beam-b", add, &added).ok());
    }
    ASSERT_EQ(store->ResolveVersion("beam-b", 0), 2);
  }
  // A replayed trajectory that is removed while kerfd runs: at its end the
  // reopen fails and the camera is faulted (retried every second).
  const fs::path tum = testing::TempDir() / "poses.tum";
  {
    std::ofstream out(tum);
    for (int i = 0; i < 10; ++i) out << 100 + 0.05 * i << " 0 0 0.5 0 0 0 1\n";
  }
  const std::string config =
      WriteConfig(kDomain,
                  "  - {tool_id: drill, source: 'orbit:0.4', fps: 50, beam: beam-b, markers: [1]}\n"
                  "  - {tool_id: saw, source: 'tum:" +
                      tum.string() + "', fps: 20, markers: [1]}\n",
                  store_root.string());
  testing::ChildProcess kerfd;
  ASSERT_TRUE(
      kerfd.Start({KerfdPath(), "--config", config}, {}, (testing::TempDir() / "k.log").string()));
  auto client = Connect(kDomain);
  ASSERT_TRUE(client && client->WaitForServer(20.0));
  // The very first poses of drill name version 2.
  std::vector<uint32_t> versions;
  std::mutex mutex;
  client->OnPose("drill", [&](const ToolPose& p) {
    std::lock_guard<std::mutex> lock(mutex);
    if (versions.size() < 20) versions.push_back(p.map_version);
  });
  ASSERT_TRUE(testing::WaitUntil(
      [&] {
        std::lock_guard<std::mutex> lock(mutex);
        return versions.size() >= 20;
      },
      10.0));
  {
    std::lock_guard<std::mutex> lock(mutex);
    for (uint32_t v : versions) EXPECT_EQ(v, 2u);
  }
  fs::remove(tum);
  ASSERT_TRUE(testing::WaitUntil(
      [&] {
        auto st = client->Status();
        if (!st) return false;
        for (const ToolStatus& t : st->tools) {
          if (t.tool_id == "saw" && t.camera_state == 2) return true;
        }
        return false;
      },
      15.0));
  const fs::path err = testing::TempDir() / "status.err";
  testing::ChildProcess watch;
  ASSERT_TRUE(
      watch.Start({"/bin/sh", "-c",
                   "exec '" + KerfPath() + "' watch --domain " + std::to_string(kDomain) +
                       " --status --duration 3 --wait 10 >/dev/null 2>'" + err.string() + "'"},
                  {"CYCLONEDDS_URI=file://" + Loopback()}));
  EXPECT_EQ(watch.Wait(30.0), std::optional<int>(0));
  const std::string text = ReadAll(err);
  EXPECT_NE(text.find("status saw: camera tum:" + tum.string() + ": fault ("), std::string::npos)
      << text;
  EXPECT_NE(text.find(": ok; state ok beam beam-b v2 "), std::string::npos) << text;
  kerfd.Signal(SIGTERM);
  EXPECT_EQ(kerfd.Wait(10.0), std::optional<int>(0));
}

}  // namespace
}  // namespace kerf
