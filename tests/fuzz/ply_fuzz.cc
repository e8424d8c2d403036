// PLY meshes (server/core/triangle_mesh.h) and the beam-mesh check.
#include "server/core/mesh_check.h"
#include "server/core/triangle_mesh.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  kerf::TriangleMesh mesh;
  if (!kerf::ParsePly(kerf::fuzz::Bytes(data, size), "input.ply", &mesh).ok()) return 0;
  const int n = static_cast<int>(mesh.vertices.size());
  for (const auto& t : mesh.triangles) {
    for (int v : t) KERF_FUZZ_CHECK(v >= 0 && v < n, "triangle refers to a missing vertex");
  }
  for (const auto& v : mesh.vertices) KERF_FUZZ_CHECK(v.allFinite(), "non-finite vertex");
  (void)kerf::ValidateBeamMesh(mesh);
  return 0;
}
