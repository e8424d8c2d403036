// One interface for every marker family Kerf reads: STag (our own detector),
// AprilTag (libapriltag 3.3) and ArUco (OpenCV contrib).
//
// Example:
//   MarkerDetectorOptions options;
//   options.family = "stag-hd11";
//   std::unique_ptr<MarkerDetector> detector;
//   KERF_RETURN_IF_ERROR(CreateMarkerDetector(options, &detector));
//   std::vector<MarkerDetection> markers = detector->Detect(raw_gray_image);
//   // Tracking at high rate: search only around where the markers should be.
//   markers = detector->DetectInRegions(raw_gray_image, RegionsAroundQuads(predicted, size));
//
// Detection runs on the raw (distorted) image; corners come back in OpenCV's
// pixel convention (integer = pixel centre), ordered 0 TL, 1 TR, 2 BR, 3 BL of
// the upright printed marker (see marker_detection.h). UndistortCorners() and
// EstimateMarkerPose() in marker_pose.h take it from there.
//
// A detector keeps scratch buffers: use one instance per thread.
#pragma once

#include <Eigen/Core>
#include <array>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "server/core/camera.h"
#include "server/core/status.h"
#include "server/markers/marker_detection.h"

namespace kerf {

struct MarkerDetectorOptions {
  // Family name: stag-hd11 ... stag-hd23, apriltag-36h11,
  // apriltag-standard41h12, apriltag-standard52h13, apriltag-circle49h12,
  // aruco-<dict> (aruco-4x4_50 ... aruco-7x7_1000, aruco-original,
  // aruco-apriltag_36h11 ...).
  std::string family = "stag-hd11";

  // The lens that took the images (optional). STag fits its edge lines in
  // undistorted coordinates when it is set (exact corners under strong
  // distortion, see RefineQuadCorners); corners are still reported in the raw
  // image. An image that is a view into a larger one (cv::Mat ROI) is located
  // in its parent, so ROI views and DetectInRegions() stay consistent.
  std::optional<Camera> camera;

  // ---- STag ----
  // Codebook file or folder holding HD<n>.txt; empty = the default search
  // path of stag_codebook.h (KERF_STAG_CODEBOOK_DIR, the build's shared data,
  // ../shared/data/stag).
  std::string stag_codebook_path;
  // Most bit errors corrected; -1 = (HD - 1) / 2 - 1 (4 for HD11): one below
  // the code's guarantee, since 5 gave wrong ids on blurred workshop frames
  // (docs/benchmarks/markers.md). Tags under 12 px get one bit less.
  int stag_max_hamming = -1;
  // The runner-up (another id, or the same id in another rotation) must be at
  // least this many bits farther from the read code than the best match.
  int stag_min_margin = 3;
  // Gaussian sigma (pixels) applied to a candidate's patch before its edges
  // are located (not before the dots are read); 0 = locate on the raw image.
  // Off by default: 0.7 halves the corner error on sharp stripe views through
  // the RunCam lens (0.10 -> 0.05 px RMS) but doubles it on single tilted tags
  // whose quiet zone is only ~2 px wide (0.09 -> 0.17 px), where the blur
  // merges the square's edge with the tile's (docs/benchmarks/markers.md).
  double stag_edge_blur_px = 0.0;
  // When the hard read fails, retry counting dots read near the threshold
  // ("weak", at most 16) as half a bit, with the same limits in half bits and
  // at most 2 disagreeing confident bits (small blurred tags).
  bool stag_soft_decoding = true;
  // Blur compensation when reading the dots (see ReadStagBits): 0 = off.
  double stag_sharpen = 1.0;
  // Refine the homography with the ellipse of the inner white disc (radius
  // 0.40) together with the four edge lines, as the STag paper does. Off by
  // default: see docs/markers.md for the measured effect on pose jitter.
  bool stag_ellipse_refinement = false;

  // ---- Quad search (STag) ----
  // Smallest and largest black-square side searched, pixels.
  double min_side_px = 9.0;
  double max_side_px = 800.0;
  // Adaptive threshold: window side (odd, pixels) and offset below the local
  // mean (grey levels) for a pixel to count as dark.
  int threshold_window_px = 13;
  double threshold_offset = 7.0;
  // Least grey-level difference between the black frame and the white quiet
  // zone of a marker to decode it.
  double min_contrast = 20.0;

  // ---- AprilTag ----
  // Bits corrected by libapriltag's decoder; -1 = 2, or 1 for the big
  // families (standard52h13, circle49h12) whose 2-bit tables take gigabytes.
  int apriltag_max_hamming = -1;
  // libapriltag's quad_decimate (1 = full resolution: 20 mm tags at 60 cm are
  // only ~20 px wide) and quad_sigma (Gaussian blur before quads, pixels).
  double apriltag_decimate = 1.0;
  double apriltag_sigma = 0.0;

  // ---- ArUco ----
  // Corner refinement: OpenCV's "none", "subpix", "contour", "apriltag", or
  // "lines" (subpix, then Kerf's edge-line fit of quad_refine.h on the black
  // square). Default "lines", chosen by measured corner error: 0.02 px RMS
  // vs subpix 0.45, apriltag 0.61, contour 0.64, none 0.76 on the unit
  // test's renders; the workshop sequences in docs/benchmarks/markers.md.
  std::string aruco_corner_refinement = "lines";

  // Says which field is invalid, if any.
  Status Check() const;
};

class MarkerDetector {
 public:
  virtual ~MarkerDetector() = default;

  // The family this detector reads ("stag-hd11", ...).
  virtual const std::string& family() const = 0;

  // Every marker found in the whole image (8-bit gray or BGR, raw/distorted).
  virtual std::vector<MarkerDetection> Detect(const cv::Mat& image) = 0;
  // Same, lower-case spelling (the wording).
  std::vector<MarkerDetection> detect(const cv::Mat& image) { return Detect(image); }

  // Searches only inside `regions` (clipped to the image; overlapping regions
  // are merged first). Corners are in full-image coordinates; a marker seen
  // from two regions is reported once.
  virtual std::vector<MarkerDetection> DetectInRegions(const cv::Mat& image,
                                                       const std::vector<cv::Rect>& regions);
};

// Searches each region on its own (DetectInRegions merges overlapping
// regions into their bounding box, which a compact plan avoids on purpose)
// and reports a marker found from two regions once.
std::vector<MarkerDetection> DetectInEachRegion(MarkerDetector* detector, const cv::Mat& image,
                                                const std::vector<cv::Rect>& regions);

// Builds the detector for `options.family` (and loads the STag codebook).
Status CreateMarkerDetector(const MarkerDetectorOptions& options,
                            std::unique_ptr<MarkerDetector>* detector);

// Search regions for ROI detection: the bounding box of each predicted quad
// grown by `margin` times its larger side on every side (so a marker that
// moved by half its size is still found), clipped to `image_size`.
std::vector<cv::Rect> RegionsAroundQuads(
    const std::vector<std::array<Eigen::Vector2d, 4>>& predicted_quads, const cv::Size& image_size,
    double margin = 0.5);

// Merges overlapping rectangles into their bounding boxes (until none overlap)
// and clips them to the image; empty ones are dropped.
std::vector<cv::Rect> MergeRegions(const std::vector<cv::Rect>& regions,
                                   const cv::Size& image_size);

// ROI regions for DetectInEachRegion: one box per predicted quad (grown as in
// RegionsAroundQuads), merged only where the merged box is at most
// `max_waste` times the area the two cover (>= 1); boxes may overlap. Fewer
// detector calls against fewer pixels than RegionsAroundQuads' merging of
// every overlapping pair when many tags line up along a beam.
std::vector<cv::Rect> CompactRegions(const std::vector<std::array<Eigen::Vector2d, 4>>& quads,
                                     const cv::Size& image_size, double margin,
                                     double max_waste = 1.25);

// A gray 8-bit view of `image` (converted when it is BGR/BGRA; shared
// otherwise). Empty for unsupported types.
cv::Mat ToGray8(const cv::Mat& image);

}  // namespace kerf
