#pragma once
// Surfel splats (thesis 7.1, point-based rendering): each surface particle drawn as a small
// disc in the plane normal to its surface normal, so that together they close the body's
// surface without an iso-surface. No GL in here.
#include <vector>

#include "lit_mesh.hpp"
#include "sphcut/core/types.hpp"

namespace sphcut::viewer {

// A disc of `radius` with `segments` sides about every particle whose normal is non-zero
// (frame normals are zero inside the body and for ghosts), lit by that normal.
LitMesh surfel_splats(const std::vector<Vec3>& positions, const std::vector<Vec3>& normals,
                      float radius, int segments = 12);

}  // namespace sphcut::viewer
