#include "server/core/calibration_io_fields.h"

#include <algorithm>
#include <cctype>
#include <cmath>

namespace kerf::calibration_internal {
namespace {

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

Status ReadMatrixDimension(const YamlNode* node, const std::string& name, const char* field,
                           int* value) {
  if (node == nullptr) return Status::Error(name + " has no " + field);
  if (!node->IsScalar()) return Status::Error(name + " " + field + " must be a number");
  double v = 0;
  if (!ParseYamlNumber(node->scalar, &v) || v != std::floor(v) || v < 1 || v > 1000) {
    return Status::Error(name + " " + field + " must be a whole number in [1, 1000], got " +
                         node->scalar);
  }
  *value = static_cast<int>(v);
  return Status::Ok();
}

}  // namespace

Status ReadNumber(const YamlNode& node, const std::string& name, double* value) {
  if (!node.IsScalar() || node.quoted) return Status::Error(name + " must be a number");
  if (!ParseYamlNumber(node.scalar, value)) {
    return Status::Error(name + " '" + node.scalar + "' is not a number");
  }
  if (!std::isfinite(*value)) return Status::Error(name + " is not finite");
  return Status::Ok();
}

Status ReadInt(const YamlNode& node, const std::string& name, int min, int max, int* value) {
  double v = 0.0;
  if (!node.IsScalar() || node.quoted || !ParseYamlNumber(node.scalar, &v)) {
    return Status::Error(name + " must be a number");
  }
  if (!std::isfinite(v) || v != std::floor(v)) {
    return Status::Error(name + " must be a whole number, got " + node.scalar);
  }
  if (v < min) {
    return Status::Error(name + " must be " +
                         (min == 1 ? std::string("positive") : "at least " + std::to_string(min)) +
                         ", got " + node.scalar);
  }
  if (v > max) {
    return Status::Error(name + " must be at most " + std::to_string(max) + ", got " + node.scalar);
  }
  *value = static_cast<int>(v);
  return Status::Ok();
}

Status ReadNumberList(const YamlNode& node, const std::string& name, std::vector<double>* values) {
  if (node.kind != YamlNode::Kind::kSequence) {
    return Status::Error(name + " must be a list of numbers");
  }
  values->clear();
  for (size_t i = 0; i < node.items.size(); ++i) {
    double v = 0;
    KERF_RETURN_IF_ERROR(ReadNumber(node.items[i], name + "[" + std::to_string(i) + "]", &v));
    values->push_back(v);
  }
  return Status::Ok();
}

Status ReadMatrix(const YamlNode& node, const std::string& name, Matrix* matrix) {
  const bool tagged = node.tag == "!!opencv-matrix";
  if (node.kind != YamlNode::Kind::kMap || !(tagged || node.tag.empty())) {
    return Status::Error(name +
                         " must be an !!opencv-matrix with rows, cols, dt, data (or a ROS "
                         "rows/cols/data map)");
  }
  for (const auto& [field, value] : node.entries) {
    if (field != "rows" && field != "cols" && field != "data" && !(tagged && field == "dt")) {
      return Status::Error(name + " has an unknown matrix field " + field);
    }
  }
  Matrix m;
  m.tagged = tagged;
  KERF_RETURN_IF_ERROR(ReadMatrixDimension(node.Find("rows"), name, "rows", &m.rows));
  KERF_RETURN_IF_ERROR(ReadMatrixDimension(node.Find("cols"), name, "cols", &m.cols));
  std::string dt;
  if (const YamlNode* d = node.Find("dt")) {
    // One channel of a numeric type ("d", "f", ...); "2d" would be two.
    static const std::string kTypes = "ucswifd";
    dt = d->scalar;
    if (!d->IsScalar() || dt.size() != 1 || kTypes.find(dt[0]) == std::string::npos) {
      return Status::Error(name + " dt must be a one-channel type (d, f, i, ...), got " + dt);
    }
  }
  const YamlNode* data = node.Find("data");
  if (data == nullptr) return Status::Error(name + " has no data");
  if (data->kind != YamlNode::Kind::kSequence) {
    return Status::Error(name + " data must be a [ ... ] list");
  }
  if (data->items.size() != static_cast<size_t>(m.rows) * m.cols) {
    return Status::Error(name + " declares " + std::to_string(m.rows) + "x" +
                         std::to_string(m.cols) + " but has " + std::to_string(data->items.size()) +
                         " values");
  }
  for (size_t i = 0; i < data->items.size(); ++i) {
    const YamlNode& item = data->items[i];
    const std::string where =
        name + "(" + std::to_string(i / m.cols) + "," + std::to_string(i % m.cols) + ")";
    double v = 0.0;
    if (!item.IsScalar()) return Status::Error(name + " data must be a flat list of numbers");
    if (!ParseYamlNumber(item.scalar, &v)) {
      return Status::Error(where + " '" + item.scalar + "' is not a number");
    }
    if (!std::isfinite(v)) return Status::Error(where + " is not finite");
    // dt: f files hold 32-bit floats: read them as OpenCV would.
    m.data.push_back(dt == "f" ? static_cast<double>(static_cast<float>(v)) : v);
  }
  *matrix = std::move(m);
  return Status::Ok();
}

bool CouldChangeCameraModel(const std::string& key) {
  std::string k = Lower(key);
  // A reprojection error never changes the model.
  for (size_t at; (at = k.find("reprojection")) != std::string::npos;) k.erase(at, 12);
  static const char* kParts[] = {"model",      "distort", "fisheye", "omni",      "mirror",
                                 "intrinsic",  "camera",  "cam_",    "focal",     "principal",
                                 "coeff",      "rectif",  "project", "binning",   "shutter",
                                 "line_delay", "readout", "matrix",  "resolution"};
  for (const char* part : kParts) {
    if (k.find(part) != std::string::npos) return true;
  }
  static const std::set<std::string> kTokens = {
      "xi", "k1", "k2", "k3", "k4",   "k5",    "k6",   "p1",    "p2",   "s1",   "s2",  "s3", "s4",
      "fx", "fy", "cx", "cy", "fu",   "fv",    "pu",   "pv",    "mu",   "mv",   "u0",  "v0", "w",
      "k",  "d",  "kb", "ds", "eucm", "alpha", "beta", "gamma", "skew", "lens", "fov", "roi"};
  size_t start = 0;
  while (start <= k.size()) {
    size_t end = k.find_first_of("_-.", start);
    if (end == std::string::npos) end = k.size();
    if (kTokens.count(k.substr(start, end - start))) return true;
    start = end + 1;
  }
  return false;
}

Status CheckKeys(const YamlNode& map, const std::set<std::string>& understood,
                 const std::set<std::string>& informational, const std::string& where) {
  for (const auto& [key, value] : map.entries) {
    if (understood.count(key) || informational.count(key)) continue;
    if (CouldChangeCameraModel(key)) {
      return Status::Error("key '" + where + key +
                           "' could change the camera model but Kerf does not read it; remove "
                           "it if it does not apply (Kerf reads pinhole 4/5/8 and fisheye "
                           "Kannala-Brandt 4 coefficients: docs/core.md)");
    }
  }
  return Status::Ok();
}

}  // namespace kerf::calibration_internal
