#pragma once
// Normals of the body's surface estimated from the particles alone, for point-based
// rendering (surfel splats, thesis 7.1): no iso-surface is extracted.
#include <vector>

#include "sphcut/core/types.hpp"

namespace sphcut {

struct Model;

// The fraction of a particle's kernel-weighted neighbour distances, sum_b W |x_a - x_b|,
// that |sum_b W (x_a - x_b)| must reach for the particle to count as a surface particle:
// 0 inside a regular lattice (the neighbours cancel), 0.22 on a face of the undeformed
// lattice with smoothing ratio 0.75, more at edges and corners (measured in the test).
constexpr Real surfel_surface_fraction = 0.1;

// For each particle with state, the outward unit normal of the surface it lies on, on the
// positions `positions` (one per particle, e.g. current_positions): the direction of
// sum_b W(|x_a - x_b|) (x_a - x_b) over its neighbour pairs whose partner has state and
// which no cut has severed, i.e. away from the particles it interacts with (minus the
// gradient of the smoothed particle indicator). A cut's two faces thus get opposite normals.
// Zero for interior particles (below surfel_surface_fraction) and for ghosts.
std::vector<Vec3> surfel_normals(const Model& model, const std::vector<Vec3>& positions);

}  // namespace sphcut
