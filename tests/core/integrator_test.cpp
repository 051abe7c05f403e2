#include "sphcut/core/integrator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "sphcut/core/state.hpp"

namespace sphcut {
namespace {

// Damped oscillator q'' + c q' + k q = 0, q(0) = 1, q'(0) = 0, in each component (with
// different k) so the vector code path is exercised. Returns the largest error of q at
// t_end against the exact solution.
double oscillator_error(const IntegratorSettings& settings, double dt) {
  const Vec3 k(1.0, 2.0, 0.5), c(0.1, 0.3, 0.05);
  State s;
  for (auto* f : {&s.displacement, &s.velocity, &s.acceleration, &s.previous_acceleration, &s.work,
                  &s.scratch_displacement, &s.scratch_velocity})
    f->assign(1, Vec3::Zero());
  s.displacement[0] = Vec3::Ones();
  const AccelerationFunction accel = [&](const std::vector<Vec3>& d, const std::vector<Vec3>& u,
                                         std::vector<Vec3>& a) {
    a[0] = -(k.cwiseProduct(d[0]) + c.cwiseProduct(u[0]));
  };
  const double t_end = 10.0;
  const int steps = static_cast<int>(std::lround(t_end / dt));
  for (int i = 0; i < steps; ++i) integrate_step(accel, {0}, s, dt, settings);
  double error = 0;
  for (int j = 0; j < 3; ++j) {
    const double z = c[j] / 2, wd = std::sqrt(k[j] - z * z);
    const double exact =
        std::exp(-z * t_end) * (std::cos(wd * t_end) + z / wd * std::sin(wd * t_end));
    error = std::max(error, std::abs(s.displacement[0][j] - exact));
  }
  return error;
}

// Observed order from errors at dt and dt/2, averaged over three halvings.
double observed_order(const IntegratorSettings& settings) {
  double sum = 0;
  const double dt0 = 0.05;
  for (int i = 0; i < 3; ++i) {
    const double dt = dt0 / std::pow(2.0, i);
    sum += std::log2(oscillator_error(settings, dt) / oscillator_error(settings, dt / 2));
  }
  std::printf("observed order %.3f\n", sum / 3);
  return sum / 3;
}

// Tolerances: the observed order approaches the asymptotic one as dt -> 0; at these dt
// the next error term shifts it by less than 0.1 (measured 2.99 Beeman, 1.01 Euler-Cromer,
// 2.02 Beeman with the Euler-Cromer start-up).
TEST(Integrator, BeemanIsThirdOrder) {
  EXPECT_NEAR(observed_order({IntegratorKind::Beeman, StartupKind::Extrapolated, {}}), 3.0, 0.15);
}

TEST(Integrator, EulerCromerIsFirstOrder) {
  EXPECT_NEAR(observed_order({IntegratorKind::EulerCromer, StartupKind::EulerCromer, {}}), 1.0,
              0.15);
}

// Characterisation: the thesis start-up (one Euler-Cromer step, local error O(dt^2))
// caps Beeman's global error at second order.
TEST(Integrator, EulerCromerStartupMakesBeemanSecondOrder) {
  EXPECT_NEAR(observed_order({IntegratorKind::Beeman, StartupKind::EulerCromer, {}}), 2.0, 0.15);
}

TEST(Integrator, TopologyChangeFallsBackToEulerCromerForOneStep) {
  State s;
  for (auto* f : {&s.displacement, &s.velocity, &s.acceleration, &s.previous_acceleration, &s.work,
                  &s.scratch_displacement, &s.scratch_velocity})
    f->assign(1, Vec3::Zero());
  s.displacement[0] = Vec3::Ones();
  int evaluations = 0;
  const AccelerationFunction accel = [&](const std::vector<Vec3>& d, const std::vector<Vec3>&,
                                         std::vector<Vec3>& a) {
    ++evaluations;
    a[0] = -d[0];
  };
  const IntegratorSettings beeman{IntegratorKind::Beeman, StartupKind::EulerCromer, {}};
  integrate_step(accel, {0}, s, 0.1, beeman);  // a(0) plus one Euler-Cromer step
  EXPECT_EQ(evaluations, 2);
  EXPECT_EQ(s.history, 1);
  integrate_step(accel, {0}, s, 0.1, beeman);  // Beeman: one evaluation per step
  EXPECT_EQ(evaluations, 3);
  mark_topology_change(s);
  EXPECT_FALSE(s.acceleration_valid);
  EXPECT_EQ(s.history, 0);
  // After the change: a(t) recomputed with the new operator, then Euler-Cromer:
  // u += a dt, d += u dt.
  const Vec3 d0 = s.displacement[0], u0 = s.velocity[0];
  integrate_step(accel, {0}, s, 0.1, beeman);
  EXPECT_EQ(evaluations, 5);
  const Vec3 u1 = u0 - 0.1 * d0;
  EXPECT_LT((s.velocity[0] - u1).norm(), 1e-15);
  EXPECT_LT((s.displacement[0] - (d0 + 0.1 * u1)).norm(), 1e-15);
}

}  // namespace
}  // namespace sphcut
