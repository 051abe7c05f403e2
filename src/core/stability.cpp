#include "sphcut/core/stability.hpp"

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdint>
#include <limits>

#include "sphcut/core/model.hpp"

namespace sphcut {
namespace {

// Spectral radius of one step of the integrator on q'' + c q' + k q = 0.
Real amplification(IntegratorKind kind, Real k, Real c, Real dt) {
  if (kind == IntegratorKind::EulerCromer) {
    // (q, v): v' = v - dt (k q + c v), q' = q + dt v'
    Eigen::Matrix2d m;
    m << 1 - k * dt * dt, dt * (1 - c * dt), -k * dt, 1 - c * dt;
    return m.eigenvalues().cwiseAbs().maxCoeff();
  }
  // (q, v, a, a_prev) through the Beeman step of integrator.cpp.
  Eigen::Matrix4d m;
  const Eigen::RowVector4d q_new(1, dt, 4 * dt * dt / 6, -dt * dt / 6);
  const Eigen::RowVector4d v_pred(0, 1, 1.5 * dt, -0.5 * dt);
  const Eigen::RowVector4d a_new = -k * q_new - c * v_pred;
  const Eigen::RowVector4d v_new =
      Eigen::RowVector4d(0, 1, 8 * dt / 12, -dt / 12) + (5 * dt / 12) * a_new;
  m.row(0) = q_new;
  m.row(1) = v_new;
  m.row(2) = a_new;
  m.row(3) = Eigen::RowVector4d(0, 0, 1, 0);
  return m.eigenvalues().cwiseAbs().maxCoeff();
}

bool stable(IntegratorKind kind, Real kappa_max, Real t, Real dt) {
  // The worst mode is not always the stiffest once damping acts, so sample (0, kappa_max].
  constexpr int samples = 64;
  for (int j = 1; j <= samples; ++j) {
    const Real k = kappa_max * j / samples;
    if (amplification(kind, k, t * k, dt) > 1 + 1e-9) return false;
  }
  return true;
}

}  // namespace

Real largest_operator_eigenvalue(const Model& model, int max_iterations, Real tolerance,
                                 int* iterations_used) {
  const CompiledOperator& op = model.op;
  const std::size_t n = static_cast<std::size_t>(model.particle_count());
  std::vector<Vec3> v(n, Vec3::Zero()), kv(n, Vec3::Zero());
  // Deterministic pseudo-random start (64-bit LCG), so `info` prints the same every time.
  std::uint64_t seed = 0x9E3779B97F4A7C15ull;
  auto next = [&seed] {
    seed = seed * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<Real>(seed >> 11) / static_cast<Real>(1ull << 53) - 0.5;
  };
  auto norm = [&](const std::vector<Vec3>& x) {
    Real s = 0;
    for (Index r : op.rows) s += x[r].squaredNorm();
    return std::sqrt(s);
  };
  for (Index r : op.rows) v[r] = Vec3(next(), next(), next());
  Real scale = norm(v);
  for (Index r : op.rows) v[r] /= scale;
  Real estimate = 0;
  int it = 0;
  for (; it < max_iterations; ++it) {
    apply(op, v, kv, false);
    const Real next_estimate = norm(kv);
    for (Index r : op.rows) v[r] = kv[r] / next_estimate;
    const bool converged = std::abs(next_estimate - estimate) <= tolerance * next_estimate;
    estimate = next_estimate;
    if (converged && it > 10) break;
  }
  if (iterations_used) *iterations_used = it;
  return estimate;
}

Real stable_time_step(IntegratorKind kind, Real kappa_max, Real relaxation_time) {
  if (!(kappa_max > 0) || is_implicit(kind)) return std::numeric_limits<Real>::infinity();
  Real lo = 0, hi = 2.0 / std::sqrt(kappa_max);  // the undamped limit bounds both schemes
  if (stable(kind, kappa_max, relaxation_time, hi)) return hi;
  for (int i = 0; i < 60; ++i) {
    const Real mid = 0.5 * (lo + hi);
    (stable(kind, kappa_max, relaxation_time, mid) ? lo : hi) = mid;
  }
  return lo;
}

Real boundary_growth_rate(const ModelSpec& spec) {
  if (spec.operator_kind == OperatorKind::Variational ||
      spec.boundaries.stress_free_rule == StressFreeRule::Copy)
    return 0;
  ModelSpec probe = spec;
  constexpr Index probe_size = 6;
  for (Index& c : probe.body.counts) c = std::min(c, probe_size);
  probe.body.inside.clear();  // a shaped body is probed by a box of its material and rules
  const Model m = build_model(probe);
  const Eigen::MatrixXd k = dense_matrix(m.op, m.particle_count());
  const Eigen::VectorXcd ev = Eigen::EigenSolver<Eigen::MatrixXd>(k, false).eigenvalues();
  // A mode with eigenvalue l of K evolves as q'' = l (q + T q'): exponents s with
  // s^2 - T l s - l = 0. A complex l grows too (for T = 0, s = sqrt(l) has a positive real
  // part unless l is real and negative), so the real part of l alone does not decide.
  const Real t = spec.material.relaxation_time;
  const Real omega_max = std::sqrt(ev.cwiseAbs().maxCoeff());
  Real growth = 0;
  for (const std::complex<Real>& l : ev) {
    const std::complex<Real> root = std::sqrt(t * t * l * l / 4.0 + l);
    growth = std::max({growth, (t * l / 2.0 + root).real(), (t * l / 2.0 - root).real()});
  }
  // Round-off of the dense solver (~1e-14 of the largest eigenvalue) gives the rigid-body
  // zero modes exponents up to ~1e-7 omega_max; 1e-6 omega_max separates them from growth.
  const Real relative = growth / omega_max;
  return relative > 1e-6 ? relative : 0;
}

StabilityEstimate estimate_stability(const Model& model) {
  StabilityEstimate e;
  e.growth_rate = boundary_growth_rate(model.spec);
  e.kappa_max = largest_operator_eigenvalue(model, 2000, 1e-7, &e.iterations);
  const Real t = model.spec.material.relaxation_time;
  e.dt_beeman = stable_time_step(IntegratorKind::Beeman, e.kappa_max, t);
  e.dt_euler_cromer = stable_time_step(IntegratorKind::EulerCromer, e.kappa_max, t);
  return e;
}

}  // namespace sphcut
