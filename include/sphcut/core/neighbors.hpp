#pragma once
// Fixed-radius neighbour search with cell lists on reference positions (thesis 2.2.2).
#include <vector>

#include "sphcut/core/types.hpp"

namespace sphcut {

// Neighbour lists in CSR form: the neighbours of particle i are
// neighbors[offsets[i] .. offsets[i+1]), sorted by index, without i itself.
struct NeighborList {
  std::vector<Index> offsets;    // (n + 1)
  std::vector<Index> neighbors;  // (total pairs)
};

// All j != i with |x_i - x_j| < radius, for the particles where `wanted[i]` is true
// (the other rows are empty). Cells of edge `radius`, so 27 cells hold every candidate.
NeighborList find_neighbors(const std::vector<Vec3>& positions, Real radius,
                            const std::vector<bool>& wanted);

}  // namespace sphcut
