// The corner bias of a detector against blur and tag size, on exact renders
// (tests/markers/marker_render.h, area-sampled): a frontal stripe of 7
// touching 20 mm tags through a pinhole, Gaussian-blurred by sigma, the
// middle 5 measured: mean outward shift of the corners (px; positive = the
// detected quad is larger than the true one) and the relative size error
// (ppm), which is what a map's scale inherits. Rows: side in px; columns:
// blur sigma.
//
//   bench_edge_bias [--family F] [--tilt RAD] [--noise SIGMA] [--background GREY]
//                   [--isolated 0|1] (STag's isolated-edge refit, default on)
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "server/markers/marker_detector.h"
#include "server/markers/marker_texture.h"
#include "tests/markers/marker_render.h"

namespace kerf {
namespace {

int Main(int argc, char** argv) {
  std::string family = "stag-hd11";
  double tilt = 0.2;
  double noise = 0.0;
  double background = 110.0;
  bool isolated = true;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--family") {
      family = argv[i + 1];
    } else if (a == "--tilt") {
      tilt = std::atof(argv[i + 1]);
    } else if (a == "--noise") {
      noise = std::atof(argv[i + 1]);
    } else if (a == "--background") {
      background = std::atof(argv[i + 1]);
    } else if (a == "--isolated") {
      isolated = std::atoi(argv[i + 1]) != 0;
    } else {
      std::fprintf(stderr,
                   "usage: bench_edge_bias [--family F] [--tilt RAD] [--noise SIGMA] [--background "
                   "GREY] [--isolated 0|1]\n");
      return 2;
    }
  }
  const Camera camera = testing::PinholeCamera1280();
  MarkerDetectorOptions options;
  options.family = family;
  options.isolated_edge_refinement = isolated;
  std::unique_ptr<MarkerDetector> detector;
  const Status s = CreateMarkerDetector(options, &detector);
  if (!s.ok()) {
    std::fprintf(stderr, "%s\n", s.message().c_str());
    return 1;
  }
  double ratio = 1.25;
  (void)MarkerFamilyTileRatio(family, &ratio);
  const int first_id = family.rfind("stag", 0) == 0 ? 470 : 10;
  const std::vector<double> sides = {14, 18, 24, 32, 48, 80};
  const std::vector<double> blurs = {0.0, 0.5, 1.0, 1.5, 2.0};
  std::printf(
      "# %s, tilt %.2f rad, noise %.1f, background %.0f, isolated-edge refit %s: mean outward px / "
      "size error ppm (found of 5)\n",
      family.c_str(), tilt, noise, background, isolated ? "on" : "off");
  std::printf("\n| side px |");
  for (double b : blurs) std::printf(" blur %.1f |", b);
  std::printf("\n|---|");
  for (size_t i = 0; i < blurs.size(); ++i) std::printf("---|");
  std::printf("\n");
  std::mt19937 rng(3);
  for (double side : sides) {
    const double distance = camera.fx() * 0.02 / side;
    std::vector<testing::PlacedMarker> markers;
    const Rigid3d T_stripe = testing::MarkerPoseAt(distance, 0.01, -0.02, 0.03, tilt, 0.5 * tilt);
    for (int k = 0; k < 7; ++k) {
      Rigid3d T = T_stripe;
      T.translation() += T_stripe.linear() * Eigen::Vector3d((k - 3) * ratio * 0.02, 0, 0);
      markers.push_back({family, first_id + k, 0.02, T});
    }
    const cv::Mat sharp =
        testing::RenderMarkers(camera, markers, static_cast<uint8_t>(background), 4);
    std::printf("| %.0f |", side);
    for (double blur : blurs) {
      cv::Mat image = sharp.clone();
      testing::Degrade(&image, blur, noise, 0, &rng);
      const std::vector<MarkerDetection> dets = detector->Detect(image);
      double outward = 0.0, scale = 0.0;
      int n = 0;
      for (int k = 1; k < 6; ++k) {
        const auto truth = testing::TrueCorners(camera, markers[k]);
        for (const MarkerDetection& d : dets) {
          if (d.id != markers[k].id) continue;
          const Eigen::Vector2d gc = 0.25 * (truth[0] + truth[1] + truth[2] + truth[3]);
          const Eigen::Vector2d dc =
              0.25 * (d.corners[0] + d.corners[1] + d.corners[2] + d.corners[3]);
          double num = 0.0, den = 0.0;
          for (int c = 0; c < 4; ++c) {
            outward += (d.corners[c] - truth[c]).dot((truth[c] - gc).normalized()) / 4;
            num += (d.corners[c] - dc).dot(truth[c] - gc);
            den += (truth[c] - gc).squaredNorm();
          }
          scale += num / den - 1.0;
          ++n;
        }
      }
      if (n == 0) {
        std::printf(" - |");
      } else {
        std::printf(" %+.3f / %+.0f (%d) |", outward / n, 1e6 * scale / n, n);
      }
    }
    std::printf("\n");
  }
  return 0;
}

}  // namespace
}  // namespace kerf

int main(int argc, char** argv) { return kerf::Main(argc, argv); }
