#pragma once
// Implicit time integration on the compiled operator a = K (d + T u) + c (docs/implicit.md).
// Both schemes solve one linear system (I - beta K) x = b per step (krylov_solver.hpp),
// warm-started from the previous step's increment, and are unconditionally stable on the
// symmetric negative semi-definite (variational) operator:
//
// Backward Euler (first order, L-stable):
//   u1 = u0 + dt a1,  d1 = d0 + dt u1,  a1 = K (d1 + T u1) + c
//   => (I - dt (dt + T) K) (u1 - u0) = dt [K (d0 + (dt + T) u0) + c]
// To leading order its numerical damping acts like extra Kelvin-Voigt relaxation time dt.
//
// Newmark average acceleration (beta = 1/4, gamma = 1/2; the trapezoidal rule, second
// order, A-stable, no numerical damping):
//   d1 = d0 + dt u0 + dt^2/4 (a0 + a1),  u1 = u0 + dt/2 (a0 + a1),  a1 = K (d1 + T u1) + c
//   => (I - (dt^2/4 + T dt/2) K) (a1 - a0) = K (d0 + (dt + T) u0 + (dt^2/2 + T dt) a0) + c - a0
// Undamped, it conserves the discrete energy 1/2 |u|^2 - 1/2 d.K d - c.d exactly (up to the
// solver's tolerance); with damping, each step removes exactly the Kelvin-Voigt work at the
// mid-step velocity.
//
// Neither needs history beyond a(t) and a(t - dt), which State (and a checkpoint) holds:
// the warm start is dt a(t) (backward Euler) and a(t) - a(t - dt) (Newmark, when the
// history is valid), so a resumed run repeats the solves to the bit.
#include <vector>

#include "sphcut/core/integrator.hpp"
#include "sphcut/core/types.hpp"

namespace sphcut {

struct Clamp;
struct ClampWorkspace;
struct Model;
struct State;

// The beta of the step's system (I - beta K) for an implicit kind.
Real implicit_system_beta(IntegratorKind kind, Real dt, Real relaxation_time);

// One implicit step (settings.kind must be implicit); the solve's report goes to
// state.solve. A cut (mark_topology_change) is picked up at once: a(t) is recomputed with
// the new operator, whose symmetry is measured again, and the preconditioner is rebuilt.
void implicit_step(const Model& model, State& state, Real dt, const IntegratorSettings& settings);

// The same with clamps (step_with_clamps calls it; `workspace` built there): the clamped
// rows are eliminated, their d and u of t + dt entering the right-hand side as Dirichlet
// values, so the solve is (I - beta K_ff) x_f = b_f over the free rows; after the step the
// clamped particles are at their motion of t + dt and their acceleration is K w + c there
// (what clamp_reaction sums).
void implicit_step_with_clamps(const Model& model, const std::vector<Clamp>& clamps,
                               const ClampWorkspace& workspace, State& state, Real dt,
                               const IntegratorSettings& settings);

}  // namespace sphcut
