// Where a marker's sides are straight: the raw image itself for a pinhole
// without distortion (or when no camera is given), else the undistorted
// image of a virtual pinhole with the camera's fx, fy, cx, cy (pixel-like
// units, so thresholds in pixels keep their meaning). Both corner refiners
// (quad_refine.h, marker_model_refine.h) fit lines there and sample the raw
// image along the curved sides.
#pragma once

#include <Eigen/Core>

#include "server/core/camera.h"

namespace kerf {

class LineFitFrame {
 public:
  // `roi_offset`: where the image's (0, 0) sits in the camera's image (ROI
  // detection on a cv::Mat view).
  explicit LineFitFrame(const Camera* camera = nullptr,
                        const Eigen::Vector2d& roi_offset = Eigen::Vector2d::Zero())
      : camera_(camera), roi_offset_(roi_offset) {}

  bool has_lens() const { return camera_ != nullptr; }

  // Raw image pixel -> fitting frame.
  bool ToFit(const Eigen::Vector2d& p, Eigen::Vector2d* v) const {
    if (!camera_) {
      *v = p;
      return true;
    }
    Eigen::Vector2d n;
    if (!camera_->Undistort(p + roi_offset_, &n)) return false;
    *v = Eigen::Vector2d(camera_->fx() * n.x() + camera_->cx(),
                         camera_->fy() * n.y() + camera_->cy());
    return true;
  }

  // Fitting frame -> raw image pixel.
  bool FromFit(const Eigen::Vector2d& v, Eigen::Vector2d* p) const {
    if (!camera_) {
      *p = v;
      return true;
    }
    const Eigen::Vector3d ray((v.x() - camera_->cx()) / camera_->fx(),
                              (v.y() - camera_->cy()) / camera_->fy(), 1.0);
    if (!camera_->Project(ray, p)) return false;
    *p -= roi_offset_;
    return true;
  }

 private:
  const Camera* camera_;
  Eigen::Vector2d roi_offset_;
};

}  // namespace kerf
