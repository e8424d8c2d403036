// What a beam mesh must be before it is stored as a version's mesh or
// published: the store, `kerf maps add --mesh` and kerfd's mapping finish
// all go through MapStore::AddVersion, which calls this. A PLY with zero
// vertices parses (the format allows it) but is no beam: it used to be stored
// as a version's mesh and published to the clients.
#pragma once

#include "server/core/status.h"
#include "server/core/triangle_mesh.h"

namespace kerf {

// At least 4 vertices and 4 triangles (a tetrahedron), every coordinate
// finite and within kMaxBeamMeshExtent of the origin, every triangle of three
// distinct existing vertices. Errors name the element ("triangle 12 ...").
inline constexpr double kMaxBeamMeshExtent = 1000.0;  // metres
Status ValidateBeamMesh(const TriangleMesh& mesh);

}  // namespace kerf
