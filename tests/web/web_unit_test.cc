// The web view's parts without a server: messages, the access rules, the
// newest-value hub and a connection's flow control, the `web:` config.
#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>

#include "server/core/geometry.h"
#include "server/service/kerfd_config.h"
#include "server/web/web_auth.h"
#include "server/web/web_connection.h"
#include "server/web/web_hub.h"
#include "server/web/web_messages.h"
#include "tests/support/test_env.h"

namespace kerf::web {
namespace {

using nlohmann::json;

// Splits a binary message into its header and payload (the browser's job).
json BinaryHeader(const std::string& m, std::string* payload) {
  uint32_t len = 0;
  for (int i = 0; i < 4; ++i)
    len |= static_cast<uint32_t>(static_cast<unsigned char>(m[i])) << (8 * i);
  const size_t offset = (4 + len + 3) / 4 * 4;
  if (payload) *payload = m.substr(offset);
  return json::parse(m.substr(4, len));
}

TEST(WebMessages, PoseCarriesTheDdsValues) {
  service::PoseOut p;
  p.tool_id = "drill";
  p.beam_id = "b1";
  p.map_version = 3;
  p.frame_seq = 42;
  p.exposure_time = 1700000000.125;
  p.result.state = service::kTrackingOk;
  p.result.T_beam_camera = RigidFromTranslationQuaternionXYZW(
      Eigen::Vector3d(0.1, -0.2, 0.3), {0.0, 0.0, std::sin(0.25), std::cos(0.25)});
  p.result.covariance[0] = 1e-8;
  p.result.covariance[35] = 4e-6;
  p.result.markers_used = 7;
  p.result.reprojection_rms_px = 0.31;
  const json j = json::parse(PoseJson(p, 1700000000.135));
  EXPECT_EQ(j["type"], "pose");
  EXPECT_EQ(j["tool_id"], "drill");
  EXPECT_EQ(j["frame_seq"], 42);
  EXPECT_EQ(j["state_name"], "ok");
  EXPECT_DOUBLE_EQ(j["position"][1].get<double>(), -0.2);
  EXPECT_NEAR(j["orientation"][2].get<double>(), std::sin(0.25), 1e-15);
  EXPECT_NEAR(j["orientation"][3].get<double>(), std::cos(0.25), 1e-15);
  EXPECT_DOUBLE_EQ(j["covariance_diagonal"][5].get<double>(), 4e-6);
  EXPECT_DOUBLE_EQ(j["publish_time"].get<double>(), 1700000000.135);
  EXPECT_EQ(j["markers_used"], 7);
  // Untracked: no pose values at all, not stale ones.
  p.result.state = service::kTrackingLost;
  EXPECT_TRUE(json::parse(PoseJson(p, 1.0))["position"].is_null());
}

TEST(WebMessages, MeshIsTheDdsLayout) {
  service::BeamRecord b;
  b.beam_id = "b1";
  b.map_version = 2;
  auto mesh = std::make_shared<TriangleMesh>();
  mesh->vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0.5}};
  mesh->triangles = {{0, 1, 2}};
  b.mesh = mesh;
  TagCorners tag{5,
                 {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(1, 1, 0),
                  Eigen::Vector3d(0, 1, 0)}};
  std::string payload;
  const json h = BinaryHeader(MeshMessage(b, {tag}), &payload);
  EXPECT_EQ(h["type"], "mesh");
  EXPECT_EQ(h["num_vertices"], 3);
  EXPECT_EQ(h["num_triangles"], 1);
  EXPECT_EQ(h["tags"][0]["id"], 5);
  ASSERT_EQ(payload.size(), 9 * 4 + 3 * 4u);
  float z2;
  std::memcpy(&z2, payload.data() + 8 * 4, 4);
  EXPECT_FLOAT_EQ(z2, 0.5f);
  uint32_t idx2;
  std::memcpy(&idx2, payload.data() + 9 * 4 + 2 * 4, 4);
  EXPECT_EQ(idx2, 2u);
}

TEST(WebMessages, ClientMessagesAndTheirErrors) {
  ClientMessage m;
  ASSERT_TRUE(ParseClientMessage(R"({"type":"ack","count":12})", &m).ok());
  EXPECT_EQ(m.ack_count, 12u);
  ASSERT_TRUE(
      ParseClientMessage(
          R"({"type":"request","request_id":3,"kind":"relocalize","tool_id":"drill","beam_id":"auto"})",
          &m)
          .ok());
  EXPECT_EQ(m.request.kind, 1);
  EXPECT_EQ(m.request.tool_id, "drill");
  // Numbers pass as on DDS (an unknown one gets REPLY_MALFORMED from the service).
  ASSERT_TRUE(ParseClientMessage(R"({"type":"request","request_id":4,"kind":99})", &m).ok());
  EXPECT_EQ(m.request.kind, 99);
  struct Case {
    const char* text;
    const char* error;
  };
  for (const Case& c :
       {Case{"garbage", "not JSON"}, Case{"[1,2]", "expected a JSON object"},
        Case{R"({"type":"fly"})", "type: unknown 'fly'"}, Case{R"({"type":"ack"})", "ack.count"},
        Case{R"({"type":"ack","count":-1})", "ack.count"},
        Case{R"({"type":"request","request_id":1,"kind":"explode"})",
             "request.kind: unknown 'explode'"},
        Case{R"({"type":"request","kind":"relocalize"})", "request.request_id"},
        Case{R"({"type":"request","request_id":1,"kind":1,"tool_id":7})", "request.tool_id"},
        Case{R"({"type":"subscribe","frames":"drill"})", "subscribe.frames"}}) {
    const Status s = ParseClientMessage(c.text, &m);
    EXPECT_FALSE(s.ok()) << c.text;
    EXPECT_NE(s.message().find(c.error), std::string::npos) << c.text << " -> " << s.message();
  }
}

TEST(WebAuth, TokenRules) {
  EXPECT_TRUE(TokensEqual("abcdefghijklmnop", "abcdefghijklmnop"));
  EXPECT_FALSE(TokensEqual("abcdefghijklmnop", "abcdefghijklmnoq"));
  EXPECT_FALSE(TokensEqual("abcdefghijklmnop", "abcdefghijklmno"));
  EXPECT_FALSE(TokensEqual("", "x"));
  EXPECT_EQ(BearerToken("Bearer abc123"), "abc123");
  EXPECT_EQ(BearerToken("bearer  abc"), "abc");
  EXPECT_EQ(BearerToken("Basic abc"), "");
  EXPECT_EQ(HostOf("http://LocalHost:8080/x"), "localhost");
  EXPECT_EQ(HostOf("[::1]:80"), "::1");
  EXPECT_EQ(HostOf("127.0.0.1:9"), "127.0.0.1");
  // Without a token only loopback names (DNS rebinding gets nothing).
  EXPECT_TRUE(HostAllowed("127.0.0.1:8080", false));
  EXPECT_TRUE(HostAllowed("localhost:8080", false));
  EXPECT_FALSE(HostAllowed("evil.example:8080", false));
  EXPECT_TRUE(HostAllowed("workshop.lan:8443", true));
  // A page of another site (or another local port) cannot open the socket.
  EXPECT_TRUE(OriginAllowed("", "127.0.0.1:8080"));
  EXPECT_TRUE(OriginAllowed("http://127.0.0.1:8080", "127.0.0.1:8080"));
  EXPECT_FALSE(OriginAllowed("http://127.0.0.1:9999", "127.0.0.1:8080"));
  EXPECT_FALSE(OriginAllowed("https://evil.example", "127.0.0.1:8080"));

  const auto dir = testing::TempDir();
  std::string token;
  std::ofstream(dir / "good") << "  s3cret-token-0123456789\n";
  ASSERT_TRUE(LoadAccessToken((dir / "good").string(), &token).ok());
  EXPECT_EQ(token, "s3cret-token-0123456789");
  std::ofstream(dir / "short") << "abc\n";
  EXPECT_NE(LoadAccessToken((dir / "short").string(), &token).message().find("at least 16"),
            std::string::npos);
  std::ofstream(dir / "spaces") << "two words are not a token\n";
  EXPECT_FALSE(LoadAccessToken((dir / "spaces").string(), &token).ok());
  EXPECT_FALSE(LoadAccessToken((dir / "missing").string(), &token).ok());
}

HubMessage Msg(const std::string& s, bool binary = false) {
  return HubMessage{std::make_shared<const std::string>(s), binary};
}

TEST(WebHub, NewestValuePerKeyOldestFirst) {
  WebHub hub;
  hub.Set("pose:a", Msg("a1"));
  hub.Set("pose:b", Msg("b1"));
  hub.Set("pose:a", Msg("a2"));  // replaces a1: a slow reader never sees it
  WebHub::Cursor c;
  auto p = hub.Next(c, {}, {});
  ASSERT_TRUE(p);
  EXPECT_EQ(*p->message.data, "b1");
  c.Sent(p->key, p->seq);
  p = hub.Next(c, {}, {});
  ASSERT_TRUE(p);
  EXPECT_EQ(*p->message.data, "a2");
  c.Sent(p->key, p->seq);
  EXPECT_FALSE(hub.Next(c, {}, {}));
  // Every key gets its turn: a often-changing pose does not starve the rest.
  hub.Set("status", Msg("s1"));
  hub.Set("pose:a", Msg("a3"));
  hub.Set("pose:b", Msg("b2"));
  std::vector<std::string> order;
  for (int i = 0; i < 3; ++i) {
    p = hub.Next(c, {}, {});
    ASSERT_TRUE(p);
    order.push_back(*p->message.data);
    c.Sent(p->key, p->seq);
    hub.Set("pose:a", Msg("a" + std::to_string(4 + i)));  // keeps changing
  }
  // status never went, then b (went before a), then a's newest value.
  EXPECT_EQ(order, (std::vector<std::string>{"s1", "b2", "a5"}));
  c.Sent("pose:a", 1000);
  // Frames only to subscribers, and not while one of that tool is in flight.
  hub.Set("frame:a", Msg("jpeg", true));
  EXPECT_FALSE(hub.Next(c, {}, {}));
  EXPECT_FALSE(hub.Next(c, {"a"}, {"a"}));
  p = hub.Next(c, {"a"}, {});
  ASSERT_TRUE(p);
  EXPECT_TRUE(p->message.binary);
}

// A fake socket: records what the connection writes.
struct Sink {
  std::vector<json> sent;
  bool fail = false;
  WebConnection::SendFn fn() {
    return [this](const HubMessage& m) {
      if (fail) return false;
      sent.push_back(m.binary ? BinaryHeader(*m.data, nullptr) : json::parse(*m.data));
      return true;
    };
  }
};

// A connection whose requests are answered at once with UNKNOWN_TOOL.
struct TestConnection {
  std::unique_ptr<WebConnection> c;
  Sink sink;
  explicit TestConnection(WebHub* hub, ConnectionOptions o = {}) {
    c = std::make_unique<WebConnection>(
        hub, o, "web-test-1", HelloJson("s", "v", "web-test-1", {}, 15, 65536),
        std::set<std::string>{"drill"}, [this](const service::RequestMsg& r) {
          c->PostReply(service::ReplyTo(r, service::ReplyCode::kUnknownTool,
                                        "unknown tool '" + r.tool_id + "'"));
        });
  }
  // A message from the browser, then whatever the server sends in return.
  bool Say(const std::string& text) {
    if (!c->OnMessage(false, text)) return false;
    return c->Pump(sink.fn()) != WebConnection::State::kClose;
  }
  bool AckAll() {
    return Say(R"({"type":"ack","count":)" + std::to_string(sink.sent.size()) + "}");
  }
};

TEST(WebConnection, WindowAcksAndReplies) {
  WebHub hub;
  ConnectionOptions o;
  o.window = 2;
  TestConnection t(&hub, o);
  for (int i = 0; i < 5; ++i) hub.Set("pose:t" + std::to_string(i), Msg(R"({"type":"pose"})"));
  // Until the first ack shows a quick browser, one message at a time.
  EXPECT_EQ(t.c->Pump(t.sink.fn()), WebConnection::State::kInFlight);
  ASSERT_EQ(t.sink.sent.size(), 1u);
  EXPECT_EQ(t.sink.sent[0]["type"], "hello");
  ASSERT_TRUE(t.AckAll());
  EXPECT_EQ(t.sink.sent.size(), 3u);  // then the window (2)
  ASSERT_TRUE(t.AckAll());
  EXPECT_EQ(t.sink.sent.size(), 5u);
  ASSERT_TRUE(t.AckAll());
  EXPECT_EQ(t.sink.sent.size(), 6u);  // the last pose; nothing more
  ASSERT_TRUE(t.AckAll());
  EXPECT_EQ(t.c->Pump(t.sink.fn()), WebConnection::State::kIdle);
  // A request gets its reply with the DDS code.
  ASSERT_TRUE(t.Say(
      R"({"type":"request","request_id":9,"kind":"relocalize","tool_id":"x","beam_id":"auto"})"));
  ASSERT_EQ(t.sink.sent.back()["type"], "reply");
  EXPECT_EQ(t.sink.sent.back()["request_id"], 9);
  EXPECT_EQ(t.sink.sent.back()["code"], 2);
  EXPECT_EQ(t.sink.sent.back()["code_name"], "unknown_tool");
  // Acking more than was sent is an error, not a licence to flood.
  ASSERT_TRUE(t.AckAll());
  ASSERT_TRUE(t.Say(R"({"type":"ack","count":100000})"));
  EXPECT_EQ(t.sink.sent.back()["type"], "error");
}

TEST(WebConnection, IdleTicksAndBadInputCloses) {
  WebHub hub;
  ConnectionOptions o;
  o.max_errors = 3;
  TestConnection t(&hub, o);
  t.c->Pump(t.sink.fn());
  ASSERT_TRUE(t.AckAll());
  EXPECT_EQ(t.c->Pump(t.sink.fn()), WebConnection::State::kIdle);
  EXPECT_EQ(t.c->Tick(t.sink.fn()), WebConnection::State::kInFlight);
  EXPECT_EQ(t.sink.sent.back()["type"], "tick");
  ASSERT_TRUE(t.AckAll());
  // Garbage gets an error message each time, then the connection closes.
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(t.Say("\x01\x02 not json"));
    EXPECT_EQ(t.sink.sent.back()["type"], "error");
    ASSERT_TRUE(t.AckAll());
  }
  EXPECT_FALSE(t.c->OnMessage(false, "again"));
  EXPECT_NE(t.c->close_reason().find("too many malformed"), std::string::npos);

  // Binary input is refused; a failing socket closes.
  TestConnection b(&hub, o);
  EXPECT_TRUE(b.c->OnMessage(true, "abc"));
  b.sink.fail = true;
  EXPECT_EQ(b.c->Pump(b.sink.fn()), WebConnection::State::kClose);
}

TEST(WebConnection, OneFrameInFlightPerToolAndSubscriptions) {
  WebHub hub;
  TestConnection t(&hub);
  t.c->Pump(t.sink.fn());
  ASSERT_TRUE(t.AckAll());
  ASSERT_TRUE(t.Say(R"({"type":"subscribe","frames":["drill","saw"]})"));
  EXPECT_EQ(t.sink.sent.back()["type"], "error");  // saw has no camera: said so
  EXPECT_EQ(hub.FrameSubscribers("drill"), 1);
  ASSERT_TRUE(t.AckAll());
  hub.Set("frame:drill", Msg(BinaryMessage(R"({"type":"frame","n":1})", "x", 1), true));
  t.c->Pump(t.sink.fn());
  EXPECT_EQ(t.c->frames_sent(), 1u);
  hub.Set("frame:drill", Msg(BinaryMessage(R"({"type":"frame","n":2})", "y", 1), true));
  hub.Set("pose:drill", Msg(R"({"type":"pose"})"));
  // Acked up to before the frame: the pose goes, the second frame waits.
  ASSERT_TRUE(t.Say(R"({"type":"ack","count":)" + std::to_string(t.sink.sent.size() - 1) + "}"));
  EXPECT_EQ(t.sink.sent.back()["type"], "pose");
  EXPECT_EQ(t.c->frames_sent(), 1u);
  ASSERT_TRUE(t.AckAll());
  EXPECT_EQ(t.c->frames_sent(), 2u);
  t.c.reset();
  EXPECT_EQ(hub.FrameSubscribers("drill"), 0);
}

TEST(WebConfigTest, SectionParsesAndChecks) {
  service::KerfdConfig c;
  const std::string tools = "tools:\n  - {tool_id: a, source: orbit}\n";
  ASSERT_TRUE(service::ParseKerfdConfig(tools, "k.yaml", "/base", &c).ok());
  EXPECT_FALSE(c.web.enabled);  // off when absent
  ASSERT_TRUE(service::ParseKerfdConfig("web: {}\n" + tools, "k.yaml", "/base", &c).ok());
  EXPECT_TRUE(c.web.enabled);
  EXPECT_EQ(c.web.listen, "127.0.0.1:8080");
  c = {};
  ASSERT_TRUE(service::ParseKerfdConfig("web: {listen: '0.0.0.0:8443', token_file: tok, tls: "
                                        "{certificate: c.pem, key: k.pem}}\n" +
                                            tools,
                                        "k.yaml", "/base", &c)
                  .ok());
  EXPECT_EQ(c.web.token_file, "/base/tok");
  EXPECT_EQ(c.web.tls_key, "/base/k.pem");
  struct Case {
    const char* yaml;
    const char* error;
  };
  for (const Case& k : {Case{"web: {listen: '0.0.0.0:8080'}\n", "k.yaml: web.token_file: required"},
                        Case{"web: {listen: 'nonsense'}\n", "web.listen"},
                        Case{"web: {listen: '127.0.0.1:99999'}\n", "port must be"},
                        Case{"web: {tls: {certificate: c.pem}}\n", "web.tls: give both"},
                        Case{"web: {ar_fps: 0}\n", "web.ar_fps"},
                        Case{"web: {jpeg_quality: 101}\n", "web.jpeg_quality"},
                        Case{"web: {colour: red}\n", "web.colour: unknown key"},
                        Case{"web: [1]\n", "web: expected a mapping"}}) {
    c = {};
    const Status s = service::ParseKerfdConfig(std::string(k.yaml) + tools, "k.yaml", "/base", &c);
    EXPECT_FALSE(s.ok()) << k.yaml;
    EXPECT_NE(s.message().find(k.error), std::string::npos) << k.yaml << " -> " << s.message();
  }
}

}  // namespace
}  // namespace kerf::web
