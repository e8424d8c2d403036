// Protocol compatibility (docs/versioning.md, "Compatibility"): peers built
// from earlier versions' IDL (old_protocol_peer.cc) against this version's
// client SDK and this version's kerfd, both directions.
//   release 0.1.0 (protocol 2): everything interoperates (N-1 <-> N);
//   pre-release protocol 1: poses and status interoperate, requests do not
//   (its Reply lacks mesh_error: a @final type that grew). That case shows
//   what the rule in docs/versioning.md prevents, and that this test fails
//   when a type changes.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "client-sdk/client.h"
#include "tests/support/test_env.h"
#include "tools/testing/child_process.h"

namespace kerf {
namespace {

// What a failure here means (printed with every failed expectation).
constexpr const char* kWhy =
    "\nA peer built from an earlier release's IDL no longer interoperates: an existing "
    "@final type (or topic) of idl/kerf.idl changed. Existing types must stay as they "
    "are; new fields go into new types on new topics (docs/versioning.md, "
    "\"Compatibility\").";

std::string Peer(const std::string& version) {
  return (testing::BinaryDir() / ("tests/client/peer_" + version)).string();
}
std::string Kerfd() { return (testing::BinaryDir() / "server/service/kerfd/kerfd").string(); }

std::string ReadAll(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

template <typename F>
bool WaitUntil(F f, double seconds) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < end) {
    if (f()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return f();
}

struct Case {
  std::string version;
  int domain;
  bool requests_interoperate;
};

void PrintTo(const Case& c, std::ostream* os) { *os << c.version; }

class ProtocolCompat : public ::testing::TestWithParam<Case> {};

// This version's client against a server of the earlier version.
TEST_P(ProtocolCompat, ThisClientAndAnOlderServer) {
  const Case c = GetParam();
  testing::ChildProcess server;
  const std::string log = (testing::TempDir() / "peer.log").string();
  ASSERT_TRUE(server.Start(
      {Peer(c.version), "server", std::to_string(c.domain), "40", "old-" + c.version}, {}, log));
  ClientOptions options;
  options.domain_id = c.domain;
  std::string error;
  auto client = Client::Create(options, &error);
  ASSERT_TRUE(client) << error;
  ASSERT_TRUE(client->WaitForServer(20.0)) << ReadAll(log);
  ASSERT_TRUE(WaitUntil([&] { return client->Latest("p1-tool").has_value(); }, 10.0)) << kWhy;
  const auto pose = *client->Latest("p1-tool");
  EXPECT_EQ(pose.beam_id, "p1-beam");
  EXPECT_EQ(pose.state, client::TrackingState::kOk);
  EXPECT_NEAR(std::hypot(pose.position[0], pose.position[1]), 0.3, 1e-9);
  ASSERT_TRUE(WaitUntil([&] { return client->Status().has_value(); }, 5.0));
  EXPECT_EQ(client->Status()->server_id, "old-" + c.version);
  const client::RequestResult beams = client->ListBeams(c.requests_interoperate ? 10.0 : 3.0).get();
  if (c.requests_interoperate) {
    EXPECT_TRUE(beams.ok) << beams.code << " " << beams.message << kWhy;
    ASSERT_EQ(beams.beams.size(), 1u);
    EXPECT_EQ(beams.beams[0].beam_id, "p1-beam");
    const client::RequestResult unknown = client->Relocalize("nope", "auto", 10.0).get();
    EXPECT_EQ(unknown.code, 2) << unknown.message;
  } else {
    EXPECT_EQ(beams.code, client::RequestResult::kTimeout) << beams.message;
  }
  server.Signal(SIGTERM);
  server.Wait(5.0);
}

// A client of the earlier version against this version's kerfd.
TEST_P(ProtocolCompat, AnOlderClientAndThisServer) {
  const Case c = GetParam();
  const auto dir = testing::TempDir();
  const std::string config = (dir / "kerfd.yaml").string();
  std::ofstream(config) << "server_id: kerfd-compat\nstatus_period_s: 0.2\n"
                        << "dds: {domain: " << c.domain + 1 << ", config: '"
                        << (testing::SourceDir() / "deploy/cyclonedds-loopback.xml").string()
                        << "'}\n"
                        << "tools:\n  - {tool_id: drill, source: 'orbit:0.4', fps: 30, beam: "
                           "auto, markers: [1]}\n";
  testing::ChildProcess kerfd;
  ASSERT_TRUE(kerfd.Start({Kerfd(), "--config", config}, {}, (dir / "kerfd.log").string()));
  testing::ChildProcess peer;
  const std::string log = (dir / "peer.log").string();
  ASSERT_TRUE(peer.Start({Peer(c.version), "client", std::to_string(c.domain + 1)}, {}, log));
  const std::optional<int> rc = peer.Wait(60.0);
  const std::string out = ReadAll(log);
  EXPECT_NE(out.find("pose drill"), std::string::npos) << out << kWhy;
  EXPECT_NE(out.find("status kerfd-compat"), std::string::npos) << out << kWhy;
  if (c.requests_interoperate) {
    EXPECT_NE(out.find("reply code 0 beams 0"), std::string::npos) << out << kWhy;
    EXPECT_EQ(rc, std::optional<int>(0)) << out << kWhy;
  } else {
    EXPECT_NE(out.find("no reply"), std::string::npos) << out;
  }
  kerfd.Signal(SIGTERM);
  EXPECT_EQ(kerfd.Wait(10.0), std::optional<int>(0));
}

INSTANTIATE_TEST_SUITE_P(Versions, ProtocolCompat,
                         ::testing::Values(Case{"release_0_1", 72, true},
                                           Case{"protocol1", 74, false}),
                         [](const ::testing::TestParamInfo<Case>& info) {
                           return info.param.version;
                         });

}  // namespace
}  // namespace kerf
