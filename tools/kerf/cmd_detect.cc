// kerf detect --family F [--calib C] [--stag-codebook PATH] IMAGE...
// One JSON line per image (see server/markers/detect_images.h).
#include <CLI/CLI.hpp>
#include <iostream>

#include "server/markers/detect_images.h"
#include "tools/kerf/cli_checks.h"
#include "tools/kerf/commands.h"

namespace kerf::cli {

int RunDetect(int argc, char** argv) {
  CLI::App app{
      "Detect markers in images; prints one JSON line per image:\n"
      "{\"image\":..., \"ms\":..., \"markers\":[{\"id\":..., \"corners\":[[x,y],...], "
      "\"hamming\":...}]}\n"
      "Corners are in the raw image (OpenCV pixel centres), order TL, TR, BR, BL.",
      "kerf detect"};
  DetectImagesOptions options;
  std::vector<std::string> images;
  app.add_option("--family", options.detector.family,
                 "marker family: stag-hd11..stag-hd23, apriltag-36h11, apriltag-standard41h12, "
                 "apriltag-standard52h13, apriltag-circle49h12, aruco-<dict>")
      ->capture_default_str();
  app.add_option("--calib", options.calibration_path,
                 "camera calibration (OpenCV YAML); with --marker-size adds marker poses");
  app.add_option("--marker-size", options.marker_size,
                 "marker size in metres (black square for STag/ArUco, border square for "
                 "AprilTag) for poses")
      ->check(FinitePositive());
  app.add_option("--stag-codebook", options.detector.stag_codebook_path,
                 "STag codebook file or folder with HD<n>.txt (default: KERF_STAG_CODEBOOK_DIR, "
                 "the build's shared data, ../shared/data/stag)");
  app.add_flag("--ellipse", options.detector.stag_ellipse_refinement,
               "STag: refine the homography with the inner disc's ellipse");
  app.add_option("--aruco-refinement", options.detector.aruco_corner_refinement,
                 "ArUco corner refinement: lines (default), subpix, contour, apriltag, none")
      ->capture_default_str();
  app.add_option("images", images, "image files")->required();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  const Status status = DetectImages(options, images, std::cout, std::cerr);
  if (!status.ok()) {
    std::cerr << "kerf detect: " << status.message() << "\n";
    return 1;
  }
  return 0;
}

}  // namespace kerf::cli
