#include "sphcut/core/implicit_integrator.hpp"

#include <stdexcept>
#include <utility>

#include "sphcut/core/clamp.hpp"
#include "sphcut/core/implicit_nonlinear.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/core/parallel.hpp"
#include "sphcut/core/state.hpp"

namespace sphcut {
namespace {

template <class F>
void for_rows(const std::vector<Index>& rows, F f) {
  const Index n = static_cast<Index>(rows.size());
#pragma omp parallel for schedule(static) if (n > parallel_threshold)
  for (Index r = 0; r < n; ++r) f(rows[static_cast<std::size_t>(r)]);
}

// The clamps of a step (null: none) and the rows they hold.
struct Held {
  const std::vector<Clamp>* clamps = nullptr;
  const ClampWorkspace* workspace = nullptr;
  bool at(Index i) const {
    return clamps != nullptr && workspace->held[static_cast<std::size_t>(i)] != 0;
  }
};

// Sets the clamped particles' d and u (and the integrator's scratch copies) to their motion
// at t: before the right-hand side's evaluation, where they enter as Dirichlet values.
void prescribe(const Model& model, const Held& held, Real t, State& s) {
  if (held.clamps != nullptr) apply_clamps(model, *held.clamps, t, s);
}

// a = K (d + T u) + c on the clamped rows, after the step (the free rows have the scheme's
// own): what the clamp's reaction sums.
void held_accelerations(const Model& model, const Held& held, State& s) {
  if (held.clamps == nullptr) return;
  const CompiledOperator& op = model.op;
  const Real t = model.spec.material.relaxation_time;
  for_rows(op.rows, [&](Index i) { s.work[i] = s.displacement[i] + t * s.velocity[i]; });
  const std::vector<Index>& rows = held.workspace->held_rows;
  const Index n = static_cast<Index>(rows.size());
#pragma omp parallel for schedule(static) if (n > parallel_threshold)
  for (Index k = 0; k < n; ++k) {
    const Index r = rows[static_cast<std::size_t>(k)];
    Vec3 sum = op.constant[static_cast<std::size_t>(r)];
    for (Index e = op.offsets[r]; e < op.offsets[r + 1]; ++e)
      sum += entry_block(op, r, e) * s.work[op.columns[e]];
    const Index i = op.rows[r];
    s.previous_acceleration[i] = s.acceleration[i];
    s.acceleration[i] = sum;
  }
}

void backward_euler(const Model& model, const Held& held, State& s, Real dt,
                    const IntegratorSettings& settings) {
  const std::vector<Index>& rows = model.op.rows;
  KrylovWorkspace& w = s.solver_work;
  // b = dt F(d0 + dt u0, u0) = dt [K (d0 + (dt + T) u0) + c], the clamped particles at
  // their d and u of t + dt (Dirichlet values: w = d1 + T u1 there).
  for_rows(rows,
           [&](Index i) { s.scratch_displacement[i] = s.displacement[i] + dt * s.velocity[i]; });
  prescribe(model, held, s.time + dt, s);
  evaluate_acceleration(model, s.scratch_displacement, s.velocity, s.work, w.b);
  // Warm start: the previous step's velocity change, dt a(t).
  for_rows(rows, [&](Index i) {
    w.b[i] *= dt;
    w.x[i] = dt * s.acceleration[i];
  });
  s.solve = solve_implicit_system(model.op, settings.solver, w);
  for_rows(rows, [&](Index i) {
    if (held.at(i)) return;  // already at t + dt
    s.velocity[i] += w.x[i];
    s.displacement[i] += dt * s.velocity[i];
    s.previous_acceleration[i] = s.acceleration[i];
    s.acceleration[i] = w.x[i] / dt;  // a1 = (u1 - u0) / dt, the scheme's own
  });
  held_accelerations(model, held, s);
}

void newmark(const Model& model, const Held& held, State& s, Real dt,
             const IntegratorSettings& settings) {
  const std::vector<Index>& rows = model.op.rows;
  const Real t = model.spec.material.relaxation_time;
  const Real beta = implicit_system_beta(IntegratorKind::Newmark, dt, t);
  KrylovWorkspace& w = s.solver_work;
  // b = F(d0 + dt u0 + 2 beta a0, u0) - a0
  for_rows(rows, [&](Index i) {
    s.scratch_displacement[i] =
        s.displacement[i] + dt * s.velocity[i] + 2 * beta * s.acceleration[i];
  });
  prescribe(model, held, s.time + dt, s);  // as for backward Euler
  evaluate_acceleration(model, s.scratch_displacement, s.velocity, s.work, w.b);
  // Warm start: the previous step's change of acceleration, when it belongs to this
  // operator (history 0 after a topology change).
  const bool history = s.history >= 1;
  for_rows(rows, [&](Index i) {
    w.b[i] -= s.acceleration[i];
    w.x[i] = history ? Vec3(s.acceleration[i] - s.previous_acceleration[i]) : Vec3::Zero();
  });
  s.solve = solve_implicit_system(model.op, settings.solver, w);
  const Real half = 0.5 * dt, quarter = 0.25 * dt * dt;
  for_rows(rows, [&](Index i) {
    if (held.at(i)) return;
    const Vec3 sum = 2 * s.acceleration[i] + w.x[i];  // a0 + a1
    s.displacement[i] += dt * s.velocity[i] + quarter * sum;
    s.velocity[i] += half * sum;
    s.previous_acceleration[i] = s.acceleration[i];
    s.acceleration[i] += w.x[i];
  });
  held_accelerations(model, held, s);
}

}  // namespace

Real implicit_system_beta(IntegratorKind kind, Real dt, Real relaxation_time) {
  switch (kind) {
    case IntegratorKind::BackwardEuler:
      return dt * (dt + relaxation_time);
    case IntegratorKind::Newmark:
      return 0.25 * dt * dt + 0.5 * relaxation_time * dt;
    case IntegratorKind::Beeman:
    case IntegratorKind::EulerCromer:
      break;
  }
  throw std::invalid_argument("implicit_system_beta: not an implicit integrator");
}

namespace {

void implicit_step(const Model& model, const Held& held, State& state, Real dt,
                   const IntegratorSettings& settings) {
  if (!is_implicit(settings.kind))
    throw std::invalid_argument("implicit_step: not an implicit integrator");
  if (model.spec.material.model != MaterialModel::Linear) {  // docs/nonlinear.md
    implicit_nonlinear_step(model, held.clamps, held.workspace, state, dt, settings);
    return;
  }
  if (!state.acceleration_valid) {
    prescribe(model, held, state.time, state);
    evaluate_acceleration(model, state.displacement, state.velocity, state.work,
                          state.acceleration);
    state.acceleration_valid = true;
  }
  KrylovWorkspace& w = state.solver_work;
  static const std::vector<std::uint8_t> none;
  const std::vector<std::uint8_t>& fixed = held.clamps ? held.workspace->held : none;
  if (w.fixed != fixed) {
    w.fixed = fixed;
    w.valid = false;
  }
  const Real t = model.spec.material.relaxation_time;
  prepare_workspace(model.op, model.particle_count(), implicit_system_beta(settings.kind, dt, t), w,
                    settings.solver.preconditioner, &model.lattice);
  if (settings.kind == IntegratorKind::BackwardEuler)
    backward_euler(model, held, state, dt, settings);
  else
    newmark(model, held, state, dt, settings);
  state.history = std::min(state.history + 1, 2);
  state.time += dt;
  ++state.step;
}

}  // namespace

void implicit_step(const Model& model, State& state, Real dt, const IntegratorSettings& settings) {
  implicit_step(model, Held{}, state, dt, settings);
}

void implicit_step_with_clamps(const Model& model, const std::vector<Clamp>& clamps,
                               const ClampWorkspace& workspace, State& state, Real dt,
                               const IntegratorSettings& settings) {
  implicit_step(model, Held{&clamps, &workspace}, state, dt, settings);
}

}  // namespace sphcut
