#pragma once
// An indexed triangle mesh with shared vertices: the organ surface.
#include <array>
#include <vector>

#include "sphcut/core/types.hpp"

namespace sphcut {

// Triangles are counter-clockwise seen from outside (their right-hand normal points
// outward, towards lower density); normals are unit vertex normals, outward.
struct TriangleMesh {
  std::vector<Vec3> vertices;                  // (vertices)
  std::vector<Vec3> normals;                   // (vertices)
  std::vector<std::array<Index, 3>> triangles;  // (triangles) vertex indices
};

}  // namespace sphcut
