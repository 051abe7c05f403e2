#pragma once
// Quantities a run reports: energies, extreme displacement, finiteness.
#include <optional>

#include "sphcut/core/types.hpp"

namespace sphcut {

struct Model;
struct State;

Real kinetic_energy(const Model& model, const State& state);
// Sum over material particles of V (mu eps:eps + lambda/2 tr(eps)^2), with the strain
// from the corrected gradient of the displacement (ghost rules included). For a nonlinear
// material model its energy instead (nonlinear_elastic_energy, docs/nonlinear.md).
Real elastic_energy(const Model& model, const State& state);
Real max_displacement(const Model& model, const State& state);
// Displacement gradient at a material particle (corrected SPH gradient, ghosts included).
Mat3 displacement_gradient(const Model& model, const std::vector<Vec3>& w, Index particle);

// First material particle with a non-finite displacement, velocity or acceleration.
std::optional<Index> first_non_finite(const Model& model, const State& state);

// First material particle displaced by more than `bound`: a linear model whose particles
// move by many body sizes has blown up, even before the numbers overflow.
std::optional<Index> first_runaway(const Model& model, const State& state, Real bound);

}  // namespace sphcut
