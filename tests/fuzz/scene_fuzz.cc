// Scene JSON (tools/synth/scene.h): an accepted scene is within the
// renderer's limits and survives SceneToJson -> ParseScene.
#include "tests/fuzz/fuzz_support.h"
#include "tools/synth/scene.h"
#include "tools/synth/scene_check.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  kerf::synth::Scene scene;
  if (!kerf::synth::ParseScene(kerf::fuzz::Bytes(data, size), "input.json", &scene).ok()) return 0;
  const kerf::Status limits = kerf::synth::CheckScene(scene, "input.json");
  KERF_FUZZ_CHECK(limits.ok(), limits.message().c_str());
  kerf::synth::Scene again;
  const kerf::Status round =
      kerf::synth::ParseScene(kerf::synth::SceneToJson(scene), "again", &again);
  KERF_FUZZ_CHECK(round.ok(), round.message().c_str());
  return 0;
}
