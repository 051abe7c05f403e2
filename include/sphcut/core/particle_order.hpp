#pragma once
// Particles renumbered for locality (issue 8, docs/performance.md "Morton order"): the
// explicit system of a linear model (its compiled operator and a state) in another
// particle order, every particle-indexed array permuted the same way. The model itself
// keeps the lattice order: its lattice arithmetic, cuts and surfaces rely on it, and so
// does the shared stencil (a row's column offsets are the same for every interior row in
// lattice order only). The reordered operator therefore carries no stencil: every row
// streams its own blocks, in their order, as the reference path does, and gives the same
// bits (tests/core/particle_order_test.cpp).
#include <vector>

#include "sphcut/core/compiled_operator.hpp"
#include "sphcut/core/integrator.hpp"
#include "sphcut/core/state.hpp"
#include "sphcut/core/types.hpp"

namespace sphcut {

struct Lattice;
struct Model;

// A permutation of the particles: new index of each old one, and back.
struct ParticleOrder {
  std::vector<Index> new_of_old;  // (particles)
  std::vector<Index> old_of_new;  // (particles)
};

// The lattice's own order (the identity).
ParticleOrder lattice_order(Index particles);

// Z-order (Morton) of the lattice coordinates, ghost layers included: particles sorted
// by the interleaved bits of their x, y and z lattice coordinates, so that most of a
// particle's neighbours are within a few hundred indices of it in every direction rather
// than a plane (dims x * dims y) apart along z.
ParticleOrder morton_order(const Lattice& lattice);

// The linear model's explicit system in `order`: K and c with rows and columns renamed,
// the rows in increasing new index, each row's entries in their order. No stencil.
struct ReorderedSystem {
  ParticleOrder order;
  CompiledOperator op;
  Real relaxation_time = 0;  // T of w = d + T u
};

// Throws std::invalid_argument for a nonlinear material model (its forces are not the
// compiled operator) or an order that is not a permutation of the model's particles.
ReorderedSystem reorder_system(const Model& model, ParticleOrder order);

// values[old] moved to index new (to_new_order) and back (to_old_order). Throws
// std::invalid_argument when values does not have one entry per particle of the order.
std::vector<Vec3> to_new_order(const std::vector<Vec3>& values, const ParticleOrder& order);
std::vector<Vec3> to_old_order(const std::vector<Vec3>& values, const ParticleOrder& order);

// The state's per-particle arrays moved the same way; time, step count, history and
// whether the acceleration is valid carried over; the solver scratch and the float copy
// of the operator left empty (step rebuilds the copy).
State to_new_order(const State& state, const ParticleOrder& order);
State to_old_order(const State& state, const ParticleOrder& order);

// One explicit step of the reordered system (step_linear on its operator). Throws
// std::invalid_argument for an implicit integrator.
void step(const ReorderedSystem& system, State& state, Real dt, const IntegratorSettings& settings);

}  // namespace sphcut
