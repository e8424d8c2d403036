// Where does a map's scale come from? Detected corners against the exact
// ones of a rendered sequence with ground truth (a `kerf synth` folder or
// ../shared/data/independent/*), per condition, and the scale of maps built
// from them:
//   - per detected, fully visible tag: the corner error, its outward
//     component (along the ray from the true quad's centre to the corner)
//     and the tag's relative size error (least-squares scale of the
//     detected quad about its centroid against the true one), binned by
//     the tag's side in pixels, its image speed and its distance from the
//     principal point;
//   - maps (markers only, MapBuilder) from the detections and from the
//     true corners: similarity scale against the truth, corner RMS after a
//     rigid and after a similarity fit.
//
//   bench_corner_bias DIR [--family F] [--every K] [--max-frames N]
//       [--no-lens] (detector without the camera model, as `kerf map` ran)
//       [--no-bias-correction] (isolated_edge_refine.h off: the old corners)
//       [--apriltag-own-corners] (libapriltag's corners, no edge-line refit)
//       [--no-occlusion-check] (keep markers with a hidden corner)
//       [--pre-blur SIGMA] (Gaussian blur on every frame before detection)
//       [--gt-scale EPS] (also map the true corners scaled by 1 + EPS about
//       each quad's centre: how the map's scale answers a quad-size bias)
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "bench/support/bench_clock.h"
#include "server/core/geometry.h"
#include "server/markers/marker_detector.h"
#include "server/slam/map_builder.h"
#include "tools/synth/gt_folder.h"

namespace kerf {
namespace {

struct Bin {
  int n = 0;
  double outward = 0.0;  // px, sum
  double scale = 0.0;    // relative, sum
  double sq = 0.0;       // px^2, sum of corner error squared
  void Add(double o, double s, double e2) {
    ++n;
    outward += o;
    scale += s;
    sq += e2;
  }
};

void PrintBins(const char* title, const std::vector<double>& edges,
               const std::map<int, Bin>& bins) {
  std::printf("\n| %s | tags | mean outward px | mean size error ppm | corner RMS px |\n", title);
  std::printf("|---|---|---|---|---|\n");
  for (const auto& [k, b] : bins) {
    const std::string lo = k == 0 ? "0" : std::to_string(static_cast<int>(edges[k - 1]));
    const std::string hi =
        k < static_cast<int>(edges.size()) ? std::to_string(static_cast<int>(edges[k])) : "+";
    std::printf("| %s-%s | %d | %+.4f | %+.0f | %.3f |\n", lo.c_str(), hi.c_str(), b.n,
                b.outward / (4 * b.n), 1e6 * b.scale / b.n, std::sqrt(b.sq / (4 * b.n)));
  }
}

int BinOf(const std::vector<double>& edges, double v) {
  int k = 0;
  while (k < static_cast<int>(edges.size()) && v >= edges[k]) ++k;
  return k;
}

struct MapResult {
  bool ok = false;
  std::string message;
  int markers = 0;
  double scale = 1.0;
  double rigid_rms_mm = 0.0;
  double sim_rms_mm = 0.0;
};

MapResult MapAndCompare(
    const synth::GtFolder& seq, const std::string& family,
    const std::vector<std::pair<double, std::vector<MarkerObservation>>>& frames) {
  MapBuilderOptions options;
  options.family = family;
  options.tag_size = seq.tag_size;
  options.keep_warped_map = true;
  MapBuilder builder(seq.camera, options);
  int64_t index = 0;
  for (const auto& [t, obs] : frames) builder.AddFrame(index++, t, obs);
  BeamMap map;
  MappingReport report;
  MapResult r;
  const Status s = builder.Finish(&map, &report);
  if (!s.ok()) {
    r.message = s.message();
    return r;
  }
  std::vector<Eigen::Vector3d> src, dst;
  for (const MapMarker& m : map.markers) {
    const MapMarker* truth = seq.Marker(m.id);
    if (!truth) continue;
    ++r.markers;
    for (int k = 0; k < 4; ++k) {
      src.push_back(m.corners[k]);
      dst.push_back(truth->corners[k]);
    }
  }
  Sim3d rigid, sim;
  if (!UmeyamaFit(src, dst, false, &rigid) || !UmeyamaFit(src, dst, true, &sim)) {
    r.message = "degenerate fit";
    return r;
  }
  double s_rigid = 0.0, s_sim = 0.0;
  for (size_t i = 0; i < src.size(); ++i) {
    s_rigid += (rigid * src[i] - dst[i]).squaredNorm();
    s_sim += (sim * src[i] - dst[i]).squaredNorm();
  }
  r.ok = true;
  r.scale = 1.0 / sim.scale;  // the map's size relative to the truth
  r.rigid_rms_mm = 1e3 * std::sqrt(s_rigid / src.size());
  r.sim_rms_mm = 1e3 * std::sqrt(s_sim / src.size());
  return r;
}

void PrintMap(const char* what, const MapResult& r) {
  if (!r.ok) {
    std::printf("| %s | failed: %s | | | |\n", what, r.message.c_str());
    return;
  }
  std::printf("| %s | %d | %+.0f | %.3f | %.3f |\n", what, r.markers, 1e6 * (r.scale - 1.0),
              r.rigid_rms_mm, r.sim_rms_mm);
}

bool FullyInImage(const synth::GtTag& t, const Camera& camera) {
  for (const Eigen::Vector2d& c : t.corners) {
    if (c.x() < 2 || c.y() < 2 || c.x() > camera.width - 3 || c.y() > camera.height - 3) {
      return false;
    }
  }
  return true;
}

int Main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr,
                 "usage: bench_corner_bias DIR [--family F] [--every K] [--max-frames N] "
                 "[--no-lens] [--no-bias-correction] [--apriltag-own-corners] "
                 "[--no-occlusion-check] [--pre-blur SIGMA] [--gt-scale EPS] [--no-map]\n");
    return 2;
  }
  const std::string dir = argv[1];
  std::string family;
  int every = 1;
  int max_frames = 0;
  bool lens = true;
  bool do_map = true;
  bool bias_correction = true;
  bool apriltag_lines = true;
  bool occlusion_check = true;
  double gt_scale = 0.0;
  double pre_blur = 0.0;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "%s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--family") {
      family = next();
    } else if (a == "--every") {
      every = std::max(1, std::atoi(next().c_str()));
    } else if (a == "--max-frames") {
      max_frames = std::atoi(next().c_str());
    } else if (a == "--no-lens") {
      lens = false;
    } else if (a == "--apriltag-own-corners") {
      apriltag_lines = false;
    } else if (a == "--no-occlusion-check") {
      occlusion_check = false;
    } else if (a == "--no-bias-correction") {
      bias_correction = false;
    } else if (a == "--no-map") {
      do_map = false;
    } else if (a == "--pre-blur") {
      pre_blur = std::atof(next().c_str());
    } else if (a == "--gt-scale") {
      gt_scale = std::atof(next().c_str());
    } else {
      std::fprintf(stderr, "unknown option %s\n", a.c_str());
      return 2;
    }
  }
  synth::GtFolder seq;
  Status s = synth::ReadGtFolder(dir, &seq);
  if (!s.ok()) {
    std::fprintf(stderr, "%s\n", s.message().c_str());
    return 1;
  }
  if (family.empty()) family = seq.family;
  MarkerDetectorOptions det_options;
  det_options.family = family;
  if (lens) det_options.camera = seq.camera;
  det_options.isolated_edge_refinement = bias_correction;
  det_options.apriltag_line_refinement = apriltag_lines;
  det_options.drop_occluded_corners = occlusion_check;
  std::unique_ptr<MarkerDetector> detector;
  s = CreateMarkerDetector(det_options, &detector);
  if (!s.ok()) {
    std::fprintf(stderr, "%s\n", s.message().c_str());
    return 1;
  }
  const std::vector<double> size_edges = {20, 30, 40, 60, 90};
  const std::vector<double> speed_edges = {2, 5, 10, 20, 40};
  const std::vector<double> radius_edges = {150, 300, 450, 600};
  std::map<int, Bin> by_size, by_speed, by_radius;
  Bin all;
  int wrong = 0, found = 0, expected = 0, gross_count = 0;
  std::vector<std::pair<double, std::vector<MarkerObservation>>> det_frames, gt_frames,
      gt_scaled_frames;
  // Per tag id: the previous frame's true corners (for the image speed).
  std::map<int, std::pair<int64_t, Eigen::Vector2d>> previous_centre;
  int used = 0;
  int64_t previous_frame = -1;
  const double cpu0 = bench::ThreadCpuSeconds();
  for (size_t fi = 0; fi < seq.frames.size(); fi += every) {
    if (max_frames > 0 && used >= max_frames) break;
    ++used;
    const synth::GtFrame& f = seq.frames[fi];
    const double t = f.timestamp >= 0 ? f.timestamp : static_cast<double>(fi);
    cv::Mat image = cv::imread(seq.FramePath(f.frame), cv::IMREAD_GRAYSCALE);
    if (pre_blur > 0 && !image.empty()) cv::GaussianBlur(image, image, cv::Size(), pre_blur);
    if (image.empty()) {
      std::fprintf(stderr, "%s: cannot read\n", seq.FramePath(f.frame).c_str());
      return 1;
    }
    const std::vector<MarkerDetection> dets = detector->Detect(image);
    std::vector<MarkerObservation> det_obs, gt_obs, gt_scaled;
    for (const MarkerDetection& d : dets) det_obs.push_back({d.id, d.corners});
    std::map<int, const synth::GtTag*> truth;
    for (const synth::GtTag& g : f.tags) {
      if (g.visible < 0.999 || !FullyInImage(g, seq.camera)) continue;
      truth[g.id] = &g;
      gt_obs.push_back({g.id, g.corners});
      Eigen::Vector2d c = 0.25 * (g.corners[0] + g.corners[1] + g.corners[2] + g.corners[3]);
      MarkerObservation scaled{g.id, g.corners};
      for (auto& p : scaled.corners) p = c + (1.0 + gt_scale) * (p - c);
      gt_scaled.push_back(scaled);
      ++expected;
    }
    for (const MarkerDetection& d : dets) {
      auto it = truth.find(d.id);
      if (it == truth.end()) {
        bool known = false;
        for (const synth::GtTag& g : f.tags) known |= g.id == d.id;
        wrong += !known;
        if (!known && getenv("KERF_PRINT_WRONG")) {
          std::fprintf(stderr, "frame %lld: id %d at (%.0f, %.0f) not in the ground truth\n",
                       static_cast<long long>(f.frame), d.id, d.corners[0].x(), d.corners[0].y());
        }
        continue;
      }
      const synth::GtTag& g = *it->second;
      const Eigen::Vector2d gc = 0.25 * (g.corners[0] + g.corners[1] + g.corners[2] + g.corners[3]);
      const Eigen::Vector2d dc = 0.25 * (d.corners[0] + d.corners[1] + d.corners[2] + d.corners[3]);
      double outward = 0.0, num = 0.0, den = 0.0, e2 = 0.0;
      bool gross = false;
      for (int k = 0; k < 4; ++k) {
        const Eigen::Vector2d e = d.corners[k] - g.corners[k];
        gross |= e.norm() > 3.0;
        outward += e.dot((g.corners[k] - gc).normalized());
        num += (d.corners[k] - dc).dot(g.corners[k] - gc);
        den += (g.corners[k] - gc).squaredNorm();
        e2 += e.squaredNorm();
      }
      ++found;
      if (gross) {  // another failure (occlusion, wrong corner); not a bias
        ++gross_count;
        continue;
      }
      const double scale = num / den - 1.0;
      const double side = std::sqrt(
          std::abs(0.5 * ((g.corners[2] - g.corners[0]).x() * (g.corners[3] - g.corners[1]).y() -
                          (g.corners[2] - g.corners[0]).y() * (g.corners[3] - g.corners[1]).x())));
      double speed = -1.0;
      auto prev = previous_centre.find(g.id);
      if (prev != previous_centre.end() && prev->second.first == previous_frame) {
        speed = (gc - prev->second.second).norm();
      }
      const double radius = (gc - Eigen::Vector2d(seq.camera.cx(), seq.camera.cy())).norm();
      all.Add(outward, scale, e2);
      by_size[BinOf(size_edges, side)].Add(outward, scale, e2);
      if (speed >= 0) by_speed[BinOf(speed_edges, speed)].Add(outward, scale, e2);
      by_radius[BinOf(radius_edges, radius)].Add(outward, scale, e2);
    }
    for (const auto& [id, g] : truth) {
      previous_centre[id] = {
          f.frame, 0.25 * (g->corners[0] + g->corners[1] + g->corners[2] + g->corners[3])};
    }
    previous_frame = f.frame;
    det_frames.push_back({t, det_obs});
    gt_frames.push_back({t, gt_obs});
    gt_scaled_frames.push_back({t, gt_scaled});
  }
  const double cpu = bench::ThreadCpuSeconds() - cpu0;
  std::printf("# %s: %d frames (every %d), family %s, detector %s the camera model\n", dir.c_str(),
              used, every, family.c_str(), lens ? "with" : "without");
  std::printf("load %s, detection CPU %.1f ms/frame\n", bench::LoadAverage().c_str(),
              1e3 * cpu / std::max(1, used));
  std::printf("\nfully visible tags found %d of %d (%.3f), wrong ids %d, a corner > 3 px off %d\n",
              found, expected, expected ? double(found) / expected : 0.0, wrong, gross_count);
  std::printf("all: mean outward %+.4f px, mean size error %+.0f ppm, corner RMS %.3f px\n",
              all.outward / (4 * std::max(1, all.n)), 1e6 * all.scale / std::max(1, all.n),
              std::sqrt(all.sq / (4 * std::max(1, all.n))));
  PrintBins("side px", size_edges, by_size);
  PrintBins("speed px/frame", speed_edges, by_speed);
  PrintBins("radius px", radius_edges, by_radius);
  if (!do_map) return 0;
  std::printf(
      "\n| map (markers only) | markers | map size error ppm | rigid RMS mm | similarity RMS mm "
      "|\n");
  std::printf("|---|---|---|---|---|\n");
  PrintMap("detections", MapAndCompare(seq, family, det_frames));
  PrintMap("true corners", MapAndCompare(seq, family, gt_frames));
  if (gt_scale != 0.0) {
    const std::string what = "true corners, quads x (1 + " + std::to_string(gt_scale) + ")";
    PrintMap(what.c_str(), MapAndCompare(seq, family, gt_scaled_frames));
  }
  return 0;
}

}  // namespace
}  // namespace kerf

int main(int argc, char** argv) { return kerf::Main(argc, argv); }
