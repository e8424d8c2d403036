#include "server/core/triangle_mesh.h"

#include "server/core/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <bit>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

namespace kerf {
namespace {

static_assert(std::endian::native == std::endian::little, "binary PLY I/O assumes little-endian");

Status CheckMesh(const std::string& path, const TriangleMesh& mesh) {
  const int n = static_cast<int>(mesh.vertices.size());
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    if (!mesh.vertices[i].allFinite()) {
      return Status::Error(path + ": vertex " + std::to_string(i) + " is not finite");
    }
  }
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    for (int k = 0; k < 3; ++k) {
      if (mesh.triangles[t][k] < 0 || mesh.triangles[t][k] >= n) {
        return Status::Error(path + ": triangle " + std::to_string(t) + " refers to vertex " +
                             std::to_string(mesh.triangles[t][k]) + " of " + std::to_string(n));
      }
    }
  }
  return Status::Ok();
}

template <typename T>
void AppendBinary(std::string* out, T value) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  out->append(bytes, sizeof(T));
}

// --- PLY reading -----------------------------------------------------------

enum class PlyType { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64, kBad };

PlyType ParsePlyType(const std::string& name) {
  if (name == "char" || name == "int8") return PlyType::kInt8;
  if (name == "uchar" || name == "uint8") return PlyType::kUint8;
  if (name == "short" || name == "int16") return PlyType::kInt16;
  if (name == "ushort" || name == "uint16") return PlyType::kUint16;
  if (name == "int" || name == "int32") return PlyType::kInt32;
  if (name == "uint" || name == "uint32") return PlyType::kUint32;
  if (name == "float" || name == "float32") return PlyType::kFloat32;
  if (name == "double" || name == "float64") return PlyType::kFloat64;
  return PlyType::kBad;
}

size_t PlyTypeSize(PlyType t) {
  switch (t) {
    case PlyType::kInt8:
    case PlyType::kUint8:
      return 1;
    case PlyType::kInt16:
    case PlyType::kUint16:
      return 2;
    case PlyType::kInt32:
    case PlyType::kUint32:
    case PlyType::kFloat32:
      return 4;
    case PlyType::kFloat64:
      return 8;
    case PlyType::kBad:
      break;
  }
  return 0;
}

struct PlyProperty {
  std::string name;
  bool is_list = false;
  PlyType count_type = PlyType::kBad;  // lists only
  PlyType type = PlyType::kBad;
};

struct PlyElement {
  std::string name;
  size_t count = 0;
  std::vector<PlyProperty> properties;
};

enum class PlyFormat { kAscii, kBinaryLittle, kBinaryBig };

// Reads values from the body, ASCII tokens or binary in either byte order.
class PlyReader {
 public:
  PlyReader(const std::string& data, size_t pos, PlyFormat format)
      : data_(data), pos_(pos), format_(format) {}

  bool Read(PlyType type, double* value) {
    if (format_ == PlyFormat::kAscii) return ReadAscii(value);
    const size_t size = PlyTypeSize(type);
    if (pos_ + size > data_.size()) return false;
    unsigned char bytes[8];
    std::memcpy(bytes, data_.data() + pos_, size);
    pos_ += size;
    if (format_ == PlyFormat::kBinaryBig) {
      for (size_t i = 0; i < size / 2; ++i) std::swap(bytes[i], bytes[size - 1 - i]);
    }
    switch (type) {
      case PlyType::kInt8:
        *value = static_cast<int8_t>(bytes[0]);
        break;
      case PlyType::kUint8:
        *value = bytes[0];
        break;
      case PlyType::kInt16:
        *value = Cast<int16_t>(bytes);
        break;
      case PlyType::kUint16:
        *value = Cast<uint16_t>(bytes);
        break;
      case PlyType::kInt32:
        *value = Cast<int32_t>(bytes);
        break;
      case PlyType::kUint32:
        *value = Cast<uint32_t>(bytes);
        break;
      case PlyType::kFloat32:
        *value = Cast<float>(bytes);
        break;
      case PlyType::kFloat64:
        *value = Cast<double>(bytes);
        break;
      case PlyType::kBad:
        return false;
    }
    return true;
  }

  size_t remaining() const { return pos_ < data_.size() ? data_.size() - pos_ : 0; }

 private:
  template <typename T>
  static T Cast(const unsigned char* bytes) {
    T v;
    std::memcpy(&v, bytes, sizeof(T));
    return v;
  }

  bool ReadAscii(double* value) {
    while (pos_ < data_.size() && std::isspace(static_cast<unsigned char>(data_[pos_]))) ++pos_;
    if (pos_ >= data_.size()) return false;
    const char* begin = data_.c_str() + pos_;
    char* end = nullptr;
    *value = std::strtod(begin, &end);
    if (end == begin) return false;
    pos_ += static_cast<size_t>(end - begin);
    return true;
  }

  const std::string& data_;
  size_t pos_;
  PlyFormat format_;
};

}  // namespace

Status WritePly(const std::string& path, const TriangleMesh& mesh, PlyEncoding encoding) {
  KERF_RETURN_IF_ERROR(CheckMesh(path, mesh));
  const bool ascii = encoding == PlyEncoding::kAscii;
  std::string out = "ply\n";
  out += ascii ? "format ascii 1.0\n" : "format binary_little_endian 1.0\n";
  out += "comment Kerf triangle mesh, metres\n";
  out += "element vertex " + std::to_string(mesh.vertices.size()) + "\n";
  out += "property double x\nproperty double y\nproperty double z\n";
  out += "element face " + std::to_string(mesh.triangles.size()) + "\n";
  out += "property list uchar int vertex_indices\n";
  out += "end_header\n";
  if (ascii) {
    char buf[128];
    for (const Eigen::Vector3d& v : mesh.vertices) {
      std::snprintf(buf, sizeof(buf), "%.17g %.17g %.17g\n", v.x(), v.y(), v.z());
      out += buf;
    }
    for (const auto& t : mesh.triangles) {
      std::snprintf(buf, sizeof(buf), "3 %d %d %d\n", t[0], t[1], t[2]);
      out += buf;
    }
  } else {
    out.reserve(out.size() + mesh.vertices.size() * 24 + mesh.triangles.size() * 13);
    for (const Eigen::Vector3d& v : mesh.vertices) {
      for (int k = 0; k < 3; ++k) AppendBinary<double>(&out, v[k]);
    }
    for (const auto& t : mesh.triangles) {
      AppendBinary<uint8_t>(&out, 3);
      for (int k = 0; k < 3; ++k) AppendBinary<int32_t>(&out, t[k]);
    }
  }
  return WriteFileAtomically(path, out);
}

Status WriteObj(const std::string& path, const TriangleMesh& mesh) {
  KERF_RETURN_IF_ERROR(CheckMesh(path, mesh));
  std::string out = "# Kerf triangle mesh, metres\n";
  char buf[128];
  for (const Eigen::Vector3d& v : mesh.vertices) {
    std::snprintf(buf, sizeof(buf), "v %.17g %.17g %.17g\n", v.x(), v.y(), v.z());
    out += buf;
  }
  for (const auto& t : mesh.triangles) {  // OBJ indices are 1-based
    std::snprintf(buf, sizeof(buf), "f %d %d %d\n", t[0] + 1, t[1] + 1, t[2] + 1);
    out += buf;
  }
  return WriteFileAtomically(path, out);
}

Status ReadPly(const std::string& path, TriangleMesh* mesh) {
  std::ifstream file(path, std::ios::binary);
  if (!file) return Status::Error(path + ": cannot open");
  std::stringstream buffer;
  buffer << file.rdbuf();
  return ParsePly(buffer.str(), path, mesh);
}

Status ParsePly(const std::string& data, const std::string& path, TriangleMesh* mesh) {
  // Header: lines up to "end_header".
  size_t pos = 0;
  auto next_line = [&](std::string* line) {
    if (pos >= data.size()) return false;
    size_t end = data.find('\n', pos);
    if (end == std::string::npos) end = data.size();
    *line = data.substr(pos, end - pos);
    if (!line->empty() && line->back() == '\r') line->pop_back();
    pos = end + 1;
    return true;
  };
  std::string line;
  if (!next_line(&line) || line != "ply") return Status::Error(path + ": not a PLY file");
  PlyFormat format = PlyFormat::kAscii;
  bool have_format = false;
  std::vector<PlyElement> elements;
  bool ended = false;
  int line_no = 1;
  while (next_line(&line)) {
    ++line_no;
    std::istringstream in(line);
    std::string word;
    in >> word;
    const std::string where = path + ": header line " + std::to_string(line_no);
    if (word == "format") {
      std::string name;
      in >> name;
      if (name == "ascii")
        format = PlyFormat::kAscii;
      else if (name == "binary_little_endian")
        format = PlyFormat::kBinaryLittle;
      else if (name == "binary_big_endian")
        format = PlyFormat::kBinaryBig;
      else
        return Status::Error(where + ": unknown format '" + name + "'");
      have_format = true;
    } else if (word == "element") {
      PlyElement e;
      long long count = -1;
      in >> e.name >> count;
      if (e.name.empty() || count < 0) return Status::Error(where + ": bad element line");
      e.count = static_cast<size_t>(count);
      elements.push_back(e);
    } else if (word == "property") {
      if (elements.empty()) return Status::Error(where + ": property before any element");
      PlyProperty p;
      std::string type;
      in >> type;
      if (type == "list") {
        std::string count_type, item_type;
        in >> count_type >> item_type >> p.name;
        p.is_list = true;
        p.count_type = ParsePlyType(count_type);
        p.type = ParsePlyType(item_type);
        if (p.count_type == PlyType::kBad || p.count_type == PlyType::kFloat32 ||
            p.count_type == PlyType::kFloat64 || p.type == PlyType::kBad) {
          return Status::Error(where + ": bad list property types");
        }
      } else {
        p.type = ParsePlyType(type);
        in >> p.name;
        if (p.type == PlyType::kBad) {
          return Status::Error(where + ": unknown property type '" + type + "'");
        }
      }
      elements.back().properties.push_back(p);
    } else if (word == "end_header") {
      ended = true;
      break;
    } else if (word == "comment" || word == "obj_info" || word.empty()) {
      continue;
    } else {
      return Status::Error(where + ": unexpected '" + word + "'");
    }
  }
  if (!have_format) return Status::Error(path + ": header has no format line");
  if (!ended) return Status::Error(path + ": header has no end_header");

  TriangleMesh result;
  PlyReader reader(data, pos, format);
  // Every element needs at least one byte (binary) or one token (ASCII) per
  // item, so counts larger than the file are rejected before allocating.
  for (const PlyElement& e : elements) {
    const std::string where = path + ": element " + e.name;
    if (e.count > reader.remaining()) {
      return Status::Error(where + ": count " + std::to_string(e.count) +
                           " larger than the file allows");
    }
    const bool is_vertex = e.name == "vertex";
    const bool is_face = e.name == "face";
    int ix = -1, iy = -1, iz = -1, iface = -1;
    for (size_t k = 0; k < e.properties.size(); ++k) {
      const PlyProperty& p = e.properties[k];
      if (is_vertex && !p.is_list) {
        if (p.name == "x") ix = static_cast<int>(k);
        if (p.name == "y") iy = static_cast<int>(k);
        if (p.name == "z") iz = static_cast<int>(k);
      }
      if (is_face && p.is_list && (p.name == "vertex_indices" || p.name == "vertex_index")) {
        iface = static_cast<int>(k);
      }
    }
    if (is_vertex && (ix < 0 || iy < 0 || iz < 0)) {
      return Status::Error(where + ": needs properties x, y and z");
    }
    if (is_face && iface < 0) return Status::Error(where + ": needs a vertex_indices list");
    if (is_vertex) result.vertices.reserve(e.count);
    std::vector<int> polygon;
    for (size_t i = 0; i < e.count; ++i) {
      Eigen::Vector3d v = Eigen::Vector3d::Zero();
      for (size_t k = 0; k < e.properties.size(); ++k) {
        const PlyProperty& p = e.properties[k];
        double value = 0.0;
        if (p.is_list) {
          double count = 0.0;
          if (!reader.Read(p.count_type, &count) || count < 0 || count > 1e6) {
            return Status::Error(where + " " + std::to_string(i) + ": bad list length");
          }
          polygon.clear();
          for (int j = 0; j < static_cast<int>(count); ++j) {
            if (!reader.Read(p.type, &value)) {
              return Status::Error(where + " " + std::to_string(i) + ": truncated list");
            }
            if (!(value >= 0.0 && value < 2147483647.0)) {
              return Status::Error(where + " " + std::to_string(i) + ": bad vertex index");
            }
            polygon.push_back(static_cast<int>(value));
          }
          if (static_cast<int>(k) == iface) {
            if (polygon.size() < 3) {
              return Status::Error(where + " " + std::to_string(i) +
                                   ": face with fewer than 3 vertices");
            }
            // Fan triangulation keeps the polygon's orientation.
            for (size_t j = 1; j + 1 < polygon.size(); ++j) {
              result.triangles.push_back({polygon[0], polygon[j], polygon[j + 1]});
            }
          }
        } else {
          if (!reader.Read(p.type, &value)) {
            return Status::Error(where + " " + std::to_string(i) + ": truncated or not a number");
          }
          if (static_cast<int>(k) == ix) v.x() = value;
          if (static_cast<int>(k) == iy) v.y() = value;
          if (static_cast<int>(k) == iz) v.z() = value;
        }
      }
      if (is_vertex) {
        if (!v.allFinite()) {
          return Status::Error(where + " " + std::to_string(i) + ": coordinate not finite");
        }
        result.vertices.push_back(v);
      }
    }
  }
  const int n = static_cast<int>(result.vertices.size());
  for (size_t t = 0; t < result.triangles.size(); ++t) {
    for (int k = 0; k < 3; ++k) {
      if (result.triangles[t][k] < 0 || result.triangles[t][k] >= n) {
        return Status::Error(path + ": face triangle " + std::to_string(t) + " refers to vertex " +
                             std::to_string(result.triangles[t][k]) + " but there are " +
                             std::to_string(n));
      }
    }
  }
  *mesh = std::move(result);
  return Status::Ok();
}

}  // namespace kerf
