#pragma once
// The mutable state a step advances (DESIGN.md section 4). Arrays span all particles;
// entries of ghosts stay zero (ghosts have no state of their own).
#include <cstdint>
#include <vector>

#include "sphcut/core/compiled_operator.hpp"
#include "sphcut/core/krylov_solver.hpp"
#include "sphcut/core/types.hpp"

namespace sphcut {

struct Model;

struct State {
  std::vector<Vec3> displacement;           // (particles) d
  std::vector<Vec3> velocity;               // (particles) u
  std::vector<Vec3> acceleration;           // (particles) a(t)
  std::vector<Vec3> previous_acceleration;  // (particles) a(t - dt)
  std::vector<Vec3> work;                   // (particles) scratch: w = d + T u
  std::vector<Vec3> scratch_displacement;   // (particles) scratch of the integrator
  std::vector<Vec3> scratch_velocity;       // (particles) scratch of the integrator
  // The fused linear Beeman step's w = d + T u as planes (Vec3Planes: 3 particles values,
  // every x, then every y, then every z), which the operator's kernel loads faster than the
  // interleaved `work`. Scratch, not part of a checkpoint. While valid it holds exactly what
  // `work` holds: the fused step writes both; it is copied from `work` when not valid
  // (mark_topology_change, or a size that does not fit).
  std::vector<Real> work_planes;
  bool work_planes_valid = false;
  Real time = 0;
  std::int64_t step = 0;
  // Whether `acceleration` belongs to the current d, u and operator.
  bool acceleration_valid = false;
  // How many steps of acceleration history are valid (Beeman needs 1).
  int history = 0;
  // Implicit integrators: the solver's scratch and preconditioner (rebuilt after a
  // topology change; not part of a checkpoint) and what the latest step's solve did.
  KrylovWorkspace solver_work;
  SolveReport solve;
  // IntegratorSettings::float_blocks: the float copy of the operator's non-shared rows,
  // built by step when it is not valid (rebuilt after a topology change; not part of a
  // checkpoint).
  FloatRows float_rows;
  bool float_rows_valid = false;
};

// A state at rest: d = u = 0.
State make_state(const Model& model);

// Call after any edit of the model's operator (a cut, a clamp): the next step
// recomputes a(t) and uses Euler-Cromer until Beeman's history is rebuilt; an implicit
// step measures the operator's symmetry again and rebuilds its preconditioner.
void mark_topology_change(State& state);

}  // namespace sphcut
