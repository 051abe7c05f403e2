#pragma once
// Time integration (thesis 2.2.1). Beeman: positions from a(t), a(t - dt); velocity
// predicted (Adams-Bashforth) for the damping term, then corrected with the third-order
// Adams-Moulton weights 5/12, 8/12, -1/12; one force evaluation per step. Euler-Cromer
// (Eqs. 2.21-2.22) at start-up and after topology changes. Backward Euler and Newmark
// (average acceleration) are implicit: each step solves a linear system on the compiled
// operator (implicit_integrator.hpp, docs/implicit.md).
#include <functional>

#include "sphcut/core/krylov_solver.hpp"
#include "sphcut/core/state.hpp"
#include "sphcut/core/types.hpp"

namespace sphcut {

struct Model;

enum class IntegratorKind : std::uint8_t {
  Beeman,
  EulerCromer,
  BackwardEuler,  // implicit, first order, L-stable (numerically damped)
  Newmark,        // implicit, average acceleration (trapezoidal): second order, no damping
};

// Whether the scheme solves a linear system per step (unconditionally stable).
constexpr bool is_implicit(IntegratorKind kind) {
  return kind == IntegratorKind::BackwardEuler || kind == IntegratorKind::Newmark;
}

enum class StartupKind : std::uint8_t {
  EulerCromer,  // thesis: one Euler-Cromer step builds the history (global order 2)
  // a(t - dt) extrapolated from one extra force evaluation, exact for the linear model:
  // keeps Beeman's third order from the first step.
  Extrapolated,
};

struct IntegratorSettings {
  IntegratorKind kind = IntegratorKind::Beeman;
  StartupKind startup = StartupKind::EulerCromer;  // Beeman only
  SolverSettings solver;                           // implicit integrators only
  // Beeman on the linear model: the blocks of the operator's non-shared rows (faces, cuts)
  // read from a float copy (FloatRows, compiled_operator.hpp): half their memory traffic,
  // at a relative round-off of 2^-24 per block entry (docs/performance.md). The shared
  // stencil and every sum stay double. Off by default.
  bool float_blocks = false;
};

// acceleration(d, u, out): writes the acceleration of every simulated particle.
using AccelerationFunction =
    std::function<void(const std::vector<Vec3>& displacement, const std::vector<Vec3>& velocity,
                       std::vector<Vec3>& acceleration)>;

// One step of any system given by its acceleration, over the entries listed in `active`.
// Explicit integrators only (throws std::invalid_argument for an implicit one: those
// need the operator itself, see step).
void integrate_step(const AccelerationFunction& acceleration, const std::vector<Index>& active,
                    State& state, Real dt, const IntegratorSettings& settings);

// a = K (d + T u) + c for the model (the compiled operator, Eqs. 2.16-2.18). For a
// nonlinear material model the forces of nonlinear_force.hpp instead, `work` then holding
// their per-cell scratch (resized on first use).
void evaluate_acceleration(const Model& model, const std::vector<Vec3>& displacement,
                           const std::vector<Vec3>& velocity, std::vector<Vec3>& work,
                           std::vector<Vec3>& acceleration);

// a = K (d + T u) + c for the linear system `op` with relaxation time T (T = relaxation_time):
// evaluate_acceleration's linear path, for any compiled operator.
void evaluate_linear_acceleration(const CompiledOperator& op, Real relaxation_time,
                                  const std::vector<Vec3>& displacement,
                                  const std::vector<Vec3>& velocity, std::vector<Vec3>& work,
                                  std::vector<Vec3>& acceleration);

// One explicit step of the linear system a = K (d + T u) + c given by `op`: what step does
// for a linear model (the fused Beeman step once the history is valid), on any compiled
// operator, such as a reordered one (particle_order.hpp). Throws std::invalid_argument for
// an implicit integrator.
void step_linear(const CompiledOperator& op, Real relaxation_time, State& state, Real dt,
                 const IntegratorSettings& settings);

// Call after an edit that changed only the operator rows of `particles` (increasing) and
// kept every particle with state (a split): what mark_topology_change does, the next step
// restarting with Euler-Cromer, except that a(t) is computed now for those rows alone, as
// K (d + T u) + c of the new operator, and kept for the others, whose rows are the same.
// The restart step then costs one operator application instead of two (the full a(t) was
// a whole step's work after every cut surface, docs/performance.md). A nonlinear model, or
// a state whose a(t) is not valid, gets mark_topology_change.
void mark_rows_changed(const Model& model, State& state, const std::vector<Index>& particles);

// Advances the model by one step. Allocates nothing, except that an implicit step sizes
// its solver workspace on its first step and measures the operator's symmetry (one
// index array) on the first step after a topology change.
void step(const Model& model, State& state, Real dt, const IntegratorSettings& settings);

}  // namespace sphcut
