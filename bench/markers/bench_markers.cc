// Detector speed and quality on rendered 1280x720 frames through the TSLAM
// RunCam lens: a stripe of 12 touching 20 mm tags at 10..60 cm, sharp and
// degraded (blur 0.7 px, noise 2, sawdust), for STag (ours), libapriltag and
// OpenCV ArUco. Each benchmark cycles over the frames once per iteration
// (single thread) and reports per-frame median/p95 ms, detection rate of the
// fully visible tags, wrong ids and corner error RMS/p95 (px).
//
// Also: the same STag frames timed with the AprilTag and ArUco detectors
// (nothing to decode: the cost of their quad search on identical pixels), ROI
// mode (regions from the ground-truth corners shifted by 3 px, the tracking
// case), and the STag ellipse refinement's effect on pose jitter.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <ctime>
#include <map>
#include <numbers>
#include <random>

#include "server/core/sample_stats.h"
#include "server/markers/marker_detector.h"
#include "server/markers/marker_pose.h"
#include "server/markers/marker_texture.h"
#include "tests/markers/marker_render.h"

namespace kerf {
namespace {

struct Frame {
  cv::Mat image;
  std::vector<testing::PlacedMarker> markers;
  std::vector<std::array<Eigen::Vector2d, 4>> truth;
  std::vector<bool> visible;
  bool sharp = true;
};

const std::vector<Frame>& Frames(const std::string& family) {
  static std::map<std::string, std::vector<Frame>> cache;
  auto it = cache.find(family);
  if (it != cache.end()) return it->second;
  const Camera camera = testing::RunCamLikeCamera();
  std::mt19937 rng(1);
  std::vector<Frame> frames;
  double ratio = 1.25;
  (void)MarkerFamilyTileRatio(family, &ratio);  // tiles touch, as on a stripe
  const int first_id = family.rfind("stag", 0) == 0 ? 470 : 10;
  for (double distance : {0.1, 0.2, 0.3, 0.45, 0.6}) {
    Frame sharp;
    const Rigid3d T_stripe = testing::MarkerPoseAt(distance, -0.05, 0.05, 0.05, 0.35, 0.25);
    for (int k = 0; k < 12; ++k) {
      Rigid3d T = T_stripe;
      T.translation() += T_stripe.linear() * Eigen::Vector3d((k - 5.5) * ratio * 0.02, 0, 0);
      sharp.markers.push_back({family, first_id + k, 0.02, T});
    }
    sharp.image = testing::RenderMarkers(camera, sharp.markers, 90, 3);
    for (const auto& m : sharp.markers) {
      const auto t = testing::TrueCorners(camera, m);
      bool inside = true;
      for (const auto& c : t) inside = inside && c.allFinite() && camera.InImage(c, 3.0);
      sharp.truth.push_back(t);
      sharp.visible.push_back(inside);
    }
    Frame degraded = sharp;
    degraded.image = sharp.image.clone();
    degraded.sharp = false;
    testing::Degrade(&degraded.image, 0.7, 2.0, 150, &rng);
    frames.push_back(std::move(sharp));
    frames.push_back(std::move(degraded));
  }
  return cache[family] = std::move(frames);
}

std::unique_ptr<MarkerDetector> Make(const std::string& family, bool ellipse = false,
                                     bool with_camera = false, double edge_blur = -1.0) {
  MarkerDetectorOptions options;
  options.family = family;
  if (edge_blur >= 0.0) options.stag_edge_blur_px = edge_blur;
  if (with_camera) options.camera = testing::RunCamLikeCamera();
  options.stag_ellipse_refinement = ellipse;
  std::unique_ptr<MarkerDetector> detector;
  const Status status = CreateMarkerDetector(options, &detector);
  if (!status.ok()) {
    std::fprintf(stderr, "%s\n", status.message().c_str());
    std::abort();
  }
  return detector;
}

double ThreadCpuMs() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e3 * ts.tv_sec + 1e-6 * ts.tv_nsec;
}

// Runs `detector` over `frames` each iteration; quality against the frames'
// truth when `score` (the frames carry the detector's own family).
void RunFrames(benchmark::State& state, MarkerDetector* detector, const std::vector<Frame>& frames,
               bool score, bool roi) {
  std::vector<double> ms;
  int visible = 0, found = 0, wrong = 0;
  // Detection rate by tag side in pixels: < 20, 20-40, 40-80, >= 80.
  int bin_visible[4] = {0, 0, 0, 0}, bin_found[4] = {0, 0, 0, 0};
  std::vector<double> corner_err, corner_err_sharp;
  bool first_pass = true;
  for (auto _ : state) {
    for (const Frame& f : frames) {
      std::vector<cv::Rect> regions;
      if (roi) {
        std::vector<std::array<Eigen::Vector2d, 4>> predicted;
        for (size_t i = 0; i < f.truth.size(); ++i) {
          if (!f.visible[i]) continue;
          auto q = f.truth[i];
          for (auto& c : q) c += Eigen::Vector2d(3.0, -2.0);
          predicted.push_back(q);
        }
        regions = RegionsAroundQuads(predicted, f.image.size());
      }
      // Thread CPU time: the machine is shared, wall time would count others.
      const double t0 = ThreadCpuMs();
      const auto dets =
          roi ? detector->DetectInRegions(f.image, regions) : detector->Detect(f.image);
      const double t1 = ThreadCpuMs();
      benchmark::DoNotOptimize(dets.data());
      ms.push_back(t1 - t0);
      if (!score || !first_pass) continue;
      for (const auto& d : dets) {
        bool known = false;
        for (size_t i = 0; i < f.markers.size(); ++i) {
          if (f.markers[i].id != d.id) continue;
          known = true;
          for (int c = 0; c < 4; ++c) {
            const double e = (d.corners[c] - f.truth[i][c]).norm();
            corner_err.push_back(e);
            if (f.sharp) corner_err_sharp.push_back(e);
          }
        }
        if (!known) ++wrong;
      }
      for (size_t i = 0; i < f.markers.size(); ++i) {
        if (!f.visible[i]) continue;
        ++visible;
        const auto& t = f.truth[i];
        const double side = 0.25 * ((t[1] - t[0]).norm() + (t[2] - t[1]).norm() +
                                    (t[3] - t[2]).norm() + (t[0] - t[3]).norm());
        const int bin = side < 20 ? 0 : side < 40 ? 1 : side < 80 ? 2 : 3;
        ++bin_visible[bin];
        for (const auto& d : dets) {
          if (d.id == f.markers[i].id) {
            ++found;
            ++bin_found[bin];
            break;
          }
        }
      }
    }
    first_pass = false;
  }
  state.counters["median_ms"] = Percentile(ms, 0.5);
  state.counters["p95_ms"] = Percentile(ms, 0.95);
  if (score) {
    state.counters["det_rate"] = visible ? static_cast<double>(found) / visible : 0.0;
    state.counters["wrong_ids"] = wrong;
    const char* names[4] = {"rate_lt20px", "rate_20_40px", "rate_40_80px", "rate_ge80px"};
    for (int b = 0; b < 4; ++b) {
      state.counters[names[b]] =
          bin_visible[b] ? static_cast<double>(bin_found[b]) / bin_visible[b] : -1.0;
    }
    double sq = 0.0;
    for (double e : corner_err) sq += e * e;
    state.counters["corner_rms_px"] = corner_err.empty() ? 0.0 : std::sqrt(sq / corner_err.size());
    state.counters["corner_p95_px"] = Percentile(corner_err, 0.95);
    sq = 0.0;
    for (double e : corner_err_sharp) sq += e * e;
    state.counters["sharp_rms_px"] =
        corner_err_sharp.empty() ? 0.0 : std::sqrt(sq / corner_err_sharp.size());
    state.counters["sharp_p95_px"] = Percentile(corner_err_sharp, 0.95);
  }
}

void BM_Stag(benchmark::State& state) {
  auto d = Make("stag-hd11");
  RunFrames(state, d.get(), Frames("stag-hd11"), true, false);
}
// Arg: edge blur sigma in tenths of a pixel.
void BM_StagNoSoftDecoding(benchmark::State& state) {
  MarkerDetectorOptions options;
  options.stag_soft_decoding = false;
  std::unique_ptr<MarkerDetector> d;
  if (!CreateMarkerDetector(options, &d).ok()) std::abort();
  RunFrames(state, d.get(), Frames("stag-hd11"), true, false);
}
void BM_StagWithCamera(benchmark::State& state) {
  auto d = Make("stag-hd11", false, true, state.range(0) / 10.0);
  RunFrames(state, d.get(), Frames("stag-hd11"), true, false);
}
void BM_StagEllipse(benchmark::State& state) {
  auto d = Make("stag-hd11", true);
  RunFrames(state, d.get(), Frames("stag-hd11"), true, false);
}
void BM_StagRoi(benchmark::State& state) {
  auto d = Make("stag-hd11");
  RunFrames(state, d.get(), Frames("stag-hd11"), true, true);
}
void BM_AprilTag36h11(benchmark::State& state) {
  auto d = Make("apriltag-36h11");
  RunFrames(state, d.get(), Frames("apriltag-36h11"), true, false);
}
void BM_AprilTag36h11Roi(benchmark::State& state) {
  auto d = Make("apriltag-36h11");
  RunFrames(state, d.get(), Frames("apriltag-36h11"), true, true);
}
void BM_AprilTagStandard41h12(benchmark::State& state) {
  auto d = Make("apriltag-standard41h12");
  RunFrames(state, d.get(), Frames("apriltag-standard41h12"), true, false);
}
void BM_Aruco4x4(benchmark::State& state) {
  auto d = Make("aruco-4x4_1000");
  RunFrames(state, d.get(), Frames("aruco-4x4_1000"), true, false);
}
// Reference detectors on the very same STag frames.
void BM_AprilTagOnStagFrames(benchmark::State& state) {
  auto d = Make("apriltag-36h11");
  RunFrames(state, d.get(), Frames("stag-hd11"), false, false);
}
void BM_ArucoOnStagFrames(benchmark::State& state) {
  auto d = Make("aruco-4x4_1000");
  RunFrames(state, d.get(), Frames("stag-hd11"), false, false);
}

// Pose error of one tag over 40 re-renderings with sub-pixel shifts and fresh
// noise (blur 0.5 px, noise 2 grey levels): RMS of the IPPE position (mm) and
// rotation (deg) error against the truth, with and without the ellipse
// refinement. Args: distance in cm, ellipse on/off.
void BM_StagPoseJitter(benchmark::State& state) {
  // A distortion-free pinhole: there the disc's image is an exact ellipse and
  // the homography model exact, the fair case for the ellipse refinement.
  const Camera camera = testing::PinholeCamera1280();
  const double distance = state.range(0) / 100.0;
  const bool ellipse = state.range(1) != 0;
  auto detector = Make("stag-hd11", ellipse);
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> shift(-0.002, 0.002);
  std::vector<double> pos_err, rot_err;
  for (auto _ : state) {
    for (int k = 0; k < 40; ++k) {
      testing::PlacedMarker m{
          "stag-hd11", 575, 0.02,
          testing::MarkerPoseAt(distance, 0.1 + shift(rng), shift(rng), 0.3, 0.4, 0.2)};
      cv::Mat image = testing::RenderMarkers(camera, {m}, 90, 3);
      testing::Degrade(&image, 0.5, 2.0, 0, &rng);
      const auto dets = detector->Detect(image);
      if (dets.size() != 1) continue;
      MarkerPoseSolutions poses;
      if (!EstimateMarkerPose(camera, dets[0], 0.02, &poses).ok()) continue;
      const Rigid3d& T = poses.solutions[0].T_camera_marker;
      pos_err.push_back(1000.0 * (T.translation() - m.T_camera_marker.translation()).norm());
      rot_err.push_back(RotationAngleBetween(T.linear(), m.T_camera_marker.linear()) * 180 /
                        std::numbers::pi);
    }
  }
  auto rms = [](const std::vector<double>& v) {
    double s = 0.0;
    for (double x : v) s += x * x;
    return v.empty() ? 0.0 : std::sqrt(s / v.size());
  };
  state.counters["pos_err_rms_mm"] = rms(pos_err);
  state.counters["rot_err_rms_deg"] = rms(rot_err);
  state.counters["n"] = static_cast<double>(pos_err.size());
}

BENCHMARK(BM_Stag)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_StagNoSoftDecoding)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_StagWithCamera)->Arg(0)->Arg(3)->Arg(7)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_StagEllipse)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_StagRoi)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_AprilTag36h11)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_AprilTag36h11Roi)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_AprilTagStandard41h12)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_Aruco4x4)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_AprilTagOnStagFrames)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_ArucoOnStagFrames)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_StagPoseJitter)
    ->Args({15, 0})
    ->Args({15, 1})
    ->Args({35, 0})
    ->Args({35, 1})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);

}  // namespace
}  // namespace kerf

BENCHMARK_MAIN();
