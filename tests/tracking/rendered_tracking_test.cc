// Tracking on rendered fabrication frames (tools/synth): the real STag
// detector, ROI tracking and the tracker against the scene's exact ground
// truth. Short clips keep the suite fast; bench/tracking records the long runs.
#include <gtest/gtest.h>

#include <memory>

#include "server/markers/marker_detector.h"
#include "server/tracking/tracker.h"
#include "tools/synth/ground_truth_map.h"
#include "tools/synth/scene.h"
#include "tools/synth/scene_renderer.h"

namespace kerf {
namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

// The scene's tags as a map in the beam frame (the tracker alone is measured,
// without mapping error).
std::shared_ptr<const BeamMap> GroundTruthMap(const synth::SceneRenderer& renderer) {
  return std::make_shared<BeamMap>(synth::GroundTruthBeamMap(renderer));
}

struct ClipResult {
  std::vector<TrackingResult> results;
  std::vector<synth::FrameGroundTruth> gt;
};

ClipResult TrackClip(synth::Scene scene, int first, int count, bool detector_lens = false,
                     const TrackerOptions& options = {}) {
  scene.effects.supersampling = 2;  // faster rendering; corners stay area-sampled
  synth::SceneRenderer renderer;
  const Status init = renderer.Init(scene);
  EXPECT_TRUE(init.ok()) << init.message();
  MarkerDetectorOptions detector_options;
  detector_options.family = scene.tags.family;
  if (detector_lens) detector_options.camera = renderer.camera();
  std::unique_ptr<MarkerDetector> detector;
  const Status s = CreateMarkerDetector(detector_options, &detector);
  EXPECT_TRUE(s.ok()) << s.message();
  Tracker tracker(GroundTruthMap(renderer), renderer.camera(), options, std::move(detector));
  ClipResult clip;
  for (int i = first; i < first + count; ++i) {
    synth::RenderedFrame frame;
    const Status r = renderer.Render(i, &frame);
    EXPECT_TRUE(r.ok()) << r.message();
    if (!r.ok()) break;
    clip.results.push_back(tracker.ProcessImage(frame.image, frame.gt.timestamp));
    clip.gt.push_back(frame.gt);
  }
  return clip;
}

double PositionErrorMm(const TrackingResult& r, const synth::FrameGroundTruth& gt) {
  return 1000.0 * (r.T_beam_camera.translation() - gt.T_beam_camera.translation()).norm();
}
double RotationErrorDeg(const TrackingResult& r, const synth::FrameGroundTruth& gt) {
  return kRadToDeg * RotationAngleBetween(r.T_beam_camera.linear(), gt.T_beam_camera.linear());
}

// Drill, fisheye lens, chips and vibration; half of the tags are torn off
// part-way through the clip. Every frame must be tracked, at a fraction of
// the paper's ~1 mm / 0.1° (no alignment: the map is in the ground truth's
// frame).
TEST(RenderedTracking, DrillWithHalfTheTagsCutAway) {
  synth::Scene scene;
  ASSERT_TRUE(synth::BuiltinScene("drill", &scene).ok());
  const int first = 100, count = 10, cut = 105;
  synth::TagDamageSpec damage;
  damage.from_frame = cut;
  damage.kind = "removed";
  for (int id = 0; id < 234; id += 2) damage.ids.push_back(id);  // the drill beam has ids 0..233
  scene.damage.push_back(damage);
  const ClipResult clip = TrackClip(scene, first, count);
  ASSERT_EQ(clip.results.size(), static_cast<size_t>(count));
  double pos = 0, rot = 0, tags_before = 0, tags_after = 0;
  for (size_t i = 0; i < clip.results.size(); ++i) {
    const TrackingResult& r = clip.results[i];
    ASSERT_TRUE(r.has_pose()) << "frame " << first + i << ": " << r.message;
    pos += PositionErrorMm(r, clip.gt[i]);
    rot += RotationErrorDeg(r, clip.gt[i]);
    EXPECT_LT(PositionErrorMm(r, clip.gt[i]), 1.0) << "frame " << first + i;
    if (first + static_cast<int>(i) >= cut) {
      tags_after += r.markers_used();
      for (int id : r.inlier_marker_ids) EXPECT_EQ(id % 2, 1) << "a removed tag was used";
    } else {
      tags_before += r.markers_used();
    }
  }
  pos /= count;
  rot /= count;
  EXPECT_LT(pos, 0.3);   // mm
  EXPECT_LT(rot, 0.05);  // deg
  EXPECT_LT(tags_after / (first + count - cut), 0.7 * tags_before / (cut - first));
  EXPECT_GT(tags_after, 0);
}

// The beam is pushed and turned in the workshop at frame 120 with the tool on
// it: the camera's pose in the beam frame is continuous while the whole
// background jumps. The object-centred tracker must not notice: every frame
// after the first is tracking and accurate. (A jump of T_beam_camera itself
// is Tracker.BeamMovedMidSequence on simulated detections.)
TEST(RenderedTracking, BeamMovedMidSequence) {
  synth::Scene scene;
  ASSERT_TRUE(synth::BuiltinScene("moved-beam", &scene).ok());
  const int first = 117, count = 6;
  const ClipResult clip = TrackClip(scene, first, count);
  ASSERT_EQ(clip.results.size(), static_cast<size_t>(count));
  for (size_t i = 0; i < clip.results.size(); ++i) {
    const TrackingResult& r = clip.results[i];
    const int frame = first + static_cast<int>(i);
    ASSERT_TRUE(r.has_pose()) << "frame " << frame << ": " << r.message;
    EXPECT_LT(PositionErrorMm(r, clip.gt[i]), 1.0) << "frame " << frame;
    EXPECT_LT(RotationErrorDeg(r, clip.gt[i]), 0.2) << "frame " << frame;
    EXPECT_EQ(r.state, frame == first ? TrackingState::kRelocalized : TrackingState::kTracking)
        << "frame " << frame;
  }
}

// Saber saw, detector given the lens as in kerfd: the vibration smears the
// tags in some frames (0-9 of ~30 detected, corners off by 1-5 px). Those
// frames may be lost, but every reported pose must be right within what its
// covariance says. (On an earlier render of these frames one smeared tag gave
// a "relocalized" pose 55 mm off; the rule that refuses it,
// min_markers_against_prior, is tested in Tracker.OneTagDoesNotOverride...;
// this render does not reproduce that frame.)
TEST(RenderedTracking, SaberSawReportsNoWrongPose) {
  synth::Scene scene;
  ASSERT_TRUE(synth::BuiltinScene("saber-saw", &scene).ok());
  const int first = 100, count = 8;
  const ClipResult clip = TrackClip(scene, first, count, /*detector_lens=*/true);
  ASSERT_EQ(clip.results.size(), static_cast<size_t>(count));
  int with_pose = 0;
  for (size_t i = 0; i < clip.results.size(); ++i) {
    const TrackingResult& r = clip.results[i];
    if (!r.has_pose()) continue;
    ++with_pose;
    const double sigma_mm = 1000.0 * PositionSigma(r.covariance);
    EXPECT_LT(PositionErrorMm(r, clip.gt[i]), std::max(1.0, 5.0 * sigma_mm))
        << "frame " << first + i << " (" << ToString(r.state) << ", " << r.markers_used()
        << " tags, sigma " << sigma_mm << " mm)";
  }
  EXPECT_GE(with_pose, count / 2);  // the sharp frames are tracked
}

}  // namespace
}  // namespace kerf
