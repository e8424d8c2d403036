// Kalibr camchain files (kalibr_calibrate_cameras' camchain.yaml):
//   cam0:
//     camera_model: pinhole
//     intrinsics: [fu, fv, pu, pv]
//     distortion_model: radtan          # k1 k2 r1 r2 | equidistant k1..k4 | none
//     distortion_coeffs: [...]
//     resolution: [width, height]
//     rostopic: /cam0/image_raw
//     T_cn_cnm1: ...                   # cam1+: the rig, not the lens
#include <cctype>

#include "server/core/calibration_io_fields.h"

namespace kerf::calibration_internal {
namespace {

bool IsCameraKey(const std::string& key) {
  if (key.size() < 4 || key.compare(0, 3, "cam") != 0) return false;
  for (size_t i = 3; i < key.size(); ++i) {
    if (!std::isdigit(static_cast<unsigned char>(key[i]))) return false;
  }
  return true;
}

const std::set<std::string> kUnderstood = {"camera_model", "intrinsics", "distortion_model",
                                           "distortion_coeffs", "resolution"};
// The rig and the time offsets: not how a pixel maps to a ray.
const std::set<std::string> kInformational = {"rostopic",  "cam_overlaps",      "T_cam_imu",
                                              "T_cn_cnm1", "timeshift_cam_imu", "T_imu_body"};

}  // namespace

bool LooksLikeKalibr(const YamlNode& root) {
  for (const auto& [key, value] : root.entries) {
    if (IsCameraKey(key) && value.kind == YamlNode::Kind::kMap) return true;
  }
  return false;
}

Status ReadKalibr(const YamlNode& root, Camera* camera, CalibrationSource* source,
                  CameraFieldNames* names) {
  std::vector<std::string> others;
  for (const auto& [key, value] : root.entries) {
    if (IsCameraKey(key)) {
      if (key != "cam0") others.push_back(key);
      continue;
    }
    if (CouldChangeCameraModel(key)) {
      return Status::Error("key '" + key +
                           "' could change the camera model but Kerf does not read it");
    }
  }
  const YamlNode* cam = root.Find("cam0");
  if (cam == nullptr || cam->kind != YamlNode::Kind::kMap) {
    return Status::Error("a Kalibr camchain needs a cam0 map (Kerf reads cam0)");
  }
  const std::string p = "cam0.";
  auto require = [&](const char* key, const YamlNode** node) {
    *node = cam->Find(key);
    return *node == nullptr ? Status::Error("missing key " + p + key) : Status::Ok();
  };
  const YamlNode *model, *intrinsics, *distortion_model, *resolution;
  KERF_RETURN_IF_ERROR(require("camera_model", &model));
  KERF_RETURN_IF_ERROR(require("intrinsics", &intrinsics));
  KERF_RETURN_IF_ERROR(require("distortion_model", &distortion_model));
  KERF_RETURN_IF_ERROR(require("resolution", &resolution));
  if (!model->IsScalar() || model->scalar != "pinhole") {
    return Status::Error(p + "camera_model '" + model->scalar +
                         "' is not supported: Kerf reads pinhole (with radtan, equidistant or "
                         "none); omni, ds, eucm are other projections");
  }
  std::vector<double> k, size, d;
  KERF_RETURN_IF_ERROR(ReadNumberList(*intrinsics, p + "intrinsics", &k));
  if (k.size() != 4) {
    return Status::Error(p + "intrinsics must be [fu, fv, pu, pv] for pinhole, got " +
                         std::to_string(k.size()) + " values");
  }
  KERF_RETURN_IF_ERROR(ReadNumberList(*resolution, p + "resolution", &size));
  if (size.size() != 2) {
    return Status::Error(p + "resolution must be [width, height], got " +
                         std::to_string(size.size()) + " values");
  }
  for (int i = 0; i < 2; ++i) {
    if (!(size[i] >= 1 && size[i] <= kMaxImageSide && size[i] == static_cast<int>(size[i]))) {
      return Status::Error(p + "resolution[" + std::to_string(i) +
                           "] must be a positive whole number of pixels");
    }
  }
  if (!distortion_model->IsScalar()) return Status::Error(p + "distortion_model must be a string");
  const std::string& dm = distortion_model->scalar;
  if (const YamlNode* coeffs = cam->Find("distortion_coeffs")) {
    KERF_RETURN_IF_ERROR(ReadNumberList(*coeffs, p + "distortion_coeffs", &d));
  } else if (dm != "none") {
    return Status::Error("missing key " + p + "distortion_coeffs");
  }
  names->width = p + "resolution[0]";
  names->height = p + "resolution[1]";
  names->fx = p + "intrinsics[0] (fu)";
  names->fy = p + "intrinsics[1] (fv)";
  names->cx = p + "intrinsics[2] (pu)";
  names->cy = p + "intrinsics[3] (pv)";
  names->distortion = p + "distortion_coeffs";
  if (!(k[0] > 0)) return Status::Error(names->fx + " must be positive");
  if (!(k[1] > 0)) return Status::Error(names->fy + " must be positive");
  const int w = static_cast<int>(size[0]), h = static_cast<int>(size[1]);
  if (dm == "radtan" || dm == "none") {
    if (dm == "none" && !d.empty()) {
      for (const double c : d) {
        if (c != 0.0) return Status::Error(p + "distortion_model none with non-zero coefficients");
      }
    }
    if (dm == "radtan" && d.size() != 4) {
      return Status::Error(p + "distortion_coeffs: radtan takes 4 (k1 k2 r1 r2), got " +
                           std::to_string(d.size()));
    }
    d.resize(4, 0.0);
    *camera = Camera::Pinhole(w, h, k[0], k[1], k[2], k[3], d);
  } else if (dm == "equidistant") {
    if (d.size() != 4) {
      return Status::Error(p + "distortion_coeffs: equidistant takes 4 (k1 k2 k3 k4), got " +
                           std::to_string(d.size()));
    }
    *camera = Camera::Fisheye(w, h, k[0], k[1], k[2], k[3], d);
  } else {
    return Status::Error(p + "distortion_model '" + dm +
                         "' is not supported (radtan, equidistant, none; fov is another model)");
  }
  KERF_RETURN_IF_ERROR(CheckKeys(*cam, kUnderstood, kInformational, p));
  source->convention = "Kalibr cam0";
  if (!others.empty()) {
    std::string list;
    for (const std::string& o : others) list += (list.empty() ? "" : ", ") + o;
    source->notes.push_back("the camchain's " + list + " not used");
  }
  return Status::Ok();
}

}  // namespace kerf::calibration_internal
