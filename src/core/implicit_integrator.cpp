#include "sphcut/core/implicit_integrator.hpp"

#include <stdexcept>
#include <utility>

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

void backward_euler(const Model& model, State& s, Real dt, const IntegratorSettings& settings) {
  const std::vector<Index>& rows = model.op.rows;
  KrylovWorkspace& w = s.solver_work;
  // b = dt F(d0 + dt u0, u0) = dt [K (d0 + (dt + T) u0) + c]
  for_rows(rows,
           [&](Index i) { s.scratch_displacement[i] = s.displacement[i] + dt * s.velocity[i]; });
  evaluate_acceleration(model, s.scratch_displacement, s.velocity, s.work, w.b);
  // Warm start: the previous step's velocity change, dt a(t).
  for_rows(rows, [&](Index i) {
    w.b[i] *= dt;
    w.x[i] = dt * s.acceleration[i];
  });
  s.solve = solve_implicit_system(model.op, settings.solver, w);
  for_rows(rows, [&](Index i) {
    s.velocity[i] += w.x[i];
    s.displacement[i] += dt * s.velocity[i];
    s.previous_acceleration[i] = s.acceleration[i];
    s.acceleration[i] = w.x[i] / dt;  // a1 = (u1 - u0) / dt, the scheme's own
  });
}

void newmark(const Model& model, State& s, Real dt, const IntegratorSettings& settings) {
  const std::vector<Index>& rows = model.op.rows;
  const Real t = model.spec.material.relaxation_time;
  const Real beta = implicit_system_beta(IntegratorKind::Newmark, dt, t);
  KrylovWorkspace& w = s.solver_work;
  // b = F(d0 + dt u0 + 2 beta a0, u0) - a0
  for_rows(rows, [&](Index i) {
    s.scratch_displacement[i] =
        s.displacement[i] + dt * s.velocity[i] + 2 * beta * s.acceleration[i];
  });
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
    const Vec3 sum = 2 * s.acceleration[i] + w.x[i];  // a0 + a1
    s.displacement[i] += dt * s.velocity[i] + quarter * sum;
    s.velocity[i] += half * sum;
    s.previous_acceleration[i] = s.acceleration[i];
    s.acceleration[i] += w.x[i];
  });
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

void implicit_step(const Model& model, State& state, Real dt, const IntegratorSettings& settings) {
  if (!is_implicit(settings.kind))
    throw std::invalid_argument("implicit_step: not an implicit integrator");
  if (!state.acceleration_valid) {
    evaluate_acceleration(model, state.displacement, state.velocity, state.work,
                          state.acceleration);
    state.acceleration_valid = true;
  }
  const Real t = model.spec.material.relaxation_time;
  prepare_workspace(model.op, model.particle_count(), implicit_system_beta(settings.kind, dt, t),
                    state.solver_work);
  if (settings.kind == IntegratorKind::BackwardEuler)
    backward_euler(model, state, dt, settings);
  else
    newmark(model, state, dt, settings);
  state.history = std::min(state.history + 1, 2);
  state.time += dt;
  ++state.step;
}

}  // namespace sphcut
