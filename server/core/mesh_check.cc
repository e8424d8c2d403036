#include "server/core/mesh_check.h"

#include <string>

namespace kerf {

Status ValidateBeamMesh(const TriangleMesh& mesh) {
  if (mesh.vertices.size() < 4 || mesh.triangles.size() < 4) {
    return Status::Error("mesh of " + std::to_string(mesh.vertices.size()) + " vertices and " +
                         std::to_string(mesh.triangles.size()) +
                         " triangles is no beam (a closed solid needs at least 4 of each)");
  }
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    const Eigen::Vector3d& v = mesh.vertices[i];
    if (!v.allFinite() || v.cwiseAbs().maxCoeff() > kMaxBeamMeshExtent) {
      return Status::Error("mesh vertex " + std::to_string(i) + " is not finite or more than " +
                           std::to_string(int(kMaxBeamMeshExtent)) + " m from the origin");
    }
  }
  const int n = static_cast<int>(mesh.vertices.size());
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    const std::array<int, 3>& tri = mesh.triangles[t];
    for (int k = 0; k < 3; ++k) {
      if (tri[k] < 0 || tri[k] >= n) {
        return Status::Error("mesh triangle " + std::to_string(t) + " refers to vertex " +
                             std::to_string(tri[k]) + " of " + std::to_string(n));
      }
    }
    if (tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2]) {
      return Status::Error("mesh triangle " + std::to_string(t) + " repeats a vertex");
    }
  }
  return Status::Ok();
}

}  // namespace kerf
