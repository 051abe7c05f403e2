#pragma once
// A box-shaped body sampled on a regular lattice, with ghost layers around it
// (DESIGN.md section 1: particles at cell centres, the surface half a spacing outside).
#include <vector>

#include "sphcut/core/types.hpp"

namespace sphcut {

struct BoxBody {
  Vec3 origin = Vec3::Zero();  // lower corner of the body's surface
  Int3 counts = {9, 9, 9};     // material particles along x, y, z
  Real spacing = 1.0;          // lattice spacing dx

  Vec3 extent() const;  // counts * spacing
};

// Throws std::invalid_argument on non-positive counts or spacing.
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
  bool is_material(const Int3& coord) const;
};

}  // namespace sphcut
