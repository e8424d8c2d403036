// Issue #20, item 5: a calibration file in TSLAM's convention
// (`fisheye_model: 1`) was read as a pinhole camera and tracking ran at
// 47 mm / 14 degrees with no warning. Here a fisheye fabrication clip is
// rendered (tools/synth, the drill built-in), its camera written the way
// TSLAM's ImageParams::saveToXMLFile writes it (float matrices, 1x5
// coefficients, fisheye_model: 1), and `kerf track` runs on the PNGs with
// that file: the poses must be as accurate as with Kerf's own calibration,
// and the command must say which camera model it used. The same file with
// the switch removed (what the old reader effectively saw) gives the symptom.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "mapstore/map_file.h"
#include "server/core/tum_trajectory.h"
#include "tests/support/test_env.h"
#include "tools/kerf/commands.h"
#include "tools/synth/ground_truth_map.h"
#include "tools/synth/scene.h"
#include "tools/synth/scene_renderer.h"

namespace kerf {
namespace {

namespace fs = std::filesystem;

int RunCommand(int (*command)(int, char**), std::vector<std::string> args) {
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  return command(static_cast<int>(argv.size()), argv.data());
}

std::string Float(double v) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.9g", static_cast<double>(static_cast<float>(v)));
  return buffer;
}

// TSLAM's layout for a fisheye camera (src/imageparams.cpp saveToXMLFile).
std::string TslamFisheyeFile(const Camera& c, bool with_switch) {
  std::string text = "%YAML:1.0\n---\nimage_width: " + std::to_string(c.width) +
                     "\nimage_height: " + std::to_string(c.height) +
                     "\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: f\n"
                     "   data: [ " +
                     Float(c.fx()) + ", 0., " + Float(c.cx()) + ", 0., " + Float(c.fy()) + ", " +
                     Float(c.cy()) +
                     ", 0., 0., 1. ]\ndistortion_coefficients: !!opencv-matrix\n   rows: 1\n"
                     "   cols: 5\n   dt: f\n   data: [ " +
                     Float(c.params[4]) + ", " + Float(c.params[5]) + ", " + Float(c.params[6]) +
                     ", " + Float(c.params[7]) + ", 0. ]\nbaseline: -1.\nrgb_depthscale: 1.\n";
  if (with_switch) text += "fisheye_model: 1\n";
  return text;
}

struct TrackedClip {
  int exit_code = -1;
  std::string stderr_text;
  int tracked = 0;
  double mean_position_mm = 0.0;
  double mean_rotation_deg = 0.0;
};

struct RenderedClip {
  fs::path dir;
  Camera camera;
};

// The drill built-in's frames 100..107, its ground-truth map and poses.
RenderedClip RenderClip(int first, int count) {
  RenderedClip clip;
  clip.dir = testing::TempDir();
  synth::Scene scene;
  EXPECT_TRUE(synth::BuiltinScene("drill", &scene).ok());
  scene.effects.supersampling = 2;  // faster; corners stay area-sampled
  EXPECT_EQ(scene.camera.model, CameraModelType::kFisheye);
  synth::SceneRenderer renderer;
  EXPECT_TRUE(renderer.Init(scene).ok());
  clip.camera = renderer.camera();
  fs::create_directories(clip.dir / "frames");
  std::vector<TumPose> gt;
  for (int i = 0; i < count; ++i) {
    synth::RenderedFrame frame;
    EXPECT_TRUE(renderer.Render(first + i, &frame).ok());
    char name[32];
    std::snprintf(name, sizeof(name), "%06d.png", i);
    EXPECT_TRUE(cv::imwrite((clip.dir / "frames" / name).string(), frame.image));
    gt.push_back({frame.gt.timestamp, frame.gt.T_beam_camera, {}});
  }
  EXPECT_TRUE(WriteTumTrajectory((clip.dir / "gt.tum").string(), gt).ok());
  EXPECT_TRUE(
      WriteMapFile((clip.dir / "beam.kmap").string(), synth::GroundTruthBeamMap(renderer)).ok());
  return clip;
}

TrackedClip Track(const fs::path& dir, const std::string& calib_text, const std::string& name) {
  const std::string calib = (dir / (name + ".yml")).string();
  std::ofstream(calib) << calib_text;
  const std::string out = (dir / (name + ".tum")).string();
  TrackedClip clip;
  ::testing::internal::CaptureStderr();
  clip.exit_code =
      RunCommand(cli::RunTrack, {"track", "--map", (dir / "beam.kmap").string(), "--input",
                                 (dir / "frames").string(), "--calib", calib, "-o", out,
                                 "--timestamps", (dir / "gt.tum").string(), "-q"});
  clip.stderr_text = ::testing::internal::GetCapturedStderr();
  std::vector<TumPose> est, gt;
  if (clip.exit_code != 0 || !ReadTumTrajectory(out, &est).ok()) return clip;
  EXPECT_TRUE(ReadTumTrajectory((dir / "gt.tum").string(), &gt).ok());
  for (const TumPose& e : est) {
    for (const TumPose& g : gt) {
      if (std::abs(e.timestamp - g.timestamp) > 1e-6) continue;
      clip.mean_position_mm += 1000.0 * (e.T.translation() - g.T.translation()).norm();
      clip.mean_rotation_deg += RotationAngleBetween(e.T.rotation(), g.T.rotation()) * 180.0 / M_PI;
      ++clip.tracked;
    }
  }
  if (clip.tracked > 0) {
    clip.mean_position_mm /= clip.tracked;
    clip.mean_rotation_deg /= clip.tracked;
  }
  return clip;
}

TEST(TslamFisheyeTracking, FisheyeModelOneTracksAccuratelyAndSaysSo) {
  constexpr int kFrames = 8;
  const RenderedClip rendered = RenderClip(100, kFrames);
  const TrackedClip clip = Track(rendered.dir, TslamFisheyeFile(rendered.camera, true), "tslam");
  ASSERT_EQ(clip.exit_code, 0) << clip.stderr_text;
  EXPECT_NE(
      clip.stderr_text.find("camera: fisheye (Kannala-Brandt, 4 coefficients) 1280x720 from "),
      std::string::npos)
      << clip.stderr_text;
  EXPECT_NE(clip.stderr_text.find("(TSLAM fisheye_model: 1)"), std::string::npos)
      << clip.stderr_text;
  EXPECT_EQ(clip.tracked, kFrames);
  EXPECT_LT(clip.mean_position_mm, 0.5);  // the rendered drill clips: ~0.1 mm
  EXPECT_LT(clip.mean_rotation_deg, 0.1);
  std::printf("fisheye_model: 1 -> %d/%d frames, %.3f mm, %.4f deg\n", clip.tracked, kFrames,
              clip.mean_position_mm, clip.mean_rotation_deg);

  // The symptom: without the switch the same numbers describe a pinhole lens
  // (what the old reader made of the file), which this clip cannot be
  // tracked with accurately.
  const TrackedClip pinhole =
      Track(rendered.dir, TslamFisheyeFile(rendered.camera, false), "as_pinhole");
  EXPECT_NE(pinhole.stderr_text.find("camera: pinhole"), std::string::npos) << pinhole.stderr_text;
  std::printf("read as pinhole -> exit %d, %d/%d frames, %.1f mm, %.2f deg\n", pinhole.exit_code,
              pinhole.tracked, kFrames, pinhole.mean_position_mm, pinhole.mean_rotation_deg);
  EXPECT_TRUE(pinhole.tracked < kFrames / 2 || pinhole.mean_position_mm > 10.0);
}

}  // namespace
}  // namespace kerf
