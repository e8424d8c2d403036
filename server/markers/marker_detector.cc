#include "server/markers/marker_detector.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "server/markers/apriltag_detector.h"
#include "server/markers/aruco_detector.h"
#include "server/markers/stag_detector.h"

namespace kerf {

Status MarkerDetectorOptions::Check() const {
  if (family.empty()) return Status::Error("family is empty");
  if (stag_max_hamming > 11) {
    return Status::Error("stag_max_hamming must be -1 (library default) or 0..11, got " +
                         std::to_string(stag_max_hamming));
  }
  if (stag_min_margin < 1) {
    return Status::Error("stag_min_margin must be >= 1 bit, got " +
                         std::to_string(stag_min_margin));
  }
  if (!(min_side_px >= 4.0) || !(max_side_px > min_side_px)) {
    return Status::Error("min_side_px must be >= 4 and below max_side_px");
  }
  if (threshold_window_px < 3) return Status::Error("threshold_window_px must be >= 3");
  if (!(min_contrast >= 0.0)) return Status::Error("min_contrast must be >= 0");
  if (!(apriltag_decimate >= 1.0)) return Status::Error("apriltag_decimate must be >= 1");
  if (!(apriltag_sigma >= 0.0)) return Status::Error("apriltag_sigma must be >= 0");
  if (camera) {
    std::string error;
    if (!camera->IsValid(&error)) return Status::Error("camera: " + error);
  }
  return Status::Ok();
}

Status CreateMarkerDetector(const MarkerDetectorOptions& options,
                            std::unique_ptr<MarkerDetector>* detector) {
  KERF_RETURN_IF_ERROR(options.Check());
  const std::string& f = options.family;
  if (f.rfind("stag-", 0) == 0) {
    std::unique_ptr<StagDetector> stag;
    KERF_RETURN_IF_ERROR(StagDetector::Create(options, &stag));
    *detector = std::move(stag);
    return Status::Ok();
  }
  if (f.rfind("apriltag-", 0) == 0) return CreateAprilTagDetector(options, detector);
  if (f.rfind("aruco-", 0) == 0) return CreateArucoDetector(options, detector);
  return Status::Error("unknown marker family '" + f +
                       "' (expected stag-hd11..stag-hd23, apriltag-36h11, "
                       "apriltag-standard41h12, apriltag-standard52h13, apriltag-circle49h12 or "
                       "aruco-<dict>)");
}

std::vector<MarkerDetection> MarkerDetector::DetectInRegions(const cv::Mat& image,
                                                             const std::vector<cv::Rect>& regions) {
  std::vector<MarkerDetection> out;
  const cv::Mat gray = ToGray8(image);
  if (gray.empty()) return out;
  for (const cv::Rect& roi : MergeRegions(regions, gray.size())) {
    // A view, not a copy: the detectors read strided rows.
    std::vector<MarkerDetection> found = Detect(gray(roi));
    for (MarkerDetection& m : found) {
      for (Eigen::Vector2d& c : m.corners) c += Eigen::Vector2d(roi.x, roi.y);
      const bool seen = std::any_of(out.begin(), out.end(), [&](const MarkerDetection& o) {
        return o.id == m.id && (o.corners[0] - m.corners[0]).norm() < 2.0;
      });
      if (!seen) out.push_back(m);
    }
  }
  return out;
}

std::vector<MarkerDetection> DetectInEachRegion(MarkerDetector* detector, const cv::Mat& image,
                                                const std::vector<cv::Rect>& regions) {
  std::vector<MarkerDetection> out;
  const cv::Mat gray = ToGray8(image);  // once, not per region
  if (gray.empty()) return out;
  for (const cv::Rect& region : regions) {
    for (MarkerDetection& d : detector->DetectInRegions(gray, {region})) {
      const bool seen = std::any_of(out.begin(), out.end(), [&](const MarkerDetection& e) {
        return e.id == d.id && (e.corners[0] - d.corners[0]).norm() < 2.0;
      });
      if (!seen) out.push_back(std::move(d));
    }
  }
  return out;
}

namespace {

// The one region-merging loop: merges the first pair for which
// `merge_pair(a, b)` holds into its bounding box, and starts over, until no
// pair qualifies.
template <typename MergePair>
void MergePairsWhile(std::vector<cv::Rect>* regions, MergePair merge_pair) {
  bool changed = true;
  while (changed) {
    changed = false;
    for (size_t i = 0; i < regions->size() && !changed; ++i) {
      for (size_t j = i + 1; j < regions->size(); ++j) {
        if (merge_pair((*regions)[i], (*regions)[j])) {
          (*regions)[i] = (*regions)[i] | (*regions)[j];
          regions->erase(regions->begin() + static_cast<long>(j));
          changed = true;
          break;
        }
      }
    }
  }
}

// Each quad's bounding box grown by `margin` times its larger side (+ 2 px),
// clipped to the image; quads wholly outside are dropped.
std::vector<cv::Rect> QuadBoxes(const std::vector<std::array<Eigen::Vector2d, 4>>& quads,
                                const cv::Size& image_size, double margin) {
  std::vector<cv::Rect> regions;
  for (const auto& q : quads) {
    Eigen::Vector2d lo = q[0], hi = q[0];
    for (const Eigen::Vector2d& p : q) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    if (!lo.allFinite() || !hi.allFinite()) continue;
    const double grow = margin * std::max(hi.x() - lo.x(), hi.y() - lo.y()) + 2.0;
    const double x0 = std::floor(lo.x() - grow), y0 = std::floor(lo.y() - grow);
    const double x1 = std::ceil(hi.x() + grow), y1 = std::ceil(hi.y() + grow);
    if (x1 < 0 || y1 < 0 || x0 >= image_size.width || y0 >= image_size.height) continue;
    const int ix0 = static_cast<int>(std::max(0.0, x0));
    const int iy0 = static_cast<int>(std::max(0.0, y0));
    const int ix1 = static_cast<int>(std::min<double>(image_size.width, x1));
    const int iy1 = static_cast<int>(std::min<double>(image_size.height, y1));
    if (ix1 > ix0 && iy1 > iy0) regions.emplace_back(ix0, iy0, ix1 - ix0, iy1 - iy0);
  }
  return regions;
}

}  // namespace

std::vector<cv::Rect> MergeRegions(const std::vector<cv::Rect>& regions,
                                   const cv::Size& image_size) {
  const cv::Rect bounds(0, 0, image_size.width, image_size.height);
  std::vector<cv::Rect> merged;
  for (const cv::Rect& r : regions) {
    const cv::Rect c = r & bounds;
    if (c.area() > 0) merged.push_back(c);
  }
  MergePairsWhile(&merged, [](const cv::Rect& a, const cv::Rect& b) { return (a & b).area() > 0; });
  return merged;
}

std::vector<cv::Rect> RegionsAroundQuads(
    const std::vector<std::array<Eigen::Vector2d, 4>>& predicted_quads, const cv::Size& image_size,
    double margin) {
  return MergeRegions(QuadBoxes(predicted_quads, image_size, margin), image_size);
}

std::vector<cv::Rect> CompactRegions(const std::vector<std::array<Eigen::Vector2d, 4>>& quads,
                                     const cv::Size& image_size, double margin, double max_waste) {
  // One region per quad (merging every overlapping pair, as RegionsAroundQuads
  // does, snowballs into the whole image on a beam seen along its length);
  // then merge pairs only while the merged box wastes little area.
  std::vector<cv::Rect> regions = QuadBoxes(quads, image_size, margin);
  MergePairsWhile(&regions, [max_waste](const cv::Rect& a, const cv::Rect& b) {
    const double covered = a.area() + b.area() - (a & b).area();
    return (a | b).area() <= max_waste * covered;
  });
  return regions;
}

cv::Mat ToGray8(const cv::Mat& image) {
  if (image.empty()) return cv::Mat();
  if (image.type() == CV_8UC1) return image;
  cv::Mat gray;
  if (image.type() == CV_8UC3) {
    cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  } else if (image.type() == CV_8UC4) {
    cv::cvtColor(image, gray, cv::COLOR_BGRA2GRAY);
  }
  return gray;
}

}  // namespace kerf
