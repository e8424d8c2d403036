// Never save a warped map silently: a rolling-shutter sweep bends the map as
// a whole (every tag fits its views at ~1 px, none is flagged by the
// per-marker checks), and MapBuilder::Finish must refuse it through the
// map-level residual check, while the same sweep with a global shutter maps
// and passes. Rendered with tools/synth (the synthetic image source renders
// frame by frame) through the STag detector and MapFromImages, as `kerf map`
// and kerfd run it. A 0.6 m beam and 60 frames (two fast passes in 2 s)
// keep each test at ~10 s CPU.
#include <gtest/gtest.h>

#include <memory>
#include <string>

#include "server/core/image_source.h"
#include "server/markers/marker_detector.h"
#include "server/slam/map_evaluation.h"
#include "server/slam/map_from_images.h"
#include "tests/support/test_env.h"
#include "tools/synth/scene.h"
#include "tools/synth/scene_renderer.h"
#include "tools/synth/sequence.h"
#include "tools/synth/synthetic_image_source.h"

namespace kerf {
namespace {

synth::Scene FastSweep(double rolling_shutter_line_s) {
  synth::Scene scene;
  EXPECT_TRUE(synth::BuiltinScene("workshop-mapping", &scene).ok());
  scene.beam_size.x() = 0.6;
  scene.trajectory.frames = 60;
  scene.trajectory.passes = 2;
  scene.effects.rolling_shutter_line_s = rolling_shutter_line_s;
  return scene;
}

struct SweepRun {
  Status status;
  BeamMap map;
  SegmentedMappingReport report;
};

SweepRun MapSweep(const synth::Scene& scene, bool keep_warped) {
  SweepRun run;
  EXPECT_TRUE(synth::RegisterSyntheticImageSource().ok());
  const std::string json = (testing::TempDir() / "scene.json").string();
  {
    std::FILE* f = std::fopen(json.c_str(), "w");
    EXPECT_NE(f, nullptr);
    const std::string text = synth::SceneToJson(scene);
    std::fwrite(text.data(), 1, text.size(), f);
    std::fclose(f);
  }
  std::unique_ptr<ImageSource> source;
  ImageSourceOptions source_options;
  source_options.grayscale = true;
  run.status = OpenImageSource("synthetic:" + json, source_options, &source);
  if (!run.status.ok()) return run;
  MarkerDetectorOptions detector_options;
  detector_options.family = scene.tags.family;
  detector_options.camera = scene.camera;
  std::unique_ptr<MarkerDetector> detector;
  run.status = CreateMarkerDetector(detector_options, &detector);
  if (!run.status.ok()) return run;
  MapFromImagesOptions options;
  options.mapping.builder.family = scene.tags.family;
  options.mapping.builder.tag_size = scene.tags.size;
  options.mapping.builder.keep_warped_map = keep_warped;
  run.status = MapFromImages(options, scene.camera, source.get(), detector.get(), nullptr, &run.map,
                             &run.report);
  return run;
}

double CornerRms(const synth::Scene& scene, const BeamMap& map) {
  synth::SceneRenderer renderer;
  EXPECT_TRUE(renderer.Init(scene).ok());
  const std::string gt_path = (testing::TempDir() / "gt_markers.yml").string();
  EXPECT_TRUE(synth::WriteGroundTruthMarkers(gt_path, renderer).ok());
  std::vector<MapMarker> truth;
  EXPECT_TRUE(ReadGroundTruthMarkers(gt_path, &truth).ok());
  CornerErrorStats e;
  EXPECT_TRUE(MarkerCornerError(map.markers, truth, &e).ok());
  return e.rms;
}

TEST(WarpedMap, GlobalShutterFastSweepMapsAndPasses) {
  const synth::Scene scene = FastSweep(0.0);
  const SweepRun run = MapSweep(scene, false);
  ASSERT_TRUE(run.status.ok()) << run.status.message();
  const MapResidualCheck& check = run.report.base.quality.residuals;
  EXPECT_FALSE(run.report.base.warped);
  EXPECT_FALSE(check.warped) << check.message;
  // The noise floor of the renders, well under the limit.
  EXPECT_LT(check.rms_px, 0.5 * MapQualityOptions().max_map_rms_px) << run.report.Summary();
  EXPECT_GT(check.keyframes, 10);
  const double rms = CornerRms(scene, run.map);
  EXPECT_LT(rms, 0.2e-3) << "corner RMS " << rms * 1e3 << " mm";
  std::printf(
      "global shutter: %zu tags, map RMS %.3f px, keyframe median %.3f px, corner RMS "
      "%.3f mm\n",
      run.map.markers.size(), check.rms_px, check.median_keyframe_rms_px, rms * 1e3);
}

TEST(WarpedMap, RollingShutterSweepIsRefusedWithTheMeasuredResidual) {
  const synth::Scene scene = FastSweep(30e-6);
  const SweepRun refused = MapSweep(scene, false);
  ASSERT_FALSE(refused.status.ok())
      << "a rolling-shutter map was accepted: " << refused.report.Summary();
  const std::string& message = refused.status.message();
  EXPECT_NE(message.find("warped"), std::string::npos) << message;
  EXPECT_NE(message.find("rolling-shutter"), std::string::npos) << message;
  EXPECT_NE(message.find("calibration"), std::string::npos) << message;
  EXPECT_NE(message.find("limit 0.8 px"), std::string::npos) << message;
  EXPECT_NE(message.find("--allow-warped"), std::string::npos) << message;

  // Kept on request: the same map, marked warped, and really bent against
  // the ground truth (what the refusal protected against).
  const SweepRun kept = MapSweep(scene, true);
  ASSERT_TRUE(kept.status.ok()) << kept.status.message();
  EXPECT_TRUE(kept.report.base.warped) << kept.report.Summary();
  const MapResidualCheck& check = kept.report.base.quality.residuals;
  EXPECT_TRUE(check.warped);
  EXPECT_GT(check.rms_px, MapQualityOptions().max_map_rms_px);
  // The refusal message names the measured RMS.
  char measured[32];
  std::snprintf(measured, sizeof(measured), "%.3g px", check.rms_px);
  EXPECT_NE(message.find(measured), std::string::npos) << measured << " not in: " << message;
  const double rms = CornerRms(scene, kept.map);
  EXPECT_GT(rms, 0.5e-3) << "corner RMS " << rms * 1e3 << " mm: not bent?";
  std::printf(
      "rolling shutter: %zu tags, map RMS %.3f px, keyframe median %.3f px, corner RMS "
      "%.3f mm\n%s\n",
      kept.map.markers.size(), check.rms_px, check.median_keyframe_rms_px, rms * 1e3,
      message.c_str());
}

}  // namespace
}  // namespace kerf
