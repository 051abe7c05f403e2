#pragma once
// The lattice coordinates whose points may lie within a box of space: what the cutting's
// searches visit instead of the whole body.
#include <algorithm>
#include <cmath>

#include "sphcut/core/body.hpp"

namespace sphcut {

struct LatticeBox {
  Int3 first, last;  // inclusive; empty along an axis where first > last
};

// The coordinates c of `lat` (ghost layers included) whose points position_of(c) may lie
// within [lo - margin, hi + margin]: every such point is inside, with one lattice step more
// each way for round-off.
inline LatticeBox lattice_box_of(const Lattice& lat, const Vec3& lo, const Vec3& hi, Real margin) {
  const Int3 dims = lat.dims();
  LatticeBox box;
  for (int a = 0; a < 3; ++a) {
    // position_of(c) = origin + dx (c + 1/2).
    const auto coord = [&](Real x) { return (x - lat.body.origin[a]) / lat.body.spacing - 0.5; };
    const Real from = std::floor(coord(lo[a] - margin)) - 1,
               to = std::ceil(coord(hi[a] + margin)) + 1;
    const Real lowest = static_cast<Real>(-lat.layers);
    const Real highest = static_cast<Real>(dims[a] - lat.layers - 1);
    box.first[a] = static_cast<Index>(std::clamp(from, lowest, highest + 1));
    box.last[a] = static_cast<Index>(std::clamp(to, lowest - 1, highest));
  }
  return box;
}

}  // namespace sphcut
