// Backward Euler's numerical damping against the Kelvin-Voigt damping the user asked for
// (issue 9), measured on the fundamental longitudinal mode of the bar of
// kelvin_voigt_decay_test.cpp (24x4x4, nu = 0, T = 2, clamped at both ends: the mode
// obeys q'' + T k q' + k q = 0 with k = (pi/L)^2 E/rho, decaying at rate T k / 2).
//
// Backward Euler on that mode: u1 = u0 - dt k (q1 + T u1), q1 = q0 + dt u1, so
// q_n ~ z^n with z^2 (1 + dt^2 k + dt T k) - z (2 + dt T k) + 1 = 0, and for oscillating
// modes |z|^2 = 1 / (1 + dt^2 k + dt T k): the decay rate is
//   ln(1 + dt^2 k + dt T k) / (2 dt)  ~  (T + dt) k / 2  for small dt k (T + dt),
// i.e. numerically damped like a Kelvin-Voigt material with relaxation time T + dt.
// Newmark (average acceleration) adds no damping of its own: it maps each exponent s of
// the mode (s^2 + T k s + k = 0) to z = (1 + s dt/2) / (1 - s dt/2), which keeps |z| = 1
// without damping and, with it, slightly lowers the Kelvin-Voigt rate, by O((omega dt)^2).
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <complex>
#include <numbers>

#include "sphcut/core/integrator.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/core/state.hpp"

namespace sphcut {
namespace {

struct ModeFit {
  Real rate;       // decay rate of the mode's amplitude
  Real frequency;  // angular frequency
  Real stiffness;  // the discrete mode's k: -phi.K phi / phi.phi (Rayleigh quotient)
};

// Projects d on the initial shape every step and fits q_{n+1} = a q_n + b q_{n-1} by least
// squares: the two-term recurrence of one mode of a one-step scheme, z^2 = a z + b.
ModeFit measure(IntegratorKind kind, Real dt) {
  ModelSpec spec;
  spec.body.counts = {24, 4, 4};
  spec.body.spacing = 1.0;
  spec.material = {1.0, 0.0, 2.0, 1.0};
  spec.boundaries.faces[static_cast<int>(Face::MinusX)].type = FaceType::Fixed;
  spec.boundaries.faces[static_cast<int>(Face::PlusX)].type = FaceType::Fixed;
  const Model m = build_model(spec);
  const Real length = spec.body.extent().x();
  State s = make_state(m);
  std::vector<Vec3> shape(m.particle_count(), Vec3::Zero()), k_shape(m.particle_count());
  for (Index p : m.op.rows)
    shape[p].x() = std::sin(std::numbers::pi * m.reference_position[p].x() / length);
  apply(m.op, shape, k_shape, false);
  Real norm = 0, quotient = 0;
  for (Index p : m.op.rows) {
    norm += shape[p].squaredNorm();
    quotient -= shape[p].dot(k_shape[p]);
    s.displacement[p] = 0.01 * shape[p];
  }
  IntegratorSettings settings;
  settings.kind = kind;
  settings.solver.tolerance = 1e-10;  // the fitted rates agree with theory to 4 digits
  auto project = [&] {
    Real q = 0;
    for (Index p : m.op.rows) q += shape[p].dot(s.displacement[p]);
    return q / norm;
  };
  std::vector<Real> q{project()};
  const int steps = static_cast<int>(std::lround(100.0 / dt));  // two periods
  for (int i = 0; i < steps; ++i) {
    step(m, s, dt, settings);
    q.push_back(project());
  }
  Eigen::MatrixXd a(q.size() - 2, 2);
  Eigen::VectorXd y(q.size() - 2);
  for (std::size_t n = 1; n + 1 < q.size(); ++n) {
    a(static_cast<Eigen::Index>(n - 1), 0) = q[n];
    a(static_cast<Eigen::Index>(n - 1), 1) = q[n - 1];
    y(static_cast<Eigen::Index>(n - 1)) = q[n + 1];
  }
  const Eigen::Vector2d c = a.colPivHouseholderQr().solve(y);
  const std::complex<Real> z =
      0.5 * (c(0) + std::sqrt(std::complex<Real>(c(0) * c(0) + 4 * c(1), 0)));
  return {-std::log(std::abs(z)) / dt, std::abs(std::arg(z)) / dt, quotient / norm};
}

TEST(ImplicitDamping, BackwardEulerDampsLikeExtraRelaxationTimeDt) {
  const Real t = 2.0;
  const Real k_continuum = std::pow(std::numbers::pi / 24.0, 2);
  std::printf("Kelvin-Voigt analytic decay rate T k / 2 = %.5f (continuum k = %.5f)\n",
              0.5 * t * k_continuum, k_continuum);
  std::printf("   dt   BE rate  BE theory  (T+dt)k/2  BE/KV  Newmark rate  theory   Newmark/KV\n");
  for (Real dt : {0.5, 1.0, 2.0, 4.0, 8.0}) {
    const ModeFit be = measure(IntegratorKind::BackwardEuler, dt);
    const ModeFit nm = measure(IntegratorKind::Newmark, dt);
    const Real k = be.stiffness;
    const Real kv = 0.5 * t * k;
    const Real theory = std::log(1 + dt * dt * k + dt * t * k) / (2 * dt);
    const std::complex<Real> exponent(-kv, std::sqrt(k - kv * kv));
    const Real nm_theory =
        -std::log(std::abs((1.0 + 0.5 * dt * exponent) / (1.0 - 0.5 * dt * exponent))) / dt;
    std::printf("%5.1f  %.5f  %.5f    %.5f    %.3f  %.5f       %.5f  %.4f\n", dt, be.rate, theory,
                0.5 * (t + dt) * k, be.rate / kv, nm.rate, nm_theory, nm.rate / kv);
    // The discrete mode is not exactly the sine (the clamps' odd images bend it near the
    // ends), so other modes leak into the projection: 2 % on the rates.
    EXPECT_NEAR(be.rate / theory, 1.0, 0.02) << "dt " << dt;
    EXPECT_NEAR(nm.rate / nm_theory, 1.0, 0.02) << "dt " << dt;
    if (dt <= 1.0) {
      EXPECT_NEAR(nm.rate / kv, 1.0, 0.01);  // omega dt <= 0.13: O(1e-3) from Kelvin-Voigt
    }
  }
}

}  // namespace
}  // namespace sphcut
