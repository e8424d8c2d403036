#include "server/service/kerfd_config.h"

#include <gtest/gtest.h>

#include "server/service/tool_factory.h"
#include "tests/support/test_env.h"

namespace kerf::service {
namespace {

Status Parse(const std::string& yaml, KerfdConfig* c) {
  return ParseKerfdConfig(yaml, "test.yaml", "/base", c);
}

TEST(KerfdConfigTest, TheDeployExampleParses) {
  KerfdConfig c;
  const std::string path = (testing::SourceDir() / "deploy" / "kerfd.yaml").string();
  Status s = LoadKerfdConfig(path, &c);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(c.tools.size(), 2u);
  EXPECT_EQ(c.tools[0].tool_id, "drill");
  EXPECT_EQ(c.tools[0].markers, (std::vector<int>{1, 2, 3}));
  EXPECT_EQ(c.tools[0].beam, "auto");
  EXPECT_DOUBLE_EQ(c.tools[0].tag_size, 0.020);
  EXPECT_EQ(c.domain, 0);
  EXPECT_TRUE(c.ros2);
  EXPECT_TRUE(c.mapping_keypoints);
  // Relative DDS config resolved against the file's folder.
  EXPECT_EQ(
      c.dds_config,
      (testing::SourceDir() / "deploy" / "cyclonedds-loopback.xml").lexically_normal().string());
  ToolSpec spec;
  EXPECT_TRUE(MakeToolSpec(c.tools[0], &spec).ok());
}

TEST(KerfdConfigTest, ResolvesRelativePaths) {
  KerfdConfig c;
  ASSERT_TRUE(Parse("store: maps\ntools:\n  - {tool_id: a, source: 'tum:t/a.tum'}\n", &c).ok());
  EXPECT_EQ(c.store, "/base/maps");
  EXPECT_EQ(c.tools[0].source, "tum:/base/t/a.tum");
}

TEST(KerfdConfigTest, ErrorsNameTheField) {
  struct Case {
    const char* yaml;
    const char* expected;
  };
  const Case cases[] = {
      {"tools: []\n", "tools: expected a non-empty list"},
      {"tools:\n  - {source: orbit}\n", "tools[0].tool_id: missing"},
      {"tools:\n  - {tool_id: a}\n", "tools[0].source: missing"},
      {"tools:\n  - {tool_id: a, source: orbit, fps: -1}\n", "tools[0].fps"},
      {"tools:\n  - {tool_id: a, source: orbit}\n  - {tool_id: a, source: orbit}\n",
       "tools[1].tool_id: 'a' is used twice"},
      {"tools:\n  - {tool_id: 'a b', source: orbit}\n",
       "tools[0].tool_id: 'a b' is not a valid id"},
      {"tools:\n  - {tool_id: a, source: orbit, fps: fast}\n", "tools[0].fps"},
      {"tools:\n  - {tool_id: a, source: orbit, colour: red}\n", "tools[0].colour: unknown key"},
      {"log_level: loud\ntools:\n  - {tool_id: a, source: orbit}\n", "log_level: 'loud'"},
      {"dds: {domain: 999}\ntools:\n  - {tool_id: a, source: orbit}\n", "dds.domain"},
      {"tools:\n  - {tool_id: a, source: 'v4l2:/dev/video0', preload: true}\n",
       "tools[0].preload: only for image folders"},
      {"tools:\n  - {tool_id: a, source: orbit, preload: maybe}\n", "tools[0].preload"},
      {"mapping_keypoints: sometimes\ntools:\n  - {tool_id: a, source: orbit}\n",
       "mapping_keypoints"},
      {"tools: [\n", "test.yaml: line"},
      {"- 1\n", "expected a mapping"},
  };
  for (const Case& k : cases) {
    KerfdConfig c;
    Status s = Parse(k.yaml, &c);
    ASSERT_FALSE(s.ok()) << k.yaml;
    EXPECT_NE(s.message().find(k.expected), std::string::npos) << s.message();
    EXPECT_EQ(s.message().rfind("test.yaml", 0), 0u) << s.message();
  }
}

TEST(KerfdConfigTest, SchedulingIsParsedAndChecked) {
  KerfdConfig c;
  ASSERT_TRUE(Parse("tools:\n  - {tool_id: a, source: orbit}\n", &c).ok());
  EXPECT_EQ(c.tool_nice, -5);  // the defaults: tools first, mapping below
  EXPECT_EQ(c.mapping_nice, 5);
  EXPECT_EQ(c.tool_realtime, 0);
  EXPECT_EQ(c.mapping_queue, 64);
  ASSERT_TRUE(Parse("scheduling: {tool_nice: 0, tool_realtime: 2, mapping_nice: 10, "
                    "mapping_queue: 128}\ntools:\n  - {tool_id: a, source: orbit}\n",
                    &c)
                  .ok());
  EXPECT_EQ(c.tool_nice, 0);
  EXPECT_EQ(c.tool_realtime, 2);
  EXPECT_EQ(c.mapping_nice, 10);
  EXPECT_EQ(c.mapping_queue, 128);
  const std::pair<const char*, const char*> bad[] = {
      {"scheduling: {tool_nice: -30}", "scheduling.tool_nice: must be -20..19"},
      {"scheduling: {tool_nice: 0, mapping_nice: -3}", "scheduling.mapping_nice: must be >="},
      {"scheduling: {mapping_queue: 1}", "scheduling.mapping_queue: must be 3..4096"},
      {"scheduling: {tool_realtime: 200}", "scheduling.tool_realtime"},
      {"scheduling: {policy: fifo}", "scheduling.policy: unknown key"},
      {"scheduling: 3", "scheduling: expected a mapping"},
  };
  for (const auto& [yaml, expected] : bad) {
    KerfdConfig d;
    const Status s = Parse(std::string(yaml) + "\ntools:\n  - {tool_id: a, source: orbit}\n", &d);
    ASSERT_FALSE(s.ok()) << yaml;
    EXPECT_NE(s.message().find(expected), std::string::npos) << s.message();
  }
}

TEST(KerfdConfigTest, LiveMappingKeypointsCanBeTurnedOff) {
  KerfdConfig c;
  ASSERT_TRUE(Parse("tools:\n  - {tool_id: a, source: orbit}\n", &c).ok());
  EXPECT_TRUE(c.mapping_keypoints);
  ASSERT_TRUE(
      Parse("mapping_keypoints: false\ntools:\n  - {tool_id: a, source: orbit}\n", &c).ok());
  EXPECT_FALSE(c.mapping_keypoints);
}

TEST(KerfdConfigTest, ImageSourcesWithoutAnImagePipelineSaySo) {
  ToolConfig t;
  t.tool_id = "cam";
  t.source = "v4l2:/dev/video0";
  ToolSpec spec;
  Status s = MakeToolSpec(t, &spec);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("need the marker tracker"), std::string::npos) << s.message();
  t.source = "orbit:-1";
  EXPECT_FALSE(MakeToolSpec(t, &spec).ok());
}

}  // namespace
}  // namespace kerf::service
