#include "sphcut/core/integrator.hpp"

#include <algorithm>
#include <cstdint>
#include <stdexcept>
#include <utility>

#include "sphcut/core/implicit_integrator.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/core/nonlinear_force.hpp"
#include "sphcut/core/parallel.hpp"

namespace sphcut {
namespace {

// Thesis Eqs. 2.21-2.22: u(t+dt) = u + a dt, d(t+dt) = d + u(t+dt) dt.
void euler_cromer(const AccelerationFunction& acceleration, const std::vector<Index>& active,
                  State& s, Real dt) {
  const Index n = static_cast<Index>(active.size());
#pragma omp parallel for schedule(static) if (n > parallel_threshold)
  for (Index r = 0; r < n; ++r) {
    const Index i = active[r];
    s.velocity[i] += dt * s.acceleration[i];
    s.displacement[i] += dt * s.velocity[i];
  }
  acceleration(s.displacement, s.velocity, s.scratch_displacement);
  std::swap(s.previous_acceleration, s.acceleration);
  std::swap(s.acceleration, s.scratch_displacement);
}

// Beeman with the Adams-Moulton corrector (thesis Eqs. 2.19-2.20, whose coefficients are
// garbled in the text; these are the standard ones):
//   d(t+dt) = d + u dt + (4 a - a_prev) dt^2 / 6
//   u*      = u + (3 a - a_prev) dt / 2                 (predicted, for the damping term)
//   a(t+dt) = F(d(t+dt), u*)
//   u(t+dt) = u + (5 a(t+dt) + 8 a - a_prev) dt / 12
// The positions alone would be Stormer-Verlet's (second order); with this corrector the
// scheme is third order globally, as the integrator test measures.
void beeman(const AccelerationFunction& acceleration, const std::vector<Index>& active, State& s,
            Real dt) {
  const Index n = static_cast<Index>(active.size());
  const Real dt2 = dt * dt;
#pragma omp parallel for schedule(static) if (n > parallel_threshold)
  for (Index r = 0; r < n; ++r) {
    const Index i = active[r];
    const Vec3& a = s.acceleration[i];
    const Vec3& ap = s.previous_acceleration[i];
    s.displacement[i] += dt * s.velocity[i] + (dt2 / 6.0) * (4.0 * a - ap);
    s.scratch_velocity[i] = s.velocity[i] + (dt / 2.0) * (3.0 * a - ap);
  }
  acceleration(s.displacement, s.scratch_velocity, s.scratch_displacement);
#pragma omp parallel for schedule(static) if (n > parallel_threshold)
  for (Index r = 0; r < n; ++r) {
    const Index i = active[r];
    s.velocity[i] += (dt / 12.0) * (5.0 * s.scratch_displacement[i] + 8.0 * s.acceleration[i] -
                                    s.previous_acceleration[i]);
  }
  std::swap(s.previous_acceleration, s.acceleration);
  std::swap(s.acceleration, s.scratch_displacement);
}

// a(t - dt) = 2 a(t) - F(d + dt u, u + dt a): exact when F is affine in (d, u), as the
// linear model is, because then F(d + dt u, u + dt a) = a + dt da/dt.
void extrapolate_history(const AccelerationFunction& acceleration, const std::vector<Index>& active,
                         State& s, Real dt) {
  const Index n = static_cast<Index>(active.size());
  for (Index r = 0; r < n; ++r) {
    const Index i = active[r];
    s.scratch_displacement[i] = s.displacement[i] + dt * s.velocity[i];
    s.scratch_velocity[i] = s.velocity[i] + dt * s.acceleration[i];
  }
  acceleration(s.scratch_displacement, s.scratch_velocity, s.previous_acceleration);
  for (Index r = 0; r < n; ++r) {
    const Index i = active[r];
    s.previous_acceleration[i] = 2.0 * s.acceleration[i] - s.previous_acceleration[i];
  }
}

// w = d + T u as the fused steps below write it: into State::work_planes, for the kernel,
// and into `work`, which the planes must equal while valid.
struct WorkPlanes {
  Real *x, *y, *z;
  void store(State& s, Index i, const Vec3& w) const {
    x[i] = w.x();
    y[i] = w.y();
    z[i] = w.z();
    s.work[i] = w;
  }
  Vec3Planes planes() const { return {x, y, z}; }
};

// State::work_planes made what `work` holds when it is not (a column that is not a row, a
// converted particle's explicit zero, then reads the same value from either), as planes.
WorkPlanes valid_work_planes(State& s) {
  const std::size_t particles = s.work.size();
  const auto planes = [&s, particles] {
    Real* x = s.work_planes.data();
    return WorkPlanes{x, x + particles, x + 2 * particles};
  };
  if (s.work_planes_valid && s.work_planes.size() == 3 * particles) return planes();
  s.work_planes.resize(3 * particles);
  const auto count = static_cast<std::int64_t>(particles);
#pragma omp parallel for schedule(static) if (count > parallel_threshold)
  for (std::int64_t i = 0; i < count; ++i)
    for (std::int64_t a = 0; a < 3; ++a)
      s.work_planes[static_cast<std::size_t>(a * count + i)] =
          s.work[static_cast<std::size_t>(i)][a];
  s.work_planes_valid = true;
  return planes();
}

// euler_cromer + evaluate_linear_acceleration with w = d + T u written as planes in the
// same pass, for the kernel's faster loads (as the fused Beeman step): the step after every
// cut surface restarts with it (mark_rows_changed), and through the interleaved `work` it
// cost some 20 % more than a Beeman step (46^3, 2 threads; now about the same). The same
// expressions: d, u and a are bit for bit theirs.
void fused_linear_euler_cromer(const CompiledOperator& op, Real t, State& s, Real dt) {
  const Index n = op.row_count();
  const WorkPlanes w = valid_work_planes(s);
#pragma omp parallel for schedule(static) if (n > parallel_threshold)
  for (Index r = 0; r < n; ++r) {
    const Index i = op.rows[r];
    s.velocity[i] += dt * s.acceleration[i];
    s.displacement[i] += dt * s.velocity[i];
    w.store(s, i, s.displacement[i] + t * s.velocity[i]);
  }
  apply(op, w.planes(), s.scratch_displacement);
  std::swap(s.previous_acceleration, s.acceleration);
  std::swap(s.acceleration, s.scratch_displacement);
}

// Beeman's step for the linear model with the passes fused (docs/performance.md): the
// predictor writes w = d(t+dt) + T u* directly, as planes (State::work_planes; u* is never
// stored), and the corrector runs inside the operator's kernel on each row's fresh
// a(t+dt) (apply_beeman). Every value is computed by the same expression as in beeman +
// evaluate_acceleration, so d, u and a are bit for bit theirs.
void fused_linear_beeman(const CompiledOperator& op, Real t, State& s, Real dt,
                         const FloatRows* rows_f) {
  const Index n = op.row_count();
  const WorkPlanes w = valid_work_planes(s);
  const Real dt2 = dt * dt;
#pragma omp parallel for schedule(static) if (n > parallel_threshold)
  for (Index r = 0; r < n; ++r) {
    const Index i = op.rows[r];
    const Vec3& a = s.acceleration[i];
    const Vec3& ap = s.previous_acceleration[i];
    s.displacement[i] += dt * s.velocity[i] + (dt2 / 6.0) * (4.0 * a - ap);
    const Vec3 predicted = s.velocity[i] + (dt / 2.0) * (3.0 * a - ap);
    w.store(s, i, s.displacement[i] + t * predicted);
  }
  apply_beeman(op, w.planes(), s.scratch_displacement,
               {s.acceleration.data(), s.previous_acceleration.data(), s.velocity.data(), dt},
               rows_f);
  std::swap(s.previous_acceleration, s.acceleration);
  std::swap(s.acceleration, s.scratch_displacement);
}

}  // namespace

void integrate_step(const AccelerationFunction& acceleration, const std::vector<Index>& active,
                    State& state, Real dt, const IntegratorSettings& settings) {
  if (is_implicit(settings.kind))
    throw std::invalid_argument(
        "integrate_step: an implicit integrator needs the compiled operator (use step)");
  if (!state.acceleration_valid) {
    acceleration(state.displacement, state.velocity, state.acceleration);
    state.acceleration_valid = true;
  }
  bool use_beeman = settings.kind == IntegratorKind::Beeman;
  if (use_beeman && state.history < 1) {
    if (settings.startup == StartupKind::Extrapolated) {
      extrapolate_history(acceleration, active, state, dt);
      state.history = 1;
    } else {
      use_beeman = false;
    }
  }
  if (use_beeman)
    beeman(acceleration, active, state, dt);
  else
    euler_cromer(acceleration, active, state, dt);
  state.history = std::min(state.history + 1, 2);
  state.time += dt;
  ++state.step;
}

void evaluate_acceleration(const Model& model, const std::vector<Vec3>& displacement,
                           const std::vector<Vec3>& velocity, std::vector<Vec3>& work,
                           std::vector<Vec3>& acceleration) {
  if (model.spec.material.model != MaterialModel::Linear) {
    evaluate_nonlinear_acceleration(model, displacement, velocity, work, acceleration);
    return;
  }
  evaluate_linear_acceleration(model.op, model.spec.material.relaxation_time, displacement,
                               velocity, work, acceleration);
}

void evaluate_linear_acceleration(const CompiledOperator& op, Real relaxation_time,
                                  const std::vector<Vec3>& displacement,
                                  const std::vector<Vec3>& velocity, std::vector<Vec3>& work,
                                  std::vector<Vec3>& acceleration) {
  const Index rows = op.row_count();
#pragma omp parallel for schedule(static) if (rows > parallel_threshold)
  for (Index r = 0; r < rows; ++r) {
    const Index i = op.rows[r];
    work[i] = displacement[i] + relaxation_time * velocity[i];
  }
  apply(op, work, acceleration);
}

void step_linear(const CompiledOperator& op, Real relaxation_time, State& state, Real dt,
                 const IntegratorSettings& settings) {
  if (is_implicit(settings.kind))
    throw std::invalid_argument(
        "step_linear: an implicit integrator needs the model (use step on the model)");
  if (settings.kind == IntegratorKind::Beeman && state.acceleration_valid && state.history >= 1) {
    if (settings.float_blocks && (!state.float_rows_valid || !state.float_rows.describes(op))) {
      state.float_rows = make_float_rows(op);
      state.float_rows_valid = true;
    }
    fused_linear_beeman(op, relaxation_time, state, dt,
                        settings.float_blocks ? &state.float_rows : nullptr);
    state.history = std::min(state.history + 1, 2);
    state.time += dt;
    ++state.step;
    return;
  }
  // Euler-Cromer with a(t) known: the integrator's own, or Beeman's start-up and restart.
  const bool euler_cromer_step = settings.kind == IntegratorKind::EulerCromer ||
                                 (settings.kind == IntegratorKind::Beeman && state.history < 1 &&
                                  settings.startup == StartupKind::EulerCromer);
  if (euler_cromer_step && state.acceleration_valid) {
    fused_linear_euler_cromer(op, relaxation_time, state, dt);
    state.history = std::min(state.history + 1, 2);
    state.time += dt;
    ++state.step;
    return;
  }
  // References, not captures by value: the step allocates nothing.
  std::vector<Vec3>& work = state.work;
  const AccelerationFunction acceleration = [&op, relaxation_time, &work](
                                                const std::vector<Vec3>& d,
                                                const std::vector<Vec3>& u, std::vector<Vec3>& a) {
    evaluate_linear_acceleration(op, relaxation_time, d, u, work, a);
  };
  integrate_step(acceleration, op.rows, state, dt, settings);
}

void mark_rows_changed(const Model& model, State& state, const std::vector<Index>& particles) {
  const bool linear = model.spec.material.model == MaterialModel::Linear;
  const bool had_acceleration = state.acceleration_valid;
  mark_topology_change(state);
  if (!linear || !had_acceleration) return;
  const CompiledOperator& op = model.op;
  const Real t = model.spec.material.relaxation_time;
  const auto count = static_cast<std::int64_t>(particles.size());
  bool all_rows = true;  // every particle still a row of the operator
#pragma omp parallel for if (count >= 256) schedule(static) reduction(&& : all_rows)
  for (std::int64_t k = 0; k < count; ++k) {
    const Index i = particles[static_cast<std::size_t>(k)];
    const auto it = std::lower_bound(op.rows.begin(), op.rows.end(), i);
    if (it == op.rows.end() || *it != i) {
      all_rows = false;
      continue;
    }
    const auto r = static_cast<Index>(it - op.rows.begin());
    Vec3 a = op.constant[r];
    for (Index e = op.offsets[r]; e < op.offsets[r + 1]; ++e) {
      const Index j = op.columns[e];
      a += entry_block(op, r, e) * (state.displacement[j] + t * state.velocity[j]);
    }
    state.acceleration[i] = a;
  }
  state.acceleration_valid = all_rows;
}

void step(const Model& model, State& state, Real dt, const IntegratorSettings& settings) {
  if (is_implicit(settings.kind)) {
    implicit_step(model, state, dt, settings);
    return;
  }
  if (model.spec.material.model == MaterialModel::Linear) {
    step_linear(model.op, model.spec.material.relaxation_time, state, dt, settings);
    return;
  }
  // A reference to the model, not a capture by value: the step allocates nothing.
  std::vector<Vec3>& work = state.work;
  const AccelerationFunction acceleration =
      [&model, &work](const std::vector<Vec3>& d, const std::vector<Vec3>& u,
                      std::vector<Vec3>& a) { evaluate_acceleration(model, d, u, work, a); };
  integrate_step(acceleration, model.op.rows, state, dt, settings);
}

}  // namespace sphcut
