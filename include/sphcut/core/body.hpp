#pragma once
// A body sampled on a regular lattice, with ghost layers around it (DESIGN.md section 1:
// particles at cell centres, the surface half a spacing outside). The body is a box, or the
// points of a box that lie inside a shape (a mesh, docs/shapes.md): `inside` flags them.
#include <array>
#include <vector>

#include "sphcut/core/types.hpp"

namespace sphcut {

struct BoxBody {
  Vec3 origin = Vec3::Zero();  // lower corner of the body's surface
  Int3 counts = {9, 9, 9};     // material particles along x, y, z
  Real spacing = 1.0;          // lattice spacing dx
  // (counts[0] * counts[1] * counts[2], x fastest) 1: the point is material. Empty: every
  // point of the box is (a box body). A shaped body has no box faces (all stress-free).
  std::vector<std::uint8_t> inside;
  // The triangles (corners wound outward) of the mesh a shaped body was sampled from: the
  // strong-form ghost rules take their surface normal from the nearest one
  // (ghost_rules.hpp, mesh_normal). Empty: the normal is estimated from the lattice.
  std::vector<std::array<Vec3, 3>> surface;

  Vec3 extent() const;  // counts * spacing
};

// Throws std::invalid_argument on non-positive counts or spacing, or `inside` of the wrong
// size or without any material point.
void validate(const BoxBody& body);

// Number of ghost layers the kernel support needs: ceil(2.5 h / dx).
Index ghost_layers_for(Real smoothing_ratio);

// The lattice of a box plus its ghost layers. Lattice coordinates run from -layers to
// counts + layers - 1 along each axis; 0 .. counts - 1 are material.
struct Lattice {
  BoxBody body;
  Index layers = 2;

  Int3 dims() const;             // counts + 2 layers
  Index particle_count() const;  // product of dims
  Index index_of(const Int3& coord) const;
  Int3 coord_of(Index particle) const;
  Vec3 position_of(const Int3& coord) const;
  bool is_material(const Int3& coord) const;  // inside the box, and flagged when shaped
  bool in_box(const Int3& coord) const;       // 0 <= coord < counts
  bool shaped() const { return !body.inside.empty(); }
};

}  // namespace sphcut
