// kerfd.yaml's semantic checks (issue #13): values that parsed but were
// wrong (`fps: .inf`, `tag_size: .inf`, negative marker ids), files and
// folders that are missing or of the wrong kind, and source names that are
// not paths (`synthetic:builtin:NAME`, `rtsp://...`). Each case was accepted
// by `kerfd --check-config` before.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "server/core/atomic_file.h"
#include "server/service/kerfd_config.h"
#include "server/service/kerfd_config_check.h"
#include "server/service/tool_factory.h"
#include "tests/support/test_env.h"

namespace kerf::service {
namespace {

namespace fs = std::filesystem;

Status Parse(const std::string& yaml, KerfdConfig* c) {
  return ParseKerfdConfig(yaml, "k.yaml", "/base", c);
}

TEST(KerfdConfigCheckTest, SemanticallyWrongValuesNameTheirField) {
  struct Case {
    const char* tool;
    const char* expected;
  };
  const Case cases[] = {
      {"{tool_id: a, source: orbit, fps: .inf}", "tools[0].fps: must be in [0, 1000]"},
      {"{tool_id: a, source: orbit, fps: .nan}", "tools[0].fps"},
      {"{tool_id: a, source: orbit, fps: 1e6}", "tools[0].fps"},
      {"{tool_id: a, source: orbit, tag_size: .inf}", "tools[0].tag_size: must be in (0, 1]"},
      {"{tool_id: a, source: orbit, tag_size: .nan}", "tools[0].tag_size"},
      {"{tool_id: a, source: orbit, markers: [1, -3]}", "tools[0].markers: -3 is not a marker id"},
      {"{tool_id: a, source: orbit, frames: -5}", "tools[0].frames"},
      {"{tool_id: a, source: 'rtsp://cam/s', preload: true}", "tools[0].preload"},
      {"{tool_id: a, source: orbit, family: stag-hd12}", "tools[0].family: 'stag-hd12'"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.tool);
    KerfdConfig config;
    const Status s = Parse(std::string("tools:\n  - ") + c.tool + "\n", &config);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message().find(c.expected), std::string::npos) << s.message();
  }
  KerfdConfig config;
  const Status s =
      Parse("status_period_s: .inf\ntools:\n  - {tool_id: a, source: orbit}\n", &config);
  EXPECT_NE(s.message().find("status_period_s"), std::string::npos) << s.message();
}

// Found by fuzz_kerfd_config in its first 10 s: a flow sequence as a key
// threw YAML::TypedBadConversion out of the parser (kerfd and
// --check-config aborted).
TEST(KerfdConfigCheckTest, MalformedYamlIsAnErrorNotAnAbort) {
  std::string text;
  ASSERT_TRUE(ReadFileToString((testing::SourceDir() /
                                "tests/fuzz/corpus/kerfd_config/regression-sequence-as-key.yaml")
                                   .string(),
                               &text)
                  .ok());
  for (const std::string& yaml :
       {text, std::string("tools:\n  - {[1, 2]: x, tool_id: a, source: orbit}\n"),
        std::string("{[a]: 1}\n"), std::string("tools:\n  - {tool_id: [a], source: orbit}\n")}) {
    SCOPED_TRACE(yaml);
    KerfdConfig config;
    const Status s = Parse(yaml, &config);
    ASSERT_FALSE(s.ok());
    EXPECT_EQ(s.message().rfind("k.yaml: ", 0), 0u) << s.message();
  }
}

TEST(KerfdConfigCheckTest, NamesThatAreNotPathsStayAsWritten) {
  KerfdConfig c;
  ASSERT_TRUE(Parse("tools:\n"
                    "  - {tool_id: a, source: 'synthetic:builtin:workshop-joint-drill'}\n"
                    "  - {tool_id: b, source: 'rtsp://192.168.1.20:554/stream1'}\n"
                    "  - {tool_id: c, source: 'http://cam.local/video.mjpg'}\n"
                    "  - {tool_id: d, source: 'synthetic:scenes/drill.json'}\n"
                    "  - {tool_id: e, source: 'v4l2:/dev/video0'}\n"
                    "  - {tool_id: f, source: frames}\n",
                    &c)
                  .ok());
  EXPECT_EQ(c.tools[0].source, "synthetic:builtin:workshop-joint-drill");
  EXPECT_EQ(c.tools[1].source, "rtsp://192.168.1.20:554/stream1");
  EXPECT_EQ(c.tools[2].source, "http://cam.local/video.mjpg");
  EXPECT_EQ(c.tools[3].source, "synthetic:/base/scenes/drill.json");
  EXPECT_EQ(c.tools[4].source, "v4l2:/dev/video0");
  EXPECT_EQ(c.tools[5].source, "/base/frames");
}

TEST(KerfdConfigCheckTest, MissingFilesAndFoldersOfTheWrongKind) {
  const fs::path dir = testing::TempDir();
  std::ofstream(dir / "a.tum") << "0 0 0 0 0 0 0 1\n";
  std::ofstream(dir / "file") << "x";
  fs::create_directories(dir / "folder");
  const std::string d = dir.string() + "/";
  struct Case {
    std::string yaml;
    std::string expected;  // "" = passes
  };
  const std::vector<Case> cases = {
      {"tools:\n  - {tool_id: a, source: 'tum:a.tum'}\n", ""},
      {"tools:\n  - {tool_id: a, source: 'tum:missing.tum'}\n",
       "tools[0].source: " + d + "missing.tum does not exist"},
      {"tools:\n  - {tool_id: a, source: 'tum:folder'}\n", "is a folder, not a file"},
      {"dds: {config: missing.xml}\ntools:\n  - {tool_id: a, source: orbit}\n",
       "dds.config: " + d + "missing.xml does not exist"},
      {"store: file\ntools:\n  - {tool_id: a, source: orbit}\n",
       "store: " + d + "file is not a folder"},
      {"store: not-yet\ntools:\n  - {tool_id: a, source: orbit}\n", ""},  // created by maps add
      {"tools:\n  - {tool_id: a, source: no-frames, calibration: file}\n",
       "tools[0].source: " + d + "no-frames does not exist"},
      {"tools:\n  - {tool_id: a, source: 'nofolder/*.png'}\n", "no such folder"},
      {"tools:\n  - {tool_id: a, source: folder, calibration: calib.yml}\n",
       "tools[0].calibration: " + d + "calib.yml does not exist"},
      {"tools:\n  - {tool_id: a, source: 'synthetic:none.json'}\n", "none.json does not exist"},
      {"tools:\n  - {tool_id: a, source: 'synthetic:builtin:x'}\n", ""},  // the probe opens it
      {"tools:\n  - {tool_id: a, source: 'rtsp://h/s'}\n", ""},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.yaml);
    KerfdConfig config;
    ASSERT_TRUE(ParseKerfdConfig(c.yaml, "k.yaml", dir.string(), &config).ok());
    const Status s = CheckKerfdConfigFiles(config, "k.yaml");
    if (c.expected.empty()) {
      EXPECT_TRUE(s.ok()) << s.message();
    } else {
      ASSERT_FALSE(s.ok());
      EXPECT_NE(s.message().find(c.expected), std::string::npos) << s.message();
    }
  }
}

TEST(KerfdConfigCheckTest, ProbeOpensTheSourceAndReadsAFrame) {
  const fs::path dir = testing::TempDir();
  std::ofstream(dir / "a.tum") << "0 0 0 0.5 0 0 0 1\n0.1 0 0 0.5 0 0 0 1\n";
  std::ofstream(dir / "bad.tum") << "0 0 0 zero\n";
  for (const auto& [file, ok] :
       std::vector<std::pair<std::string, bool>>{{"a.tum", true}, {"bad.tum", false}}) {
    ToolConfig t;
    t.tool_id = "a";
    t.source = "tum:" + (dir / file).string();
    ToolSpec spec;
    ASSERT_TRUE(MakeToolSpec(t, &spec).ok());
    std::string note;
    const Status s = ProbeToolSource(spec.source.get(), &note);
    EXPECT_EQ(s.ok(), ok) << file << ": " << s.message();
    if (!ok) {
      EXPECT_NE(s.message().find("bad.tum"), std::string::npos) << s.message();
    }
  }
}

}  // namespace
}  // namespace kerf::service
