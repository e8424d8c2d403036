// Absurd scene values are refused with the field named (issue #13): a 1e9 m
// beam aborted `kerf synth` (std::length_error), a 200000 x 200000 camera too
// (std::bad_alloc), and `effects.chips: 1e9` hung it. Checked through the
// parser, through SceneRenderer::Init (scenes built in code), and through
// the `kerf synth` binary (exit 1 in bounded time, no abort).
#include "tools/synth/scene_check.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "tests/service/process_util.h"
#include "tests/support/test_env.h"
#include "tools/synth/scene_renderer.h"

namespace kerf::synth {
namespace {

struct Case {
  const char* json;
  const char* expected;  // in the error message
};

const Case kAbsurd[] = {
    {R"({"beam": {"size": [1e9, 0.14, 0.14]}})", "beam.size[0]: 1e+09 is outside [0.01, 20] m"},
    {R"({"beam": {"size": [1, 1e300, 0.14]}})", "beam.size[1]"},
    {R"({"camera": {"width": 200000, "height": 200000, "fx": 900, "fy": 900, "cx": 99999.5, "cy": 99999.5}})",
     "camera.width: 200000 is outside [1, 8192] pixels"},
    {R"({"camera": {"width": 8000, "height": 8000, "fx": 900, "fy": 900, "cx": 4000, "cy": 4000}})",
     "camera: 8000x8000 is more than 36000000 pixels"},
    {R"({"effects": {"chips": 1e9}})", "effects.chips: 1000000000 is more than 1000 per frame"},
    {R"({"effects": {"chips": 1e20}})", "effects.chips: 1e+20 is not an integer in range"},
    {R"({"effects": {"chips": 2.5}})", "effects.chips: 2.5 is not an integer"},
    {R"({"trajectory": {"frames": 1e9}})", "trajectory.frames: 1000000000 is outside [1, 100000]"},
    {R"({"trajectory": {"fps": 1e308}})", "trajectory.fps"},
    {R"({"trajectory": {"distance_max": 1e12}})", "trajectory.distance_max"},
    {R"({"tags": {"size": 1e-9}})", "tags.size"},
    {R"({"tags": {"pitch": 1e9}})", "tags.pitch"},
    {R"({"tags": {"first_id": -4}})", "tags.first_id"},
    {R"({"damage": [{"ids": [-1]}]})", "damage[0].ids: -1 is not a marker id"},
    {R"({"effects": {"noise_sigma": 1e100}})", "effects.noise_sigma"},
    {R"({"effects": {"rolling_shutter_line_s": 1}})", "effects.rolling_shutter_line_s"},
    {R"({"effects": {"beam_moves": [{"frame": 3, "translation": [1e20, 0, 0]}]}})",
     "effects.beam_moves[0].translation"},
    {R"({"beam": {"joints": [{"type": "cross-lap", "x": 1e200}]}})", "beam.joints[0].x"},
    {R"({"seed": -1})", "seed: -1 is not an integer in range"},
};

TEST(SceneCheck, AbsurdValuesAreRefusedByTheParserNamingTheField) {
  for (const Case& c : kAbsurd) {
    SCOPED_TRACE(c.json);
    Scene scene;
    const Status s = ParseScene(c.json, "scene.json", &scene);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message().find(c.expected), std::string::npos) << s.message();
    EXPECT_EQ(s.message().rfind("scene.json", 0), 0u) << s.message();
  }
}

TEST(SceneCheck, EveryBuiltinSceneIsWithinTheLimits) {
  for (const std::string& name : BuiltinSceneNames()) {
    Scene scene;
    ASSERT_TRUE(BuiltinScene(name, &scene).ok()) << name;
    const Status s = CheckScene(scene, name);
    EXPECT_TRUE(s.ok()) << s.message();
  }
  Scene defaults;
  ASSERT_TRUE(ParseScene("{}", "empty.json", &defaults).ok());
}

TEST(SceneCheck, ScenesBuiltInCodeAreCheckedWhereRenderingStarts) {
  Scene scene;
  ASSERT_TRUE(BuiltinScene("drill", &scene).ok());
  scene.beam_size.x() = 1e9;
  SceneRenderer renderer;
  const Status s = renderer.Init(scene);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("scene 'drill': beam.size[0]"), std::string::npos) << s.message();
  scene.beam_size.x() = 1.0;
  scene.effects.chips = 1'000'000'000;
  EXPECT_NE(renderer.Init(scene).message().find("effects.chips"), std::string::npos);
}

// The binary, as the issue ran it: exit 1 with the field named, in bounded
// time (the chips scene hung, the others aborted with exit 134).
TEST(SceneCheck, KerfSynthExitsWithTheFieldNamed) {
  const auto dir = testing::TempDir();
  const Case cases[] = {kAbsurd[0], kAbsurd[2], kAbsurd[4]};
  for (const Case& c : cases) {
    SCOPED_TRACE(c.json);
    const std::string scene = (dir / "scene.json").string();
    std::ofstream(scene) << c.json;
    const std::string log = (dir / "synth.log").string();
    testing::ChildProcess synth;
    ASSERT_TRUE(synth.Start({(testing::BinaryDir() / "tools/kerf/kerf").string(), "synth", scene,
                             "-o", (dir / "out").string()},
                            {}, log));
    EXPECT_EQ(synth.Wait(60.0), std::optional<int>(1));
    std::ifstream in(log);
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_NE(text.find(c.expected), std::string::npos) << text;
  }
}

}  // namespace
}  // namespace kerf::synth
