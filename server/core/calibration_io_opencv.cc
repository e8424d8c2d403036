// OpenCV FileStorage, TSLAM/UcoSLAM (`fisheye_model`) and ROS camera_info
// calibration files: one family of keys (calibration_io.h).
#include <cmath>

#include "server/core/calibration_io_fields.h"

namespace kerf::calibration_internal {
namespace {

const std::set<std::string> kUnderstood = {"image_width",
                                           "image_height",
                                           "image_Width",
                                           "image_Height",
                                           "camera_matrix",
                                           "Camera_Matrix",
                                           "distortion_coefficients",
                                           "Distortion_Coefficients",
                                           "distortion_model",
                                           "fisheye_model",
                                           "camera_name",
                                           "rectification_matrix",
                                           "projection_matrix",
                                           "binning_x",
                                           "binning_y",
                                           "roi"};
// Written by OpenCV's calibration sample, TSLAM/UcoSLAM and others; none of
// them changes how a raw pixel maps to a ray.
const std::set<std::string> kInformational = {"calibration_time",
                                              "nr_of_frames",
                                              "nframes",
                                              "board_width",
                                              "board_height",
                                              "board_size",
                                              "square_size",
                                              "marker_size",
                                              "aspectRatio",
                                              "fix_aspect_ratio",
                                              "flags",
                                              "calibration_flags",
                                              "avg_reprojection_error",
                                              "reprojection_error",
                                              "rms",
                                              "per_view_reprojection_errors",
                                              "extrinsic_parameters",
                                              "image_points",
                                              "grid_points",
                                              "baseline",
                                              "rgb_depthscale",
                                              "header"};

// The key present out of an OpenCV name and TSLAM's alternative spelling.
Status FindEither(const YamlNode& root, const std::string& key, const std::string& alias,
                  const YamlNode** node, std::string* name) {
  const YamlNode* a = root.Find(key);
  const YamlNode* b = root.Find(alias);
  if (a != nullptr && b != nullptr) {
    return Status::Error("both " + key + " and " + alias + " are given: keep one");
  }
  if (a == nullptr && b == nullptr) return Status::Error("missing key " + key);
  *node = a != nullptr ? a : b;
  *name = a != nullptr ? key : alias;
  return Status::Ok();
}

enum class ModelChoice { kUnspecified, kPinhole, kRational, kPlumbBob, kFisheye };

Status ReadDistortionModel(const YamlNode& root, ModelChoice* choice, std::string* name) {
  *choice = ModelChoice::kUnspecified;
  const YamlNode* node = root.Find("distortion_model");
  if (node == nullptr) return Status::Ok();
  if (!node->IsScalar()) return Status::Error("distortion_model must be a string");
  *name = node->scalar;
  if (*name == "pinhole" || *name == "radtan") {
    *choice = ModelChoice::kPinhole;
  } else if (*name == "plumb_bob") {
    *choice = ModelChoice::kPlumbBob;
  } else if (*name == "rational_polynomial") {
    *choice = ModelChoice::kRational;
  } else if (*name == "fisheye" || *name == "equidistant" || *name == "kannala_brandt") {
    *choice = ModelChoice::kFisheye;
  } else {
    return Status::Error("distortion_model '" + *name +
                         "' is not supported (pinhole, plumb_bob, radtan, rational_polynomial; "
                         "fisheye, equidistant, kannala_brandt)");
  }
  return Status::Ok();
}

// TSLAM/UcoSLAM's and OpenCV's calibration sample's switch: 0 or 1.
Status ReadFisheyeModel(const YamlNode& root, int* value) {
  *value = -1;
  const YamlNode* node = root.Find("fisheye_model");
  if (node == nullptr) return Status::Ok();
  if (node->IsScalar() && (node->scalar == "true" || node->scalar == "false")) {
    *value = node->scalar == "true" ? 1 : 0;
    return Status::Ok();
  }
  return ReadInt(*node, "fisheye_model", 0, 1, value)
      .WithContext("fisheye_model selects the lens (0 pinhole, 1 fisheye)");
}

bool IsIdentity(const Matrix& m, double tolerance) {
  for (int r = 0; r < m.rows; ++r) {
    for (int c = 0; c < m.cols; ++c) {
      if (std::abs(m.at(r, c) - (r == c ? 1.0 : 0.0)) > tolerance) return false;
    }
  }
  return true;
}

// rectification_matrix, projection_matrix, binning and roi: validated; the
// raw model is what Kerf uses.
Status ReadRosExtras(const YamlNode& root, const Matrix& K, int width, int height,
                     CalibrationSource* source) {
  bool rectified = false;
  if (const YamlNode* node = root.Find("rectification_matrix")) {
    Matrix R;
    KERF_RETURN_IF_ERROR(ReadMatrix(*node, "rectification_matrix", &R));
    if (R.rows != 3 || R.cols != 3) return Status::Error("rectification_matrix must be 3x3");
    // A rotation: R R^T = I.
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) {
        double dot = 0;
        for (int k = 0; k < 3; ++k) dot += R.at(i, k) * R.at(j, k);
        if (std::abs(dot - (i == j ? 1.0 : 0.0)) > 1e-4) {
          return Status::Error("rectification_matrix is not a rotation");
        }
      }
    }
    rectified = !IsIdentity(R, 1e-9);
  }
  if (const YamlNode* node = root.Find("projection_matrix")) {
    Matrix P;
    KERF_RETURN_IF_ERROR(ReadMatrix(*node, "projection_matrix", &P));
    if (P.rows != 3 || P.cols != 4) return Status::Error("projection_matrix must be 3x4");
    if (!(P.at(0, 0) > 0) || !(P.at(1, 1) > 0) || P.at(2, 2) != 1.0) {
      return Status::Error("projection_matrix must be [fx' 0 cx' Tx; 0 fy' cy' Ty; 0 0 1 0]");
    }
    bool same = P.at(0, 3) == 0 && P.at(1, 3) == 0 && P.at(2, 3) == 0;
    for (int r = 0; r < 3 && same; ++r) {
      for (int c = 0; c < 3; ++c) same = same && P.at(r, c) == K.at(r, c);
    }
    rectified = rectified || !same;
  }
  if (rectified) {
    source->notes.push_back(
        "rectification_matrix/projection_matrix describe the rectified image; Kerf reads raw "
        "images with camera_matrix and distortion_coefficients");
  }
  for (const char* key : {"binning_x", "binning_y"}) {
    if (const YamlNode* node = root.Find(key)) {
      int binning = 0;
      KERF_RETURN_IF_ERROR(ReadInt(*node, key, 0, 1, &binning)
                               .WithContext("binned images are not supported: calibrate at the "
                                            "resolution the camera delivers"));
    }
  }
  if (const YamlNode* roi = root.Find("roi")) {
    if (roi->kind != YamlNode::Kind::kMap) return Status::Error("roi must be a map");
    for (const auto& [field, value] : roi->entries) {
      double v = 0;
      if (field == "do_rectify") continue;
      // 0 or the full image size means the whole image.
      const double full = field == "width" ? width : field == "height" ? height : 0.0;
      if (!ReadNumber(value, "roi." + field, &v).ok() || (v != 0.0 && v != full)) {
        return Status::Error(
            "roi." + field +
            " is not the full image: a region of interest is not supported (calibrate the "
            "full image)");
      }
    }
  }
  return Status::Ok();
}

std::string Convention(const YamlNode& root, bool untagged_matrix, int fisheye_model) {
  const bool ros = root.Find("camera_name") || root.Find("rectification_matrix") ||
                   root.Find("projection_matrix") || untagged_matrix;
  if (ros) {
    const YamlNode* name = root.Find("camera_name");
    return name != nullptr && name->IsScalar() && !name->scalar.empty()
               ? "ROS camera_info '" + name->scalar + "'"
               : "ROS camera_info";
  }
  if (fisheye_model >= 0) return "TSLAM fisheye_model: " + std::to_string(fisheye_model);
  return "OpenCV";
}

}  // namespace

Status ReadOpenCvFamily(const YamlNode& root, Camera* camera, CalibrationSource* source,
                        CameraFieldNames* names) {
  const YamlNode *width_node = nullptr, *height_node = nullptr, *k_node = nullptr,
                 *d_node = nullptr;
  std::string k_name, d_name;
  KERF_RETURN_IF_ERROR(FindEither(root, "image_width", "image_Width", &width_node, &names->width));
  KERF_RETURN_IF_ERROR(
      FindEither(root, "image_height", "image_Height", &height_node, &names->height));
  int width = 0, height = 0;
  KERF_RETURN_IF_ERROR(ReadInt(*width_node, names->width, 1, kMaxImageSide, &width));
  KERF_RETURN_IF_ERROR(ReadInt(*height_node, names->height, 1, kMaxImageSide, &height));

  ModelChoice choice;
  std::string model_name;
  KERF_RETURN_IF_ERROR(ReadDistortionModel(root, &choice, &model_name));
  int fisheye_model = -1;
  KERF_RETURN_IF_ERROR(ReadFisheyeModel(root, &fisheye_model));
  if (fisheye_model >= 0 && choice != ModelChoice::kUnspecified &&
      (fisheye_model == 1) != (choice == ModelChoice::kFisheye)) {
    return Status::Error("distortion_model '" + model_name +
                         "' contradicts fisheye_model: " + std::to_string(fisheye_model));
  }
  if (fisheye_model == 1) choice = ModelChoice::kFisheye;

  KERF_RETURN_IF_ERROR(FindEither(root, "camera_matrix", "Camera_Matrix", &k_node, &k_name));
  Matrix K;
  KERF_RETURN_IF_ERROR(ReadMatrix(*k_node, k_name, &K));
  if (K.rows != 3 || K.cols != 3) {
    return Status::Error(k_name + " must be 3x3, got " + std::to_string(K.rows) + "x" +
                         std::to_string(K.cols));
  }
  if (K.at(0, 1) != 0.0) {
    return Status::Error(k_name + "(0,1) (skew) must be 0: skew is not modelled");
  }
  if (K.at(1, 0) != 0.0 || K.at(2, 0) != 0.0 || K.at(2, 1) != 0.0 ||
      std::abs(K.at(2, 2) - 1.0) > 1e-9) {
    return Status::Error(k_name + " must be [fx 0 cx; 0 fy cy; 0 0 1]");
  }
  names->fx = k_name + "(0,0) (fx)";
  names->fy = k_name + "(1,1) (fy)";
  names->cx = k_name + "(0,2) (cx)";
  names->cy = k_name + "(1,2) (cy)";
  const double fx = K.at(0, 0), fy = K.at(1, 1);
  if (!(fx > 0.0)) return Status::Error(names->fx + " must be positive, got " + std::to_string(fx));
  if (!(fy > 0.0)) return Status::Error(names->fy + " must be positive, got " + std::to_string(fy));

  KERF_RETURN_IF_ERROR(
      FindEither(root, "distortion_coefficients", "Distortion_Coefficients", &d_node, &d_name));
  Matrix D;
  KERF_RETURN_IF_ERROR(ReadMatrix(*d_node, d_name, &D));
  if (D.rows != 1 && D.cols != 1) {
    return Status::Error(d_name + " must be 1xN or Nx1, got " + std::to_string(D.rows) + "x" +
                         std::to_string(D.cols));
  }
  names->distortion = d_name;
  std::vector<double> coeffs = D.data;
  const int n = static_cast<int>(coeffs.size());
  if (choice == ModelChoice::kFisheye) {
    // TSLAM writes its coefficients as 1x5 whatever the model: a fifth
    // coefficient of 0 is padding.
    if (fisheye_model == 1 && n == 5 && coeffs[4] == 0.0) {
      coeffs.pop_back();
      source->notes.push_back("the fifth coefficient is TSLAM's zero padding");
    } else if (n != 4) {
      return Status::Error(d_name + ": the fisheye model needs 4, got " + std::to_string(n) +
                           (n == 5 ? " (a fifth coefficient is accepted only when it is 0)" : ""));
    }
    *camera = Camera::Fisheye(width, height, fx, fy, K.at(0, 2), K.at(1, 2), coeffs);
  } else {
    if (choice == ModelChoice::kPlumbBob && n != 5 && n != 4) {
      return Status::Error(d_name + ": distortion_model plumb_bob takes 5 coefficients, got " +
                           std::to_string(n));
    }
    if (choice == ModelChoice::kRational && n != 8) {
      return Status::Error(d_name +
                           ": distortion_model rational_polynomial takes 8 "
                           "coefficients, got " +
                           std::to_string(n) +
                           (n > 8 ? " (thin-prism/tilt terms are not modelled)" : ""));
    }
    if (n != 4 && n != 5 && n != 8) {
      return Status::Error(d_name + ": the pinhole model takes 4, 5 or 8, got " +
                           std::to_string(n) +
                           (n > 8 ? " (thin-prism/tilt terms are not modelled)" : ""));
    }
    *camera = Camera::Pinhole(width, height, fx, fy, K.at(0, 2), K.at(1, 2), coeffs);
  }
  KERF_RETURN_IF_ERROR(ReadRosExtras(root, K, width, height, source));
  // After the required keys, so a missing key is named as missing.
  KERF_RETURN_IF_ERROR(CheckKeys(root, kUnderstood, kInformational, ""));
  source->convention = Convention(root, !K.tagged || !D.tagged, fisheye_model);
  return Status::Ok();
}

}  // namespace kerf::calibration_internal
