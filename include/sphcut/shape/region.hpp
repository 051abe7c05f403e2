#pragma once
// Regions of space that select particles by their reference position (clamps, docs/shapes.md):
// a box, a sphere, a half-space or the inside of a closed mesh.
#include <string>
#include <variant>
#include <vector>

#include "sphcut/core/types.hpp"
#include "sphcut/surface/triangle_mesh.hpp"

namespace sphcut {

struct Model;

struct BoxRegion {
  Vec3 min = Vec3::Zero(), max = Vec3::Zero();  // closed: min <= xi <= max
};
struct SphereRegion {
  Vec3 centre = Vec3::Zero();
  Real radius = 0;  // closed: |xi - centre| <= radius
};
struct HalfSpaceRegion {
  Vec3 point = Vec3::Zero();
  Vec3 normal = Vec3::UnitZ();  // the region is (xi - point) . normal <= 0 (behind the plane)
};
struct MeshRegion {
  TriangleMesh mesh;  // inside: winding number >= 1/2 (mesh_body.hpp's checks)
  std::string name;   // for messages
};
using Region = std::variant<BoxRegion, SphereRegion, HalfSpaceRegion, MeshRegion>;

// Throws std::invalid_argument naming `field`: values not finite, min > max, radius <= 0,
// a zero normal, or a broken mesh (inside_flags' messages).
void validate(const Region& region, const std::string& field);

// The particles with state whose reference position lies in the region, increasing.
std::vector<Index> particles_in(const Region& region, const Model& model);

}  // namespace sphcut
