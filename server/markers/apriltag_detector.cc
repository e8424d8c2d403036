#include "server/markers/apriltag_detector.h"

extern "C" {
#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>
#include <apriltag/tagCircle49h12.h>
#include <apriltag/tagStandard41h12.h>
#include <apriltag/tagStandard52h13.h>
}

#include <algorithm>
#include <cstring>
#include <optional>

#include "server/markers/quad_refine.h"

namespace kerf {
namespace {

struct FamilyEntry {
  const char* name;
  apriltag_family_t* (*create)();
  void (*destroy)(apriltag_family_t*);
  int default_bits;  // bits corrected by default (memory of the decode table)
};

const FamilyEntry kFamilies[] = {
    {"apriltag-36h11", tag36h11_create, tag36h11_destroy, 2},
    {"apriltag-standard41h12", tagStandard41h12_create, tagStandard41h12_destroy, 2},
    {"apriltag-standard52h13", tagStandard52h13_create, tagStandard52h13_destroy, 1},
    {"apriltag-circle49h12", tagCircle49h12_create, tagCircle49h12_destroy, 1},
};

const FamilyEntry* FindFamily(const std::string& name) {
  for (const FamilyEntry& f : kFamilies) {
    if (name == f.name) return &f;
  }
  return nullptr;
}

// libapriltag's corner k of an upright tag -> Kerf corner index.
constexpr int kKerfFromAprilCorner[4] = {3, 2, 1, 0};

class AprilTagDetector : public MarkerDetector {
 public:
  AprilTagDetector(const MarkerDetectorOptions& options, const FamilyEntry& entry)
      : family_(options.family),
        entry_(entry),
        camera_(options.camera),
        line_refinement_(options.apriltag_line_refinement) {
    tag_family_ = entry.create();
    detector_ = apriltag_detector_create();
    const int bits =
        options.apriltag_max_hamming >= 0 ? options.apriltag_max_hamming : entry.default_bits;
    apriltag_detector_add_family_bits(detector_, tag_family_, bits);
    detector_->nthreads = 1;
    detector_->quad_decimate = static_cast<float>(options.apriltag_decimate);
    detector_->quad_sigma = static_cast<float>(options.apriltag_sigma);
    detector_->refine_edges = true;
  }
  ~AprilTagDetector() override {
    apriltag_detector_destroy(detector_);
    entry_.destroy(tag_family_);
  }
  AprilTagDetector(const AprilTagDetector&) = delete;
  AprilTagDetector& operator=(const AprilTagDetector&) = delete;

  const std::string& family() const override { return family_; }

  std::vector<MarkerDetection> Detect(const cv::Mat& image) override {
    std::vector<MarkerDetection> out;
    cv::Mat gray = ToGray8(image);
    if (gray.empty() || gray.cols < 8 || gray.rows < 8) return out;
    image_u8_t im{gray.cols, gray.rows, static_cast<int32_t>(gray.step[0]), gray.data};
    zarray_t* detections = apriltag_detector_detect(detector_, &im);
    for (int i = 0; i < zarray_size(detections); ++i) {
      apriltag_detection_t* det;
      zarray_get(detections, i, &det);
      MarkerDetection m;
      m.family = family_;
      m.id = det->id;
      for (int k = 0; k < 4; ++k) {
        m.corners[kKerfFromAprilCorner[k]] =
            Eigen::Vector2d(det->p[k][0] - 0.5, det->p[k][1] - 0.5);
      }
      if (line_refinement_) RefineCorners(gray, &m);
      m.hamming = det->hamming;
      // libapriltag does not report a runner-up; the family's minimum
      // distance minus the errors corrected twice bounds it from below.
      m.margin = static_cast<double>(tag_family_->h) - 2.0 * det->hamming;
      m.quality = std::clamp(det->decision_margin / 100.0, 0.0, 1.0);
      out.push_back(m);
    }
    apriltag_detections_destroy(detections);
    return out;
  }

 private:
  // libapriltag fits its quad's lines in the raw image, where a distorted
  // lens bends them: Kerf's edge-line fit (quad_refine.h) with the camera
  // model fits them where they are straight. Corners stay libapriltag's
  // when the fit fails.
  void RefineCorners(const cv::Mat& gray, MarkerDetection* m) const {
    const Camera* camera = camera_ ? &*camera_ : nullptr;
    Eigen::Vector2d roi_offset = Eigen::Vector2d::Zero();
    if (camera) {
      cv::Size whole;
      cv::Point offset;
      gray.locateROI(whole, offset);
      roi_offset = Eigen::Vector2d(offset.x, offset.y);
    }
    Quad quad = m->corners;  // clockwise in the image, like STag's candidates
    if (RefineQuadCorners(gray, refine_options_, &quad, nullptr, camera, roi_offset)) {
      m->corners = quad;
    }
  }

  std::string family_;
  FamilyEntry entry_;
  std::optional<Camera> camera_;
  bool line_refinement_ = true;
  QuadRefineOptions refine_options_;
  apriltag_family_t* tag_family_ = nullptr;
  apriltag_detector_t* detector_ = nullptr;
};

}  // namespace

Status CreateAprilTagDetector(const MarkerDetectorOptions& options,
                              std::unique_ptr<MarkerDetector>* detector) {
  const FamilyEntry* entry = FindFamily(options.family);
  if (!entry) {
    return Status::Error("unknown AprilTag family '" + options.family +
                         "' (expected apriltag-36h11, apriltag-standard41h12, "
                         "apriltag-standard52h13 or apriltag-circle49h12)");
  }
  if (options.apriltag_max_hamming > 3) {
    return Status::Error(
        "apriltag_max_hamming must be 0..3 (libapriltag cannot correct more), got " +
        std::to_string(options.apriltag_max_hamming));
  }
  *detector = std::make_unique<AprilTagDetector>(options, *entry);
  return Status::Ok();
}

}  // namespace kerf
