// Semantic checks of a camera loaded from a file: is this a lens a camera
// could have, or a file that would make tracking fail later with a message
// that does not name it ("no frame could be tracked")?
//
// Camera::IsValid checks structure (sizes, finite values, positive focal
// lengths). CheckCameraPlausible adds what makes a model usable:
//   - image size at most kMaxImageSide pixels a side;
//   - focal lengths in [1, 1e6] px and an aspect fy/fx in [0.2, 5];
//   - the principal point inside the image;
//   - distortion coefficients of magnitude at most 1e4;
//   - the lens model one-to-one over the disc around the principal point
//     that reaches the nearest image edge (every pixel there has exactly one
//     ray), and the distortion scaling radii by a factor within [0.1, 10]
//     there. Strong barrel models may fold beyond that disc: TSLAM's RunCam
//     file folds in the image corners (about 7 % of its image has no ray);
//     that is reported in CameraCoverage, not refused.
// Errors name the file's field through CameraFieldNames.
#pragma once

#include <string>

#include "server/core/camera.h"
#include "server/core/status.h"

namespace kerf {

constexpr int kMaxImageSide = 65536;

// How the file calls each parameter, for messages ("camera_matrix(0,2) (cx)",
// "cam0.intrinsics[2] (pu)"); the defaults are the parameter names.
struct CameraFieldNames {
  std::string width = "image_width";
  std::string height = "image_height";
  std::string fx = "fx", fy = "fy", cx = "cx", cy = "cy";
  std::string distortion = "distortion";  // the coefficient list
};

struct CameraCoverage {
  // Share of the image (sampled on a 64 x 36 grid) whose pixels have no ray
  // in the model: beyond its fold, or past 180 degrees for fisheye.
  double fraction_without_ray = 0.0;
  // Radius from the principal point (px) of the nearest image edge.
  double inscribed_radius_px = 0.0;
};

Status CheckCameraPlausible(const Camera& camera, const CameraFieldNames& names = {},
                            CameraCoverage* coverage = nullptr);

}  // namespace kerf
