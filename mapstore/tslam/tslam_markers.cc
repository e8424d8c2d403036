#include "mapstore/tslam/tslam_markers.h"

#include "server/core/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

namespace kerf {
namespace {

Status CheckTagSize(const std::string& path, double tag_size_m) {
  if (!(tag_size_m > 0.0) || !std::isfinite(tag_size_m)) {
    return Status::Error(path + ": tag size must be a positive number of metres, got " +
                         std::to_string(tag_size_m));
  }
  return Status::Ok();
}

// TSLAM's files are OpenCV-style YAML, but some wrap flow sequences onto
// lines that start at column 0, which OpenCV's own parser rejects
// ("Incorrect indentation", e.g. synthetic/synth_copy_mid_map.yml). So this is
// a small parser for exactly this format: top-level `key: value` lines, then a
// list of flow maps `- { id:N, corners:[ [x,y,z] x4 ] }` with any line breaks.
class MarkerListParser {
 public:
  MarkerListParser(const std::string& text, size_t pos, int line)
      : text_(text), pos_(pos), line_(line) {}

  // A generic flow value: a number or a nested list of values.
  struct Value {
    bool is_number = false;
    double number = 0.0;
    std::vector<Value> items;
  };

  bool AtEnd() {
    SkipSpace();
    return pos_ >= text_.size();
  }

  Status ParseMarker(size_t index, TslamMarker* marker, bool* has_id, Value* corners) {
    where_ = "aruco_bc_markers[" + std::to_string(index) + "]";
    SkipSpace();
    if (!Consume('-')) return Error("expected '- {' starting a marker");
    if (!Consume('{')) return Error("expected '{' starting a marker");
    *has_id = false;
    bool has_corners = false;
    while (true) {
      SkipSpace();
      if (Consume('}')) break;
      std::string key = ParseKey();
      if (key.empty()) return Error("expected a key or '}'");
      if (!Consume(':')) return Error("expected ':' after '" + key + "'");
      Value value;
      KERF_RETURN_IF_ERROR(ParseValue(&value, 0));
      if (key == "id") {
        if (!value.is_number || value.number != std::floor(value.number) ||
            std::abs(value.number) > 2e9) {
          return Error(".id: not an integer");
        }
        marker->id = static_cast<int>(value.number);
        *has_id = true;
      } else if (key == "corners") {
        *corners = std::move(value);
        has_corners = true;
      }  // other keys are ignored
      SkipSpace();
      if (Consume(',')) continue;
      if (Consume('}')) break;
      return Error("expected ',' or '}'");
    }
    if (!*has_id) return Error(".id: missing");
    if (!has_corners) return Error(" (id " + std::to_string(marker->id) + ").corners: missing");
    return Status::Ok();
  }

 private:
  Status Error(const std::string& what) const {
    return Status::Error(where_ + what + " (line " + std::to_string(line_) + ")");
  }

  void SkipSpace() {
    while (pos_ < text_.size()) {
      const char c = text_[pos_];
      if (c == '\n') {
        ++line_;
        ++pos_;
      } else if (c == ' ' || c == '\t' || c == '\r') {
        ++pos_;
      } else if (c == '#') {
        while (pos_ < text_.size() && text_[pos_] != '\n') ++pos_;
      } else {
        break;
      }
    }
  }

  bool Consume(char c) {
    SkipSpace();
    if (pos_ < text_.size() && text_[pos_] == c) {
      ++pos_;
      return true;
    }
    return false;
  }

  std::string ParseKey() {
    SkipSpace();
    size_t begin = pos_;
    while (pos_ < text_.size() &&
           (std::isalnum(static_cast<unsigned char>(text_[pos_])) || text_[pos_] == '_')) {
      ++pos_;
    }
    return text_.substr(begin, pos_ - begin);
  }

  Status ParseValue(Value* value, int depth) {
    if (depth > 8) return Error(": lists nested too deeply");
    SkipSpace();
    if (Consume('[')) {
      SkipSpace();
      if (Consume(']')) return Status::Ok();
      while (true) {
        Value item;
        KERF_RETURN_IF_ERROR(ParseValue(&item, depth + 1));
        value->items.push_back(std::move(item));
        if (Consume(',')) continue;
        if (Consume(']')) return Status::Ok();
        return Error(": expected ',' or ']' in a list");
      }
    }
    if (pos_ >= text_.size()) return Error(": unexpected end of file");
    const char* begin = text_.c_str() + pos_;
    char* end = nullptr;
    const double number = std::strtod(begin, &end);
    if (end == begin) return Error(": expected a number or a list");
    pos_ += static_cast<size_t>(end - begin);
    value->is_number = true;
    value->number = number;
    return Status::Ok();
  }

  const std::string& text_;
  size_t pos_;
  int line_;
  std::string where_;
};

constexpr double kMaxTslamExtentM = 1000.0;

Status CornersFromValue(const MarkerListParser::Value& value, const std::string& where,
                        double tag_size_m, TslamMarker* marker) {
  const std::string cwhere = where + ".corners";
  if (value.is_number || value.items.size() != 4) {
    return Status::Error(cwhere + ": expected a list of 4 corners");
  }
  for (int c = 0; c < 4; ++c) {
    const auto& corner = value.items[c];
    if (corner.is_number || corner.items.size() != 3) {
      return Status::Error(cwhere + "[" + std::to_string(c) + "]: expected [x, y, z]");
    }
    for (int k = 0; k < 3; ++k) {
      const auto& v = corner.items[k];
      if (!v.is_number || !std::isfinite(v.number)) {
        return Status::Error(cwhere + "[" + std::to_string(c) + "][" + std::to_string(k) +
                             "]: not a finite number");
      }
      // In units of the tag side: a workshop beam is a few hundred at most.
      if (std::abs(v.number) * tag_size_m > kMaxTslamExtentM) {
        return Status::Error(cwhere + "[" + std::to_string(c) + "][" + std::to_string(k) +
                             "]: " + std::to_string(v.number) + " tag sides is more than " +
                             std::to_string(int(kMaxTslamExtentM)) + " m from the origin");
      }
      marker->corners[c][k] = v.number * tag_size_m;
    }
  }
  return Status::Ok();
}

std::string Trim(const std::string& s) {
  size_t b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  size_t e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

}  // namespace

Status ReadTslamMarkers(const std::string& path, double tag_size_m, TslamMarkerMap* map) {
  KERF_RETURN_IF_ERROR(CheckTagSize(path, tag_size_m));
  if (!std::filesystem::is_regular_file(path)) return Status::Error(path + ": no such file");
  std::ifstream file(path, std::ios::binary);
  if (!file) return Status::Error(path + ": cannot open");
  std::stringstream buffer;
  buffer << file.rdbuf();
  const std::string text = buffer.str();

  TslamMarkerMap result;
  long long declared_count = -1;
  // Header: `key: value` lines at column 0 until `aruco_bc_markers:`.
  size_t pos = 0;
  int line_no = 0;
  bool found_list = false;
  while (pos < text.size()) {
    size_t eol = text.find('\n', pos);
    if (eol == std::string::npos) eol = text.size();
    const std::string line = text.substr(pos, eol - pos);
    pos = eol + 1;
    ++line_no;
    const std::string where = path + ": line " + std::to_string(line_no);
    if (line_no == 1 && line.rfind("%YAML", 0) != 0) {
      return Status::Error(path + ": not a TSLAM marker map (no %YAML header)");
    }
    const std::string t = Trim(line);
    if (t.empty() || t[0] == '%' || t[0] == '#' || t == "---") continue;
    const size_t colon = t.find(':');
    if (colon == std::string::npos) return Status::Error(where + ": expected 'key: value'");
    const std::string key = Trim(t.substr(0, colon));
    std::string value = Trim(t.substr(colon + 1));
    if (key == "aruco_bc_markers") {
      found_list = true;
      break;
    }
    try {
      if (key == "aruco_bc_dict") {
        if (value.size() >= 2 && value.front() == '"' && value.back() == '"') {
          value = value.substr(1, value.size() - 2);
        }
        result.dictionary = value;
      } else if (key == "aruco_bc_nmarkers") {
        declared_count = std::stoll(value);
      } else if (key == "aruco_bc_mInfoType") {
        result.info_type = std::stoi(value);
      }
    } catch (const std::exception&) {
      return Status::Error(where + ": " + key + ": not an integer: '" + value + "'");
    }
  }
  if (!found_list) return Status::Error(path + ": aruco_bc_markers: missing");
  if (result.info_type != 1) {
    return Status::Error(path + ": aruco_bc_mInfoType is " + std::to_string(result.info_type) +
                         ", only 1 (3D corners) is supported");
  }
  MarkerListParser parser(text, pos, line_no + 1);
  std::set<int> ids;
  for (size_t i = 0; !parser.AtEnd(); ++i) {
    TslamMarker marker;
    bool has_id = false;
    MarkerListParser::Value corners;
    Status status = parser.ParseMarker(i, &marker, &has_id, &corners);
    if (!status.ok()) return status.WithContext(path);
    const std::string where =
        "aruco_bc_markers[" + std::to_string(i) + "] (id " + std::to_string(marker.id) + ")";
    if (marker.id < 0) return Status::Error(path + ": " + where + ": negative marker id");
    status = CornersFromValue(corners, where, tag_size_m, &marker);
    if (!status.ok()) return status.WithContext(path);
    if (!ids.insert(marker.id).second) {
      return Status::Error(path + ": aruco_bc_markers[" + std::to_string(i) + "]: duplicate id " +
                           std::to_string(marker.id));
    }
    result.markers.push_back(marker);
  }
  if (result.markers.empty()) return Status::Error(path + ": aruco_bc_markers: empty list");
  if (declared_count >= 0 && declared_count != static_cast<long long>(result.markers.size())) {
    return Status::Error(path + ": aruco_bc_nmarkers says " + std::to_string(declared_count) +
                         " but the list has " + std::to_string(result.markers.size()) + " markers");
  }
  *map = std::move(result);
  return Status::Ok();
}

Status ReadTslamMarkers(const std::string& path, double tag_size_m,
                        std::vector<TslamMarker>* markers) {
  TslamMarkerMap map;
  KERF_RETURN_IF_ERROR(ReadTslamMarkers(path, tag_size_m, &map));
  *markers = std::move(map.markers);
  return Status::Ok();
}

Status WriteTslamMarkers(const std::string& path, const TslamMarkerMap& map, double tag_size_m) {
  KERF_RETURN_IF_ERROR(CheckTagSize(path, tag_size_m));
  std::string out = "%YAML:1.0\n---\n";
  out += "aruco_bc_dict: \"" + map.dictionary + "\"\n";
  out += "aruco_bc_nmarkers: " + std::to_string(map.markers.size()) + "\n";
  out += "aruco_bc_mInfoType: 1\n";
  out += "aruco_bc_markers:\n";
  char buf[96];
  for (size_t i = 0; i < map.markers.size(); ++i) {
    const TslamMarker& m = map.markers[i];
    out += "   - { id:" + std::to_string(m.id) + ", corners:[ ";
    for (int c = 0; c < 4; ++c) {
      const Eigen::Vector3d v = m.corners[c] / tag_size_m;
      if (!v.allFinite()) {
        return Status::Error(path + ": marker " + std::to_string(i) + " (id " +
                             std::to_string(m.id) + ") has a non-finite corner");
      }
      // %.17g round-trips a double exactly.
      std::snprintf(buf, sizeof(buf), "[ %.17g, %.17g, %.17g ]", v.x(), v.y(), v.z());
      out += buf;
      out += c < 3 ? ", " : " ";
    }
    out += "] }\n";
  }
  return WriteFileAtomically(path, out);
}

Status WriteTslamMarkers(const std::string& path, const std::vector<TslamMarker>& markers,
                         double tag_size_m) {
  TslamMarkerMap map;
  map.markers = markers;
  return WriteTslamMarkers(path, map, tag_size_m);
}

std::vector<MapMarker> ToMapMarkers(const std::vector<TslamMarker>& markers, double tag_size_m) {
  const double h = tag_size_m / 2.0;
  Eigen::Matrix<double, 3, 4> model;
  model << -h, h, h, -h,  //
      h, h, -h, -h,       //
      0, 0, 0, 0;
  std::vector<MapMarker> out;
  out.reserve(markers.size());
  for (const TslamMarker& m : markers) {
    Eigen::Matrix<double, 3, 4> measured;
    for (int c = 0; c < 4; ++c) measured.col(c) = m.corners[c];
    MapMarker mm;
    mm.id = m.id;
    mm.corners = m.corners;
    mm.T_beam_marker.matrix() = Eigen::umeyama(model, measured, /*with_scaling=*/false);
    out.push_back(mm);
  }
  return out;
}

std::vector<TslamMarker> FromMapMarkers(const std::vector<MapMarker>& markers) {
  std::vector<TslamMarker> out;
  out.reserve(markers.size());
  for (const MapMarker& m : markers) out.push_back(TslamMarker{m.id, m.corners});
  return out;
}

}  // namespace kerf
