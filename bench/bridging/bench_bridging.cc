// Bridging a 3 m beam with tags only at the ends (issue 4, the paper's
// Fig. 7): the builtin scene `sparse-3m-mapping` rendered in memory (tools/synth),
// STag detection, SegmentedMapBuilder with keypoints off and on (what
// `kerf map --keypoints off|on` runs), each map evaluated against the
// renderer's ground truth:
//   - tags mapped at the low (x < 0) and high (x > 0) end / mappable;
//   - corner RMS / max after a rigid alignment of the whole map
//     (MarkerCornerError), and of each end alone;
//   - length error: distance between the centres of the two mapped tags
//     farthest apart along the beam (one per end) minus the true distance;
//   - bend: largest (y, z) error of a tag centre after the whole-map alignment;
//   - ATE RMS over the frames localized in the final map;
//   - frames tracked from keypoints, CPU ms per frame of AddFrame (one
//     thread; detection excluded) and of Finish.
// Also a texture probe: ORB features per frame in the tag-free middle, on the
// beam (the ray hits the solid) and off it (floor, walls).
//
//   bench_bridging [--every N] [--frames N] [--keypoints on|off|both] [--probe-only]
//                  [--save-crop PNG] [--map-out PREFIX]
#include <sys/resource.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fstream>
#include <map>
#include <memory>
#include <numbers>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "bench/support/bench_clock.h"
#include "mapstore/map_file.h"
#include "server/markers/marker_detector.h"
#include "server/slam/keypoint_map.h"
#include "server/slam/map_evaluation.h"
#include "server/slam/segmented_map_builder.h"
#include "tools/synth/ground_truth_map.h"
#include "tools/synth/scene.h"
#include "tools/synth/scene_renderer.h"

namespace kerf {
namespace {

using bench::LoadAverage;
using bench::ThreadCpuSeconds;

struct Frames {
  std::vector<int> index;
  std::vector<double> timestamp;
  std::vector<Rigid3d> T_beam_camera;
  std::vector<cv::Mat> images;
  std::vector<std::vector<MarkerObservation>> observations;
  double render_cpu = 0, detect_cpu = 0;
};

Eigen::Vector3d Centre(const MapMarker& m) {
  return 0.25 * (m.corners[0] + m.corners[1] + m.corners[2] + m.corners[3]);
}

struct Result {
  Status status;
  BeamMap map;
  SegmentedMappingReport report;
  double add_frame_ms = 0, finish_s = 0;
};

bool g_verbose = false;
KeypointOptions g_keypoints;  // --kp NAME=VALUE overrides

Result RunMapping(const Camera& camera, const Frames& frames, bool keypoints) {
  SegmentedMapBuilderOptions options;
  options.builder.keypoints = g_keypoints;
  options.builder.keypoints.enabled = keypoints;
  SegmentedMapBuilder mapper(camera, options);
  Result r;
  const double t0 = ThreadCpuSeconds();
  for (size_t f = 0; f < frames.index.size(); ++f) {
    const MappingFrameResult fr =
        mapper.AddFrame(frames.index[f], frames.timestamp[f], frames.observations[f],
                        keypoints ? frames.images[f] : cv::Mat());
    if (g_verbose) {
      // Relative motion since the previous frame, estimated vs true.
      static Rigid3d last_est = Rigid3d::Identity();
      static bool have_last = false;
      double dt_est = 0, dt_gt = 0, dr_gt = 0, err = 0;
      if (f > 0) {
        const Rigid3d gt_rel = frames.T_beam_camera[f - 1].inverse() * frames.T_beam_camera[f];
        dt_gt = gt_rel.translation().norm();
        dr_gt = Eigen::AngleAxisd(gt_rel.linear()).angle() * 180 / std::numbers::pi;
        if (fr.tracked && have_last) {
          const Rigid3d est_rel = last_est.inverse() * fr.T_beam_camera;
          dt_est = est_rel.translation().norm();
          err = (est_rel.translation() - gt_rel.translation()).norm();
        }
      }
      have_last = fr.tracked;
      last_est = fr.T_beam_camera;
      std::fprintf(stderr,
                   "frame %d x %.2f: tracked %d kf %d markers %d keypoints %d | step gt %.1f mm "
                   "%.2f deg, est %.1f mm, err %.2f mm (%.4f %.4f %.4f) %s\n",
                   frames.index[f], frames.T_beam_camera[f].translation().x(), fr.tracked,
                   fr.keyframe, fr.markers_used, fr.keypoints_used, dt_gt * 1e3, dr_gt,
                   dt_est * 1e3, err * 1e3, fr.T_beam_camera.translation().x(),
                   fr.T_beam_camera.translation().y(), fr.T_beam_camera.translation().z(),
                   fr.note.c_str());
    }
  }
  const double t1 = ThreadCpuSeconds();
  r.add_frame_ms = 1e3 * (t1 - t0) / double(frames.index.size());
  r.status = mapper.Finish(&r.map, &r.report);
  r.finish_s = ThreadCpuSeconds() - t1;
  return r;
}

void Report(const char* label, const Result& r, const Frames& frames,
            const std::vector<MapMarker>& mappable) {
  if (!r.status.ok()) {
    std::printf("| %s | mapping failed: %s |\n", label, r.status.message().c_str());
    return;
  }
  std::map<int, const MapMarker*> truth;
  int mappable_low = 0, mappable_high = 0;
  for (const MapMarker& m : mappable) {
    truth[m.id] = &m;
    (Centre(m).x() < 0 ? mappable_low : mappable_high)++;
  }
  int low = 0, high = 0;
  std::vector<MapMarker> truth_low, truth_high;
  for (const MapMarker& m : r.map.markers) {
    auto it = truth.find(m.id);
    if (it == truth.end()) continue;
    (Centre(*it->second).x() < 0 ? low : high)++;
  }
  for (const MapMarker& m : mappable) (Centre(m).x() < 0 ? truth_low : truth_high).push_back(m);
  CornerErrorStats all, e_low, e_high;
  const bool all_ok = MarkerCornerError(r.map.markers, mappable, &all).ok();
  const bool low_ok = low > 0 && MarkerCornerError(r.map.markers, truth_low, &e_low).ok();
  const bool high_ok = high > 0 && MarkerCornerError(r.map.markers, truth_high, &e_high).ok();
  double length_error = std::nan(""), bend = 0;
  if (all_ok) {
    const MapMarker *lo = nullptr, *hi = nullptr;
    for (const MapMarker& m : r.map.markers) {
      auto it = truth.find(m.id);
      if (it == truth.end()) continue;
      const Eigen::Vector3d e = all.T_truth_map * Centre(m) - Centre(*it->second);
      bend = std::max(bend, std::hypot(e.y(), e.z()));
      const double x = Centre(*it->second).x();
      if (!lo || x < Centre(*truth[lo->id]).x()) lo = &m;
      if (!hi || x > Centre(*truth[hi->id]).x()) hi = &m;
    }
    if (lo && hi && Centre(*truth[lo->id]).x() < 0 && Centre(*truth[hi->id]).x() > 0) {
      length_error = (Centre(*hi) - Centre(*lo)).norm() -
                     (Centre(*truth[hi->id]) - Centre(*truth[lo->id])).norm();
    }
  }
  if (g_verbose && all_ok) {
    // Keypoints against the beam's box: distance to the nearest face.
    std::vector<double> d, signed_d;
    for (const Keypoint& k : r.map.keypoints) {
      const Eigen::Vector3d p = all.T_truth_map * k.position_beam;
      const Eigen::Vector3d q = p.cwiseAbs() - Eigen::Vector3d(1.5, 0.07, 0.07);
      const double sd = q.maxCoeff() < 0 ? q.maxCoeff() : q.cwiseMax(0.0).norm();
      signed_d.push_back(sd);
      d.push_back(std::abs(sd));
    }
    std::sort(signed_d.begin(), signed_d.end());
    if (!d.empty())
      std::fprintf(stderr, "signed distance (outside +): median %.2f mm\n",
                   1e3 * signed_d[d.size() / 2]);
    std::sort(d.begin(), d.end());
    if (!d.empty()) {
      std::fprintf(stderr,
                   "keypoints: %zu, distance to the beam surface: median %.2f mm, 90%% %.2f mm, "
                   "within 1 mm %.0f%%\n",
                   d.size(), 1e3 * d[d.size() / 2], 1e3 * d[d.size() * 9 / 10],
                   100.0 * double(std::lower_bound(d.begin(), d.end(), 1e-3) - d.begin()) /
                       double(d.size()));
    }
  }
  std::vector<StampedPose> est, gt;
  for (const TrajectoryPose& p : r.report.trajectory) est.push_back({p.timestamp, p.T_beam_camera});
  for (size_t f = 0; f < frames.index.size(); ++f)
    gt.push_back({frames.timestamp[f], frames.T_beam_camera[f]});
  TrajectoryErrorStats ate;
  const bool ate_ok = AbsoluteTrajectoryError(est, gt, 1e-4, &ate).ok();
  auto mm = [](bool ok, double v, int d) {
    char b[32];
    if (!ok || !std::isfinite(v)) return std::string("—");
    std::snprintf(b, sizeof(b), "%.*f", d, v * 1e3);
    return std::string(b);
  };
  std::printf(
      "| %s | %d + %d / %d + %d | %d / %d | %s / %s | %s / %s | %s | %s | %s (%zu of %zu "
      "frames) | %d | %zu | %.1f | %.2f | %s |\n",
      label, low, high, mappable_low, mappable_high, r.report.segments_merged, r.report.segments,
      mm(all_ok, all.rms, 2).c_str(), mm(all_ok, all.max, 2).c_str(),
      mm(low_ok, e_low.rms, 3).c_str(), mm(high_ok, e_high.rms, 3).c_str(),
      mm(all_ok, length_error, 2).c_str(), mm(all_ok, bend, 2).c_str(),
      mm(ate_ok, ate.ate_rms, 2).c_str(), r.report.trajectory.size(), frames.index.size(),
      r.report.base.frames_tracked_by_keypoints, r.map.keypoints.size(), r.add_frame_ms, r.finish_s,
      LoadAverage().c_str());
  std::fflush(stdout);
}

// ORB features on and off the beam in frames whose view centre is in the
// tag-free middle (|x| < 0.9 m).
void Probe(synth::SceneRenderer* renderer, const Frames& frames, const std::string& crop_png) {
  KeypointOptions ko;
  KeypointMap km(renderer->camera(), ko);
  const Camera& cam = renderer->camera();
  double on = 0, off = 0;
  int n = 0;
  bool saved = false;
  for (size_t f = 0; f < frames.index.size(); ++f) {
    const Rigid3d& T = frames.T_beam_camera[f];
    // Where the optical axis meets the beam's centre plane (roughly).
    const Eigen::Vector3d axis = T.linear().col(2);
    const Eigen::Vector3d c = T.translation();
    if (std::abs(c.x() + axis.x() * 0.3) > 0.9) continue;
    const KeypointFeatures feats = km.Extract(frames.images[f]);
    int n_on = 0;
    for (size_t i = 0; i < feats.size(); ++i) {
      Eigen::Vector3d ray;
      if (!cam.Unproject(feats.pixels[i], &ray)) continue;
      synth::SolidHit hit;
      n_on += renderer->solid().Intersect(c, T.linear() * ray, frames.index[f], &hit);
    }
    on += n_on;
    off += double(feats.size()) - n_on;
    ++n;
    if (!saved && !crop_png.empty() && crop_png.size() > 4 && f >= frames.index.size() / 8) {
      // A 320x180 crop at the image centre, shown at 2x.
      cv::Mat crop = frames.images[f](cv::Rect(cam.width / 2 - 160, cam.height / 2 - 90, 320, 180));
      cv::Mat big;
      cv::resize(crop, big, cv::Size(), 2.0, 2.0, cv::INTER_NEAREST);
      cv::imwrite(crop_png, big);
      cv::Mat half;
      cv::resize(frames.images[f], half, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
      cv::imwrite(crop_png.substr(0, crop_png.size() - 4) + "-frame.png", half);
      saved = true;
    }
  }
  std::printf(
      "texture probe: %d frames in the tag-free middle, ORB (%d features, FAST %d) per "
      "frame: %.0f on the beam, %.0f off it\n\n",
      n, ko.orb_features, ko.orb_fast_threshold, n ? on / n : 0.0, n ? off / n : 0.0);
}

// NAME=VALUE for a few KeypointOptions fields (experiments; docs list the
// defaults).
bool SetOption(const std::string& kv, KeypointOptions* o) {
  const size_t eq = kv.find('=');
  const std::string k = kv.substr(0, eq);
  const double v = eq == std::string::npos ? 0.0 : std::atof(kv.substr(eq + 1).c_str());
  if (k == "min_parallax_deg")
    o->min_parallax_deg = v;
  else if (k == "triangulation_neighbours")
    o->triangulation_neighbours = int(v);
  else if (k == "orb_features")
    o->orb_features = int(v);
  else if (k == "orb_fast_threshold")
    o->orb_fast_threshold = int(v);
  else if (k == "search_radius_px")
    o->search_radius_px = v;
  else if (k == "keyframe_translation_m")
    o->keyframe_translation_m = v;
  else if (k == "keyframe_angle_deg")
    o->keyframe_angle_deg = v;
  else if (k == "min_tracking_inliers")
    o->min_tracking_inliers = int(v);
  else if (k == "marker_corner_sigma_px")
    o->marker_corner_sigma_px = v;
  else if (k == "max_reprojection_px")
    o->max_reprojection_px = v;
  else if (k == "tau_m")
    o->tau_m = v;
  else {
    std::fprintf(stderr, "unknown keypoint option '%s'\n", k.c_str());
    return false;
  }
  return true;
}

int Main(int argc, char** argv) {
  std::vector<std::string> variants;
  int every = 2, max_frames = 0;
  std::string keypoints = "both", crop_png, map_out;
  bool probe_only = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "%s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--every")
      every = std::stoi(next());
    else if (a == "--frames")
      max_frames = std::stoi(next());
    else if (a == "--keypoints")
      keypoints = next();
    else if (a == "--probe-only")
      probe_only = true;
    else if (a == "--verbose")
      g_verbose = true;
    else if (a == "--kp") {
      if (!SetOption(next(), &g_keypoints)) return 2;
    } else if (a == "--variant")
      variants.push_back(next());
    else if (a == "--save-crop")
      crop_png = next();
    else if (a == "--map-out")
      map_out = next();
    else {
      std::fprintf(stderr,
                   "usage: bench_bridging [--every N] [--frames N] [--keypoints on|off|both] "
                   "[--probe-only] [--save-crop PNG] [--map-out PREFIX]\n");
      return 2;
    }
  }
  if (every < 1 || (keypoints != "on" && keypoints != "off" && keypoints != "both")) {
    std::fprintf(stderr, "bad --every or --keypoints\n");
    return 2;
  }
  synth::Scene scene;
  Status s = synth::BuiltinScene("sparse-3m-mapping", &scene);
  if (!s.ok()) {
    std::fprintf(stderr, "%s\n", s.message().c_str());
    return 1;
  }
  synth::SceneRenderer renderer;
  s = renderer.Init(scene);
  if (!s.ok()) {
    std::fprintf(stderr, "%s\n", s.message().c_str());
    return 1;
  }
  std::unique_ptr<MarkerDetector> detector;
  MarkerDetectorOptions det;
  det.family = scene.tags.family;
  det.camera = scene.camera;
  s = CreateMarkerDetector(det, &detector);
  if (!s.ok()) {
    std::fprintf(stderr, "%s\n", s.message().c_str());
    return 1;
  }
  Frames frames;
  const int last =
      max_frames > 0 ? std::min(renderer.num_frames(), max_frames * every) : renderer.num_frames();
  std::fprintf(stderr, "rendering %d frames of sparse-3m-mapping ...\n",
               (last + every - 1) / every);
  for (int i = 0; i < last; i += every) {
    synth::RenderedFrame frame;
    double t0 = ThreadCpuSeconds();
    s = renderer.Render(i, &frame);
    if (!s.ok()) {
      std::fprintf(stderr, "frame %d: %s\n", i, s.message().c_str());
      return 1;
    }
    const double t1 = ThreadCpuSeconds();
    frames.render_cpu += t1 - t0;
    std::vector<MarkerObservation> obs;
    if (!probe_only) {
      for (const MarkerDetection& d : detector->Detect(frame.image)) {
        if (d.family.empty() || d.family == scene.tags.family) obs.push_back({d.id, d.corners});
      }
    }
    frames.detect_cpu += ThreadCpuSeconds() - t1;
    frames.index.push_back(i);
    frames.timestamp.push_back(frame.gt.timestamp);
    frames.T_beam_camera.push_back(frame.gt.T_beam_camera);
    frames.images.push_back(frame.image);
    frames.observations.push_back(std::move(obs));
  }
  std::printf(
      "sparse-3m-mapping, %zu frames (every %d of %d at %.0f fps), %dx%d; render %.0f ms, "
      "detect %.1f ms CPU per frame; load %s\n\n",
      frames.index.size(), every, renderer.num_frames(), scene.trajectory.fps, scene.camera.width,
      scene.camera.height, 1e3 * frames.render_cpu / double(frames.index.size()),
      1e3 * frames.detect_cpu / double(frames.index.size()), LoadAverage().c_str());
  Probe(&renderer, frames, crop_png);
  if (probe_only) return 0;

  // Mappable: tags >= 90 % in view in >= 3 of the frames used.
  std::map<int, int> views;
  for (int i : frames.index) {
    synth::FrameGroundTruth gt;
    if (!renderer.GroundTruth(i, &gt).ok()) continue;
    for (const synth::TagGroundTruth& t : gt.tags) {
      if (t.corners_in_image && t.visible_fraction >= 0.9) ++views[t.id];
    }
  }
  std::vector<MapMarker> mappable;
  for (const MapMarker& m : synth::GroundTruthBeamMap(renderer).markers) {
    if (views[m.id] >= 3) mappable.push_back(m);
  }

  std::printf(
      "| keypoints | tags mapped low + high / mappable | maps merged / segments | corner RMS / "
      "max (mm) | each end alone, RMS (mm) | length error (mm) | bend (mm) | ATE RMS (mm) | "
      "frames from keypoints | keypoints in map | AddFrame CPU (ms/frame) | Finish CPU (s) | "
      "load |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const bool on : {false, true}) {
    if ((on && keypoints == "off") || (!on && keypoints == "on")) continue;
    const Result r = RunMapping(scene.camera, frames, on);
    Report(on ? "on" : "off", r, frames, mappable);
    if (!map_out.empty() && r.status.ok()) {
      const std::string path = map_out + (on ? "-on.kmap" : "-off.kmap");
      const Status w = WriteMapFile(path, r.map);
      if (!w.ok()) std::fprintf(stderr, "%s\n", w.message().c_str());
    }
  }
  const KeypointOptions defaults = g_keypoints;
  for (const std::string& v : variants) {
    g_keypoints = defaults;
    std::string rest = v;
    bool ok = true;
    while (!rest.empty() && ok) {
      const size_t comma = rest.find(',');
      ok = SetOption(rest.substr(0, comma), &g_keypoints);
      rest = comma == std::string::npos ? "" : rest.substr(comma + 1);
    }
    if (!ok) return 2;
    Report(v.c_str(), RunMapping(scene.camera, frames, true), frames, mappable);
  }
  return 0;
}

}  // namespace
}  // namespace kerf

int main(int argc, char** argv) { return kerf::Main(argc, argv); }
