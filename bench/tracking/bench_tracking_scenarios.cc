// Accuracy and coverage of the tracker on rendered fabrication clips, one row
// per condition the issue names: pinhole and fisheye lens, stripe and ring
// tag layouts, the tool head in view (and not), sawdust chips (none, default,
// heavy), half of the tags cut away mid-clip, the beam moved, and the three
// tools' vibration profiles (drill, circular saw with the cut, saber saw).
//
// Scenes are the tools/synth built-ins with fields changed in code. The map
// is the scene's exact tag map, so errors are the tracker's and the
// detector's, without mapping error, and compared without alignment (the map
// is the ground truth's frame). Prints a Markdown table (the rows of
// docs/benchmarks/tracking.md) with the TSLAM paper's figures as the last row.
//
// Usage: bench_tracking_scenarios [NAME_SUBSTRING]
//   KERF_SCENARIO_FRAMES  frames per clip (default 30: frames 100..129)
//   KERF_SCENARIO_DETECTOR_LENS=1  the detector gets the lens (as kerfd does:
//                         edges fitted in undistorted coordinates)
// Rendering dominates the run time (~1-5 s per frame on a loaded 2-core box).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "server/markers/marker_detector.h"
#include "server/tracking/pose_evaluation.h"
#include "server/tracking/tracker.h"
#include "tools/synth/ground_truth_map.h"
#include "tools/synth/scene.h"
#include "tools/synth/scene_renderer.h"

namespace kerf::bench {
namespace {

struct Scenario {
  std::string name;
  std::string builtin;
  // Changes the built-in scene; `ids` are its tags' ids.
  std::function<void(synth::Scene*, int first, int count, const std::vector<int>& ids)> change;
};

std::vector<Scenario> Scenarios() {
  using Ids = const std::vector<int>&;
  auto none = [](synth::Scene*, int, int, Ids) {};
  return {
      {"drill, fisheye, stripes, tool head, 12 chips", "drill", none},
      {"drill, pinhole lens", "drill",
       [](synth::Scene* s, int, int, Ids) { s->camera = synth::DefaultPinholeCamera(); }},
      {"drill, ring layout", "drill",
       [](synth::Scene* s, int, int, Ids) {
         s->tags.layout = "ring";
         s->tags.faces = {"top", "+y", "-y", "bottom"};
       }},
      {"drill, no tool head", "drill",
       [](synth::Scene* s, int, int, Ids) { s->effects.tool_head = "none"; }},
      {"drill, no chips", "drill", [](synth::Scene* s, int, int, Ids) { s->effects.chips = 0; }},
      {"drill, heavy chips (80)", "drill",
       [](synth::Scene* s, int, int, Ids) { s->effects.chips = 80; }},
      {"drill, half the tags cut mid-clip", "drill",
       [](synth::Scene* s, int first, int count, Ids ids) {
         synth::TagDamageSpec d;
         d.from_frame = first + count / 2;
         d.kind = "removed";
         for (int id : ids) {
           if (id % 2 == 0) d.ids.push_back(id);
         }
         s->damage.push_back(d);
       }},
      {"moved beam (at frame 120)", "moved-beam", none},
      {"circular saw, cut from frame 120", "saw", none},
      {"saber saw", "saber-saw", none},
  };
}

double ThreadCpuMs() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

std::shared_ptr<const BeamMap> GroundTruthMap(const synth::SceneRenderer& renderer) {
  return std::make_shared<BeamMap>(synth::GroundTruthBeamMap(renderer));
}

Status Run(const Scenario& scenario, int first, int count) {
  synth::Scene scene;
  KERF_RETURN_IF_ERROR(synth::BuiltinScene(scenario.builtin, &scene));
  std::vector<int> ids;
  {
    synth::SceneRenderer plain;
    KERF_RETURN_IF_ERROR(plain.Init(scene));
    for (const synth::PlacedTag& t : plain.tags()) ids.push_back(t.id);
  }
  scenario.change(&scene, first, count, ids);
  synth::SceneRenderer renderer;
  KERF_RETURN_IF_ERROR(renderer.Init(scene));
  MarkerDetectorOptions detector_options;
  detector_options.family = scene.tags.family;
  const char* lens = std::getenv("KERF_SCENARIO_DETECTOR_LENS");
  if (lens && std::atoi(lens) != 0) detector_options.camera = renderer.camera();
  std::unique_ptr<MarkerDetector> detector;
  KERF_RETURN_IF_ERROR(CreateMarkerDetector(detector_options, &detector));
  Tracker tracker(GroundTruthMap(renderer), renderer.camera(), {}, std::move(detector));
  std::vector<EvalPose> est, gt;
  std::vector<double> cpu_ms;
  int states[3] = {0, 0, 0};
  double visible = 0;
  for (int i = first; i < first + count && i < renderer.num_frames(); ++i) {
    synth::RenderedFrame frame;
    KERF_RETURN_IF_ERROR(renderer.Render(i, &frame));
    const double start = ThreadCpuMs();
    const TrackingResult r = tracker.ProcessImage(frame.image, frame.gt.timestamp);
    cpu_ms.push_back(ThreadCpuMs() - start);
    for (const synth::TagGroundTruth& t : frame.gt.tags) {
      visible += t.corners_in_image && t.visible_fraction > 0.99 ? 1 : 0;
    }
    ++states[static_cast<int>(r.state)];
    gt.push_back({frame.gt.timestamp, frame.gt.T_beam_camera, -1});
    if (r.has_pose()) est.push_back({r.timestamp, r.T_beam_camera, r.markers_used()});
  }
  PoseEvaluationOptions options;
  options.align = false;
  PoseEvaluation eval;
  KERF_RETURN_IF_ERROR(EvaluatePoses(options, est, gt, {}, &eval));
  const OperationEvaluation& e = eval.sequence;
  std::sort(cpu_ms.begin(), cpu_ms.end());
  const double median_ms = cpu_ms.empty() ? 0.0 : cpu_ms[cpu_ms.size() / 2];
  std::printf(
      "| %s | %d | %.1f / %.1f | %.3f / %.3f | %.4f / %.4f | %.0f %.0f %.0f %.0f %.0f | %d / %d / "
      "%d | %.2f |\n",
      scenario.name.c_str(), e.gt_frames, visible / std::max(1, e.gt_frames), e.tags.mean,
      e.position_mm.mean, e.position_mm.max, e.rotation_deg.mean, e.rotation_deg.max,
      e.cfv_percent[0], e.cfv_percent[1], e.cfv_percent[2], e.cfv_percent[3], e.cfv_percent[4],
      states[static_cast<int>(TrackingState::kTracking)],
      states[static_cast<int>(TrackingState::kRelocalized)],
      states[static_cast<int>(TrackingState::kLost)], median_ms);
  std::fflush(stdout);
  return Status::Ok();
}

}  // namespace
}  // namespace kerf::bench

int main(int argc, char** argv) {
  const char* frames_env = std::getenv("KERF_SCENARIO_FRAMES");
  const int count = frames_env && *frames_env ? std::max(5, std::atoi(frames_env)) : 30;
  const int first = 100;
  const std::string filter = argc > 1 ? argv[1] : "";
  const char* lens = std::getenv("KERF_SCENARIO_DETECTOR_LENS");
  std::printf(
      "frames %d..%d of each clip; errors without alignment (map = ground-truth frame); "
      "detector %s the lens\n\n",
      first, first + count - 1, lens && std::atoi(lens) != 0 ? "with" : "without");
  std::printf(
      "| condition | frames | tags visible (GT) / used | position mean / max (mm) | rotation mean "
      "/ "
      "max (deg) | CFV per fifth (%%) | tracking / relocalized / lost | median CPU (ms) |\n"
      "|---|---|---|---|---|---|---|---|\n");
  int failures = 0;
  for (const kerf::bench::Scenario& s : kerf::bench::Scenarios()) {
    if (!filter.empty() && s.name.find(filter) == std::string::npos) continue;
    const kerf::Status st = kerf::bench::Run(s, first, count);
    if (!st.ok()) {
      std::fprintf(stderr, "%s: %s\n", s.name.c_str(), st.message().c_str());
      ++failures;
    }
  }
  std::printf(
      "| **goal (issue 5)** | | | mean <= 0.2 | mean <= 0.02 | >= 98 in every fifth | | <= 4 |\n"
      "| **TSLAM paper (Tables 1/2)** | | | ~1 mean | ~0.1 mean | 72-99 per tool | | |\n");
  return failures == 0 ? 0 : 1;
}
