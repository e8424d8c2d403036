// The marker evaluation the markers issue asks for, on rendered sequences of
// the synthetic workshop (tools/synth): pinhole and fisheye, mapping and
// fabrication, clean and with noise / motion blur / sawdust / tool-head
// occlusion, for STag (Kerf's detector), libapriltag and OpenCV ArUco.
//
// Per scene and detector: detection rate of the ground-truth visible tags
// binned by the tag's width in pixels, wrong ids (must be 0), corner
// error RMS / p95 against the renderer's exact corners, and thread CPU time
// per 1280x720 frame (median / p95), full frame and ROI mode (regions around
// the true corners shifted by 3 px, one region per tag merged only when
// compact, as server/tracking/tracker.cc does). The reference detectors
// (libapriltag 36h11, OpenCV ArUco 4x4_1000) are also timed on the very same
// STag frames.
//
// One command: bench_marker_eval [--every K] [--max-frames N]
//   [--scenes NAME,NAME] [--markdown OUT.md]
// prints the tables (markdown) to stdout and, with --markdown, to a file.
#include <sys/resource.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "bench/support/bench_clock.h"
#include "server/core/sample_stats.h"
#include "server/markers/marker_detector.h"
#include "tools/synth/scene.h"
#include "tools/synth/scene_renderer.h"
#include "tools/synth/sequence.h"

namespace kerf {
namespace {

using synth::Scene;

double ThreadCpuMs() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}

double Rms(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x * x;
  return v.empty() ? 0.0 : std::sqrt(s / static_cast<double>(v.size()));
}

// ---- scenes ---------------------------------------------------------------

struct EvalScene {
  std::string name;  // row label
  std::string what;  // one-line description for the table
  Scene scene;
  bool reference_timing = false;  // also time libapriltag / ArUco on these frames
};

Scene Builtin(const std::string& name) {
  Scene s;
  const Status st = synth::BuiltinScene(name, &s);
  if (!st.ok()) {
    std::fprintf(stderr, "%s\n", st.message().c_str());
    std::exit(2);
  }
  return s;
}

// Noise, motion blur, sawdust and the tool head in front of the lens.
Scene Degraded(Scene s) {
  s.effects.noise_sigma = 4.0;
  s.effects.exposure_s = 0.012;
  s.effects.chips = 30;
  s.effects.tool_head = "drill";
  s.effects.exposure_variation = 0.15;
  s.trajectory.shake = 2.0;
  s.name += "+degraded";
  return s;
}

// A tool approaching a face without blur or chips: the sharp fabrication case.
Scene CleanFabrication(Scene s) {
  s.effects.exposure_s = 0.0;
  s.effects.chips = 0;
  s.effects.tool_head = "none";
  s.effects.exposure_variation = 0.0;
  s.trajectory.vibration = "none";
  s.name += "+clean";
  return s;
}

Scene WithFamily(Scene s, const std::string& family) {
  s.tags.family = family;
  s.tags.pitch = 0.0;  // the family's own tile pitch
  s.name += "[" + family + "]";
  return s;
}

std::vector<EvalScene> AllScenes() {
  std::vector<EvalScene> v;
  auto add = [&](const std::string& name, const std::string& what, Scene s, bool ref = false) {
    v.push_back({name, what, std::move(s), ref});
  };
  // STag HD11 (the TSLAM stripes).
  add("stag-map-pinhole", "mapping sweep, pinhole, noise 1.5", Builtin("workshop-mapping"), true);
  add("stag-map-fisheye", "mapping sweep, fisheye, noise 1.5", Builtin("workshop-mapping-fisheye"),
      true);
  add("stag-map-fisheye-degr", "mapping, fisheye, noise 4, blur 12 ms, 30 chips, tool head",
      Degraded(Builtin("workshop-mapping-fisheye")), true);
  add(
      "stag-fab-pinhole-clean", "fabrication approach 30->8 cm, pinhole, no blur",
      [] {
        Scene s = CleanFabrication(Builtin("drill"));
        s.camera = synth::DefaultPinholeCamera();
        return s;
      }(),
      true);
  add("stag-drill", "builtin drill: fisheye, vibration, blur 4 ms, 12 chips, head",
      Builtin("drill"), true);
  add("stag-saw", "builtin saw: fisheye, circular saw, 25 chips, cut from frame 120",
      Builtin("saw"), true);
  // AprilTag.
  add("april36-map-pinhole", "apriltag-mapping: pinhole", Builtin("apriltag-mapping"));
  add("april36-map-fisheye", "mapping, fisheye",
      WithFamily(Builtin("workshop-mapping-fisheye"), "apriltag-36h11"));
  add("april36-drill", "drill scene (fisheye, blur, chips)",
      WithFamily(Builtin("drill"), "apriltag-36h11"));
  add("april41-map-fisheye", "mapping, fisheye",
      WithFamily(Builtin("workshop-mapping-fisheye"), "apriltag-standard41h12"));
  // ArUco.
  add("aruco4-map-pinhole", "mapping, pinhole",
      WithFamily(Builtin("workshop-mapping"), "aruco-4x4_1000"));
  add("aruco4-map-fisheye", "mapping, fisheye",
      WithFamily(Builtin("workshop-mapping-fisheye"), "aruco-4x4_1000"));
  add("aruco4-drill", "drill scene (fisheye, blur, chips)",
      WithFamily(Builtin("drill"), "aruco-4x4_1000"));
  return v;
}

// ---- detectors ------------------------------------------------------------

struct EvalDetector {
  std::string label;
  std::unique_ptr<MarkerDetector> detector;
  bool roi = false;
  bool score = true;  // false: timing only (another family's frames)
};

std::unique_ptr<MarkerDetector> MakeDetector(MarkerDetectorOptions options) {
  std::unique_ptr<MarkerDetector> d;
  const Status st = CreateMarkerDetector(options, &d);
  if (!st.ok()) {
    std::fprintf(stderr, "%s: %s\n", options.family.c_str(), st.message().c_str());
    std::exit(2);
  }
  return d;
}

std::vector<EvalDetector> DetectorsFor(const EvalScene& es) {
  std::vector<EvalDetector> v;
  const std::string& family = es.scene.tags.family;
  MarkerDetectorOptions base;
  base.family = family;
  auto add = [&](const std::string& label, const MarkerDetectorOptions& o, bool roi,
                 bool score = true) {
    v.push_back({label, MakeDetector(o), roi, score});
  };
  if (family.rfind("stag-", 0) == 0) {
    add("Kerf STag", base, false);
    add("Kerf STag, ROI", base, true);
    MarkerDetectorOptions strict = base;
    strict.stag_max_hamming = 5;  // the code's guarantee (the default is one bit less)
    add("Kerf STag, up to 5 bit errors", strict, false);
    MarkerDetectorOptions cam = base;
    cam.camera = es.scene.camera;
    add("Kerf STag + camera model", cam, false);
  } else if (family.rfind("aruco-", 0) == 0) {
    for (const char* method : {"lines", "subpix", "none", "contour", "apriltag"}) {
      MarkerDetectorOptions o = base;
      o.aruco_corner_refinement = method;
      add(std::string("OpenCV ArUco, ") + method, o, false);
    }
    add("OpenCV ArUco, lines, ROI", base, true);
  } else {
    add("libapriltag", base, false);
    add("libapriltag, ROI", base, true);
  }
  if (es.reference_timing) {
    MarkerDetectorOptions a;
    a.family = "apriltag-36h11";
    add("libapriltag 36h11 (timing only)", a, false, false);
    MarkerDetectorOptions b;
    b.family = "aruco-4x4_1000";
    add("OpenCV ArUco 4x4_1000 (timing only)", b, false, false);
  }
  return v;
}

// ---- scoring --------------------------------------------------------------

// Bins of the tag's size in pixels: its smallest width, the quad's area over
// its longest side (a tag seen at a grazing angle is a thin sliver whatever
// its side lengths; the width across it is what limits reading the dots).
constexpr int kBins = 6;
const double kBinEdges[kBins - 1] = {12, 16, 24, 40, 80};
const char* const kBinNames[kBins] = {"<12", "12-16", "16-24", "24-40", "40-80", ">=80"};

double TagWidthPx(const std::array<Eigen::Vector2d, 4>& c) {
  double area = 0.0, longest = 0.0;
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector2d& p = c[i];
    const Eigen::Vector2d& n = c[(i + 1) % 4];
    area += 0.5 * (p.x() * n.y() - n.x() * p.y());
    longest = std::max(longest, (n - p).norm());
  }
  return longest > 0.0 ? std::abs(area) / longest : 0.0;
}

int BinOf(double side) {
  int b = 0;
  while (b < kBins - 1 && side >= kBinEdges[b]) ++b;
  return b;
}

struct Stats {
  std::vector<double> ms;
  int visible = 0, found = 0;
  int bin_visible[kBins] = {}, bin_found[kBins] = {};
  int partial = 0, partial_found = 0;  // 50-99 % visible (chips, tool head, cuts)
  int detections = 0, wrong = 0;
  std::vector<double> corner_err;
  std::vector<double> bin_corner_err[kBins];
  Eigen::Vector2d err_sum = Eigen::Vector2d::Zero();  // mean error vector: a convention bias?
};

// A detection is right if a true tag of that id lies where it was found.
void Score(const synth::FrameGroundTruth& gt, const std::vector<MarkerDetection>& dets, Stats* s) {
  std::vector<bool> found(gt.tags.size(), false);
  for (const MarkerDetection& d : dets) {
    ++s->detections;
    const Eigen::Vector2d c = 0.25 * (d.corners[0] + d.corners[1] + d.corners[2] + d.corners[3]);
    bool right = false;
    for (size_t i = 0; i < gt.tags.size(); ++i) {
      const synth::TagGroundTruth& t = gt.tags[i];
      if (t.id != d.id) continue;
      const Eigen::Vector2d tc = 0.25 * (t.corners[0] + t.corners[1] + t.corners[2] + t.corners[3]);
      const double tol = std::max(4.0, 0.5 * (t.corners[1] - t.corners[0]).norm());
      if ((tc - c).norm() > tol) continue;
      right = true;
      found[i] = true;
      if (t.corners_in_image && t.visible_fraction >= 0.999) {
        const int b = BinOf(TagWidthPx(t.corners));
        for (int k = 0; k < 4; ++k) {
          const double e = (d.corners[k] - t.corners[k]).norm();
          s->corner_err.push_back(e);
          s->bin_corner_err[b].push_back(e);
          s->err_sum += d.corners[k] - t.corners[k];
        }
      }
    }
    if (!right) ++s->wrong;
  }
  for (size_t i = 0; i < gt.tags.size(); ++i) {
    const synth::TagGroundTruth& t = gt.tags[i];
    if (!t.corners_in_image) continue;
    if (t.visible_fraction >= 0.999) {
      const int b = BinOf(TagWidthPx(t.corners));
      ++s->visible;
      ++s->bin_visible[b];
      if (found[i]) {
        ++s->found;
        ++s->bin_found[b];
      }
    } else if (t.visible_fraction >= 0.5) {
      ++s->partial;
      if (found[i]) ++s->partial_found;
    }
  }
}

std::string Rate(int found, int n) {
  if (n == 0) return "–";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f (%d)", static_cast<double>(found) / n, n);
  return buf;
}

std::string Fmt(const char* f, double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, f, x);
  return buf;
}

using bench::LoadAverage;

struct Row {
  std::string scene, detector;
  Stats stats;
  bool score = true;
};

int Main(int argc, char** argv) {
  int every = 10, max_frames = 30;
  std::string only, markdown;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "%s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--every") {
      every = std::atoi(next().c_str());
    } else if (a == "--max-frames") {
      max_frames = std::atoi(next().c_str());
    } else if (a == "--scenes") {
      only = "," + next() + ",";
    } else if (a == "--markdown") {
      markdown = next();
    } else {
      std::fprintf(stderr,
                   "usage: bench_marker_eval [--every K (10)] [--max-frames N (30)] "
                   "[--scenes NAME,...] [--markdown OUT.md]\n");
      return 2;
    }
  }
  if (every < 1 || max_frames < 1) {
    std::fprintf(stderr, "--every and --max-frames must be >= 1\n");
    return 2;
  }
  const std::string load_start = LoadAverage();
  std::vector<Row> rows;
  std::vector<std::pair<std::string, std::string>> scene_notes;
  double render_cpu_s = 0.0;
  for (EvalScene& es : AllScenes()) {
    if (!only.empty() && only.find("," + es.name + ",") == std::string::npos) continue;
    std::vector<EvalDetector> detectors = DetectorsFor(es);
    std::vector<Stats> stats(detectors.size());
    synth::SequenceOptions seq;
    seq.every = every;
    seq.max_frames = max_frames;
    int frames = 0;
    const double r0 = ThreadCpuMs();
    double detect_ms = 0.0;
    const Status st = synth::RenderSequence(es.scene, seq, [&](const synth::RenderedFrame& f) {
      ++frames;
      const double d0 = ThreadCpuMs();
      std::vector<std::array<Eigen::Vector2d, 4>> predicted;
      for (const synth::TagGroundTruth& t : f.gt.tags) {
        if (t.visible_fraction <= 0.0) continue;
        auto q = t.corners;
        for (auto& c : q) c += Eigen::Vector2d(3.0, -2.0);
        predicted.push_back(q);
      }
      const std::vector<cv::Rect> regions = CompactRegions(predicted, f.image.size(), 0.3);
      for (size_t k = 0; k < detectors.size(); ++k) {
        EvalDetector& d = detectors[k];
        std::vector<MarkerDetection> dets;
        const double t0 = ThreadCpuMs();
        if (d.roi) {
          for (const cv::Rect& r : regions) {
            for (MarkerDetection& m : d.detector->DetectInRegions(f.image, {r})) {
              const bool seen = std::any_of(dets.begin(), dets.end(), [&](const auto& e) {
                return e.id == m.id && (e.corners[0] - m.corners[0]).norm() < 2.0;
              });
              if (!seen) dets.push_back(std::move(m));
            }
          }
        } else {
          dets = d.detector->Detect(f.image);
        }
        stats[k].ms.push_back(ThreadCpuMs() - t0);
        if (d.score) Score(f.gt, dets, &stats[k]);
      }
      detect_ms += ThreadCpuMs() - d0;
      return Status::Ok();
    });
    if (!st.ok()) {
      std::fprintf(stderr, "%s: %s\n", es.name.c_str(), st.message().c_str());
      return 1;
    }
    render_cpu_s += (ThreadCpuMs() - r0 - detect_ms) / 1e3;
    scene_notes.push_back({es.name, es.what + " (" + es.scene.tags.family + ", " +
                                        std::to_string(frames) + " frames)"});
    for (size_t k = 0; k < detectors.size(); ++k) {
      rows.push_back({es.name, detectors[k].label, std::move(stats[k]), detectors[k].score});
    }
    std::fprintf(stderr, "%s: %d frames done\n", es.name.c_str(), frames);
  }

  std::ostringstream md;
  md << "Run: `bench_marker_eval --every " << every << " --max-frames " << max_frames
     << "`; load average " << load_start << " at the start, " << LoadAverage()
     << " at the end; thread CPU time; rendering took " << Fmt("%.0f", render_cpu_s)
     << " s CPU.\n\n";
  md << "Scenes:\n\n";
  for (const auto& [name, what] : scene_notes) md << "- `" << name << "`: " << what << "\n";
  md << "\n| scene | detector | rate | wrong ids | corner RMS px | corner p95 px | mean error px | "
        "median ms | p95 ms | partly hidden |\n|---|---|---|---|---|---|---|---|---|---|\n";
  for (const Row& r : rows) {
    const Stats& s = r.stats;
    md << "| " << r.scene << " | " << r.detector << " | ";
    if (r.score) {
      md << Rate(s.found, s.visible) << " | " << s.wrong << " / " << s.detections << " | "
         << Fmt("%.3f", Rms(s.corner_err)) << " | " << Fmt("%.3f", Percentile(s.corner_err, 0.95))
         << " | ";
      const Eigen::Vector2d mean =
          s.err_sum / std::max<double>(1.0, static_cast<double>(s.corner_err.size()));
      md << "(" << Fmt("%+.3f", mean.x()) << ", " << Fmt("%+.3f", mean.y()) << ") | ";
    } else {
      md << "– | – | – | – | – | ";
    }
    md << Fmt("%.2f", Percentile(s.ms, 0.5)) << " | " << Fmt("%.2f", Percentile(s.ms, 0.95))
       << " | " << (r.score ? Rate(s.partial_found, s.partial) : std::string("–")) << " |\n";
  }
  md << "\nDetection rate of the fully visible tags by width in pixels (area / longest side) (rate "
        "(count)):\n\n"
     << "| scene | detector |";
  for (const char* b : kBinNames) md << " " << b << " |";
  md << "\n|---|---|";
  for (int b = 0; b < kBins; ++b) md << "---|";
  md << "\n";
  for (const Row& r : rows) {
    if (!r.score) continue;
    md << "| " << r.scene << " | " << r.detector << " |";
    for (int b = 0; b < kBins; ++b)
      md << " " << Rate(r.stats.bin_found[b], r.stats.bin_visible[b]) << " |";
    md << "\n";
  }
  md << "\nCorner error RMS px (p95) of the fully visible tags by width in pixels:\n\n"
     << "| scene | detector |";
  for (const char* b : kBinNames) md << " " << b << " |";
  md << "\n|---|---|";
  for (int b = 0; b < kBins; ++b) md << "---|";
  md << "\n";
  for (const Row& r : rows) {
    if (!r.score) continue;
    md << "| " << r.scene << " | " << r.detector << " |";
    for (int b = 0; b < kBins; ++b) {
      const std::vector<double>& e = r.stats.bin_corner_err[b];
      if (e.empty()) {
        md << " – |";
      } else {
        md << " " << Fmt("%.3f", Rms(e)) << " (" << Fmt("%.2f", Percentile(e, 0.95)) << ") |";
      }
    }
    md << "\n";
  }
  std::fputs(md.str().c_str(), stdout);
  if (!markdown.empty()) {
    std::ofstream out(markdown);
    out << md.str();
    if (!out) {
      std::fprintf(stderr, "%s: cannot write\n", markdown.c_str());
      return 1;
    }
  }
  return 0;
}

}  // namespace
}  // namespace kerf

int main(int argc, char** argv) { return kerf::Main(argc, argv); }
