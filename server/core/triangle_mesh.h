// An indexed triangle mesh in metres (beam frame unless said otherwise), and
// its file formats: PLY (ASCII and binary little-endian) and OBJ.
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "server/core/status.h"

namespace kerf {

struct TriangleMesh {
  std::vector<Eigen::Vector3d> vertices;
  // Counter-clockwise seen from outside: normals point out of the solid.
  std::vector<std::array<int, 3>> triangles;
};

enum class PlyEncoding { kAscii, kBinaryLittleEndian };

// Written atomically (temporary name, fsync, rename).
Status WritePly(const std::string& path, const TriangleMesh& mesh,
                PlyEncoding encoding = PlyEncoding::kBinaryLittleEndian);
Status WriteObj(const std::string& path, const TriangleMesh& mesh);
// Reads vertex x,y,z (float or double) and faces (triangulating polygons).
Status ReadPly(const std::string& path, TriangleMesh* mesh);
// The same from the file's bytes (archive entries); `name` starts errors.
Status ParsePly(const std::string& data, const std::string& name, TriangleMesh* mesh);

}  // namespace kerf
