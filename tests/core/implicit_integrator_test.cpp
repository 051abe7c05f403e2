// Backward Euler and Newmark on the compiled operator (implicit_integrator.hpp): stability
// far above the explicit limit, energy behaviour, cuts during an implicit run, thread
// counts. Convergence orders, static equilibria and the numerical damping are measured in
// tests/validation/implicit_*_test.cpp.
#include "sphcut/core/implicit_integrator.hpp"

#include <gtest/gtest.h>
#include <omp.h>

#include <cmath>
#include <cstring>

#include "sphcut/core/diagnostics.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/core/model_edit.hpp"
#include "sphcut/core/stability.hpp"
#include "sphcut/core/state.hpp"
#include "sphcut/cutting/split.hpp"

namespace sphcut {
namespace {

// The discrete energy per unit mass of a symmetric operator: 1/2 |u|^2 - 1/2 d.K d - c.d,
// whose gradient in d is -a. Both schemes cannot increase it (docs/implicit.md).
Real operator_energy(const Model& m, const State& s) {
  std::vector<Vec3> kd(m.particle_count(), Vec3::Zero());
  apply(m.op, s.displacement, kd, false);
  Real e = 0;
  for (Index r = 0; r < m.op.row_count(); ++r) {
    const Index p = m.op.rows[r];
    e += 0.5 * s.velocity[p].squaredNorm() - 0.5 * s.displacement[p].dot(kd[p]) -
         m.op.constant[r].dot(s.displacement[p]);
  }
  return e;
}

// A cube clamped at both x faces and prestretched by 10 % (the thesis chapter 5 set-up
// on a smaller lattice), with gravity.
ModelSpec prestretched(Index n, Real nu, Real relaxation_time) {
  ModelSpec spec;
  spec.material = {0.7, nu, relaxation_time, 1.0};
  spec.body.counts = {n, n, n};
  spec.body.spacing = 0.25;
  spec.gravity = Vec3(0, 0, -0.1);
  for (Face f : {Face::MinusX, Face::PlusX}) {
    FaceCondition& c = spec.boundaries.faces[static_cast<int>(f)];
    c.type = FaceType::Fixed;
    c.displacement.gradient = Mat3::Zero();
    c.displacement.gradient(0, 0) = 0.1;
  }
  return spec;
}

State stretched_state(const Model& m) {
  State s = make_state(m);
  // The uniform stretch without its lateral contraction: far from equilibrium at high nu.
  for (Index p : m.op.rows) s.displacement[p] = Vec3(0.1 * m.reference_position[p].x(), 0, 0);
  return s;
}

// A plane x = x0 across the whole lattice.
CutSurface plane_x(Real x0, Real lo = -5, Real length = 20) {
  CutSurface s;
  s.origin = Vec3(x0, lo, lo);
  s.edge = Vec3::UnitZ();
  s.sweep = Vec3::UnitY();
  s.edge_length = length;
  s.sweep_length = length;
  return s;
}

IntegratorSettings implicit(IntegratorKind kind, Real tolerance = 1e-10) {
  IntegratorSettings s;
  s.kind = kind;
  s.solver.tolerance = tolerance;
  s.solver.max_iterations = 2000;
  return s;
}

// Runs `steps` steps and checks that the operator energy never grows by more than what
// the solver's tolerance allows; returns the largest relative growth of one step.
Real run_checking_energy(const Model& m, State& s, Real dt, const IntegratorSettings& settings,
                         int steps, Real scale) {
  Real energy = operator_energy(m, s), worst = -1e300;
  for (int i = 0; i < steps; ++i) {
    step(m, s, dt, settings);
    EXPECT_TRUE(s.solve.converged) << "step " << i << ": residual " << s.solve.residual;
    EXPECT_FALSE(first_non_finite(m, s));
    const Real next = operator_energy(m, s);
    worst = std::max(worst, (next - energy) / scale);
    energy = next;
  }
  return worst;
}

// Issue 9: stable at 100x the explicit limit for nu up to 0.49, no growth of energy, with
// no damping at all (T = 0) and with the thesis's T = 0.2.
TEST(ImplicitIntegrator, StableAtHundredTimesTheExplicitLimitWithoutCut) {
  for (Real nu : {0.3, 0.45, 0.49}) {
    for (Real t : {0.0, 0.2}) {
      const Model m = build_model(prestretched(6, nu, t));
      const StabilityEstimate e = estimate_stability(m);
      const Real dt = 100 * std::min(e.dt_beeman, e.dt_euler_cromer);
      for (IntegratorKind kind : {IntegratorKind::BackwardEuler, IntegratorKind::Newmark}) {
        State s = stretched_state(m);
        const Real scale = std::abs(operator_energy(m, s));
        const Real worst = run_checking_energy(m, s, dt, implicit(kind), 20, scale);
        std::printf(
            "kind %d nu %.2f T %.1f dt %.4g: largest energy change per step %.3g E0, "
            "%d iterations on the last step\n",
            int(kind), nu, t, dt, worst, s.solve.iterations);
        // The schemes do not create energy (backward Euler measured below 2e-15 E0, round-off).
        // Undamped Newmark conserves it up to the solve: its residual of 1e-10 |b| moves the
        // energy by up to 3e-8 E0 per step (measured, nu = 0.45); allow 1e-6.
        EXPECT_LT(worst, 1e-6) << "kind " << int(kind) << " nu " << nu << " T " << t;
      }
    }
  }
}

// The same with a cut through half the depth after 10 steps: the operator changes, so the
// energy is compared step by step with the operator in force.
TEST(ImplicitIntegrator, StableAtHundredTimesTheExplicitLimitThroughACut) {
  for (IntegratorKind kind : {IntegratorKind::BackwardEuler, IntegratorKind::Newmark}) {
    for (Real nu : {0.3, 0.49}) {
      Model m = build_model(prestretched(6, nu, 0.0));
      const StabilityEstimate e = estimate_stability(m);
      const Real dt = 100 * std::min(e.dt_beeman, e.dt_euler_cromer);
      State s = stretched_state(m);
      const Real scale = std::abs(operator_energy(m, s));
      Real worst = run_checking_energy(m, s, dt, implicit(kind), 10, scale);
      split_along(m, plane_x(0.625, 0.75, 20), m.reference_position);  // top half, mid-plane
      mark_topology_change(s);
      worst = std::max(worst, run_checking_energy(m, s, dt, implicit(kind), 30, scale));
      std::printf("kind %d nu %.2f dt %.4g with cut: largest energy change per step %.3g E0\n",
                  int(kind), nu, dt, worst);
      // As above: Newmark measured up to 5e-8 E0 per step (the solve's residual); allow 1e-6.
      EXPECT_LT(worst, 1e-6) << "kind " << int(kind) << " nu " << nu;
      EXPECT_LT(max_displacement(m, s), 1.0);  // the body is 1.5 long: nothing ran away
    }
  }
}

// Newmark (average acceleration) has no numerical damping: undamped, the operator energy
// stays constant to the solver's tolerance; with damping each step loses exactly the
// Kelvin-Voigt work T dt |u_mid|_K^2 at the mid-step velocity.
TEST(ImplicitIntegrator, NewmarkConservesEnergyWithoutDampingAndLosesTheViscousWork) {
  const Model m = build_model(prestretched(5, 0.45, 0.0));
  const Real dt = 20 * estimate_stability(m).dt_beeman;
  State s = stretched_state(m);
  const Real e0 = operator_energy(m, s);
  Real drift = 0;
  for (int i = 0; i < 100; ++i) {
    step(m, s, dt, implicit(IntegratorKind::Newmark, 1e-12));
    drift = std::max(drift, std::abs(operator_energy(m, s) - e0) / std::abs(e0));
  }
  std::printf("Newmark undamped: largest |E - E0| / E0 over 100 steps %.3g\n", drift);
  EXPECT_LT(drift, 1e-8);  // residual 1e-12 |b| per step, 100 steps, condition ~1e3

  const Real t = 0.2;
  const Model damped = build_model(prestretched(5, 0.45, t));
  State d = stretched_state(damped);
  std::vector<Vec3> mid(damped.particle_count(), Vec3::Zero()),
      kmid(damped.particle_count(), Vec3::Zero());
  Real largest_mismatch = 0;
  for (int i = 0; i < 20; ++i) {
    const State before = d;
    const Real e_before = operator_energy(damped, d);
    step(damped, d, dt, implicit(IntegratorKind::Newmark, 1e-12));
    for (Index p : damped.op.rows) mid[p] = 0.5 * (before.velocity[p] + d.velocity[p]);
    apply(damped.op, mid, kmid, false);
    Real work = 0;  // T dt u_mid . K u_mid <= 0
    for (Index p : damped.op.rows) work += t * dt * mid[p].dot(kmid[p]);
    const Real change = operator_energy(damped, d) - e_before;
    largest_mismatch = std::max(largest_mismatch, std::abs(change - work) / std::abs(e0));
    EXPECT_LE(work, 0);
  }
  std::printf("Newmark damped: energy change - viscous work, largest %.3g E0\n", largest_mismatch);
  EXPECT_LT(largest_mismatch, 1e-8);
}

// Cutting by conversion (thesis 3.2) removes rows from the operator: the next implicit step
// solves on the new rows at once, and the energy still never grows.
TEST(ImplicitIntegrator, ConvertingParticlesDuringAnImplicitRunIsStable) {
  for (IntegratorKind kind : {IntegratorKind::BackwardEuler, IntegratorKind::Newmark}) {
    Model m = build_model(prestretched(6, 0.45, 0.0));
    const Real dt = 100 * estimate_stability(m).dt_beeman;
    State s = stretched_state(m);
    const Real scale = std::abs(operator_energy(m, s));
    Real worst = run_checking_energy(m, s, dt, implicit(kind), 5, scale);
    std::vector<Index> column;  // the lattice column x = 2 in the top half
    for (Index p : m.op.rows) {
      const Int3 c = m.lattice.coord_of(p);
      if (c[0] == m.lattice.coord_of(m.op.rows.front())[0] + 2 && c[2] >= 3) column.push_back(p);
    }
    const Index rows_before = m.op.row_count();
    convert_to_ghosts(m, column);
    mark_topology_change(s);
    ASSERT_EQ(m.op.row_count(), rows_before - static_cast<Index>(column.size()));
    worst = std::max(worst, run_checking_energy(m, s, dt, implicit(kind), 20, scale));
    std::printf("kind %d: converted %zu particles, asymmetry %.3g, largest energy change %.3g E0\n",
                int(kind), column.size(), s.solver_work.asymmetry, worst);
    EXPECT_TRUE(s.solver_work.symmetric);
    EXPECT_LT(worst, 1e-6);  // as in StableAtHundredTimesTheExplicitLimitWithoutCut
  }
}

// A full cut (of a 7^3 cube) during an implicit run: the operator is decoupled at once, and what
// one piece does no longer reaches the other beyond the solver's tolerance (the Krylov iterations
// share scalars between the pieces, so they are not bit-independent).
TEST(ImplicitIntegrator, CutDuringAnImplicitRunDecouplesThePieces) {
  for (IntegratorKind kind : {IntegratorKind::BackwardEuler, IntegratorKind::Newmark}) {
    ModelSpec spec = prestretched(7, 0.3, 0.2);
    spec.gravity = Vec3::Zero();
    Model m = build_model(spec);
    const Real dt = 10 * estimate_stability(m).dt_beeman;
    State s = stretched_state(m);
    for (int i = 0; i < 5; ++i) step(m, s, dt, implicit(kind));
    const Real x0 = 0.875;  // the mid-plane, through the particles of column 3
    split_along(m, plane_x(x0), m.reference_position);
    mark_topology_change(s);
    auto upper = [&](Index p) { return m.reference_position[p].x() > x0; };
    Index coupling = 0;
    for (Index row = 0; row < m.op.row_count(); ++row)
      for (Index e = m.op.offsets[row]; e < m.op.offsets[row + 1]; ++e)
        coupling += !is_explicit_zero(entry_block(m.op, row, e)) &&
                    upper(m.op.rows[row]) != upper(m.op.columns[e]);
    EXPECT_EQ(coupling, 0);

    // Two runs from the cut on, one with the upper piece kicked: the lower piece moves
    // the same in both within the solves' tolerance.
    State kicked = s;
    for (Index p : m.op.rows)
      if (upper(p)) kicked.velocity[p] += Vec3(0.05, -0.1, 0.2);
    for (int i = 0; i < 20; ++i) {
      step(m, s, dt, implicit(kind, 1e-12));
      step(m, kicked, dt, implicit(kind, 1e-12));
    }
    Real lower_difference = 0, upper_difference = 0, scale = 0;
    for (Index p : m.op.rows) {
      const Real diff = (s.displacement[p] - kicked.displacement[p]).norm();
      (upper(p) ? upper_difference : lower_difference) =
          std::max(upper(p) ? upper_difference : lower_difference, diff);
      scale = std::max(scale, s.displacement[p].norm());
    }
    std::printf(
        "kind %d: after the cut, kick of the upper piece moves it by %.3g, the lower "
        "by %.3g (scale %.3g)\n",
        int(kind), upper_difference, lower_difference, scale);
    EXPECT_GT(upper_difference, 1e-3);  // the kick moves its own piece (measured 8e-3, 1e-2)
    // 20 solves at relative residual 1e-12 of increments of order 0.1: below 1e-9.
    EXPECT_LT(lower_difference, 1e-9);
  }
}

// After a cut the thesis cube relaxes into two unstrained halves, one moved by the full
// 0.1 L (tests/cutting/split_test.cpp with Beeman takes 15000 steps; backward Euler at
// 200x the explicit limit takes 40).
TEST(ImplicitIntegrator, ThesisVerticalCutOpensByTenPercentOfTheLength) {
  ModelSpec spec = prestretched(9, 0.3, 0.2);
  spec.gravity = Vec3::Zero();
  Model m = build_model(spec);
  const Real dt = 200 * estimate_stability(m).dt_beeman;
  State s = stretched_state(m);
  split_along(m, plane_x(1.125), m.reference_position);
  mark_topology_change(s);
  for (int i = 0; i < 40; ++i) step(m, s, dt, implicit(IntegratorKind::BackwardEuler));
  auto column = [&](Index i) {
    Real sum = 0;
    int n = 0;
    for (Index p : m.op.rows)
      if (m.lattice.coord_of(p)[0] == i) {
        sum += s.displacement[p].x();
        ++n;
      }
    return sum / n;
  };
  const Real length = spec.body.extent().x();
  const Real gap = column(5) - column(4);
  std::printf("gap %.6f (0.1 L = %.6f)\n", gap, 0.1 * length);
  EXPECT_NEAR(gap, 0.1 * length, 0.01 * 0.1 * length);  // the halves are affine at rest: 1 %
}

// The step after a cut uses nothing of the operator before it: it equals, to the bit, the
// step of a fresh state holding the same d and u on the cut model.
TEST(ImplicitIntegrator, ACutIsPickedUpAtOnce) {
  for (IntegratorKind kind : {IntegratorKind::BackwardEuler, IntegratorKind::Newmark}) {
    Model m = build_model(prestretched(6, 0.45, 0.1));
    const Real dt = 50 * estimate_stability(m).dt_beeman;
    State s = stretched_state(m);
    for (int i = 0; i < 3; ++i) step(m, s, dt, implicit(kind));
    ASSERT_TRUE(s.solver_work.valid);
    split_along(m, plane_x(0.625), m.reference_position);
    mark_topology_change(s);
    EXPECT_FALSE(s.solver_work.valid);
    State fresh = make_state(m);
    fresh.displacement = s.displacement;
    fresh.velocity = s.velocity;
    fresh.time = s.time;
    fresh.step = s.step;
    step(m, s, dt, implicit(kind));
    step(m, fresh, dt, implicit(kind));
    EXPECT_TRUE(s.solver_work.valid);
    EXPECT_TRUE(s.solver_work.symmetric);
    EXPECT_EQ(s.solve.iterations, fresh.solve.iterations);
    EXPECT_EQ(std::memcmp(s.displacement.data(), fresh.displacement.data(),
                          s.displacement.size() * sizeof(Vec3)),
              0);
    EXPECT_EQ(
        std::memcmp(s.velocity.data(), fresh.velocity.data(), s.velocity.size() * sizeof(Vec3)), 0);
  }
}

// The strong-form operators are not symmetric: the automatic choice takes BiCGSTAB.
TEST(ImplicitIntegrator, StrongFormOperatorIsSolvedWithBiCgStab) {
  ModelSpec spec = prestretched(6, 0.3, 0.2);
  spec.operator_kind = OperatorKind::Corrected;
  spec.boundaries.stress_free_rule = StressFreeRule::Copy;
  const Model m = build_model(spec);
  const Real dt = 20 * estimate_stability(m).dt_beeman;
  State s = stretched_state(m);
  for (int i = 0; i < 10; ++i) {
    step(m, s, dt, implicit(IntegratorKind::BackwardEuler));
    EXPECT_TRUE(s.solve.converged);
  }
  EXPECT_FALSE(s.solver_work.symmetric);
  EXPECT_GT(s.solver_work.asymmetry, 1e-3);
  EXPECT_EQ(s.solve.method, KrylovMethod::BiCgStab);
  EXPECT_FALSE(first_non_finite(m, s));
}

TEST(ImplicitIntegrator, OneAndTwoThreadsAreBitIdentical) {
  ModelSpec spec = prestretched(16, 0.45, 0.05);
  spec.body.counts[0] = 18;
  const Model m = build_model(spec);
  ASSERT_GT(m.op.row_count(), 4096);
  const Real dt = 0.5;  // about 10x the explicit limit (kappa_max ~ 50 at this spacing)
  const int threads_before = omp_get_max_threads();
  for (IntegratorKind kind : {IntegratorKind::BackwardEuler, IntegratorKind::Newmark}) {
    State states[2] = {stretched_state(m), stretched_state(m)};
    for (int t = 0; t < 2; ++t) {
      omp_set_num_threads(t + 1);
      for (int i = 0; i < 2; ++i) step(m, states[t], dt, implicit(kind, 1e-6));
    }
    EXPECT_EQ(std::memcmp(states[0].displacement.data(), states[1].displacement.data(),
                          states[0].displacement.size() * sizeof(Vec3)),
              0);
    EXPECT_EQ(states[0].solve.iterations, states[1].solve.iterations);
  }
  omp_set_num_threads(threads_before);
}

TEST(ImplicitIntegrator, ExplicitLimitsAreInfiniteAndIntegrateStepRefuses) {
  const StabilityEstimate e{1.0, 0.1, 0.2, 1, 0};
  EXPECT_TRUE(std::isinf(e.dt_limit(IntegratorKind::BackwardEuler)));
  EXPECT_TRUE(std::isinf(e.dt_limit(IntegratorKind::Newmark)));
  EXPECT_TRUE(std::isinf(stable_time_step(IntegratorKind::Newmark, 10.0, 0.1)));
  State s;
  const AccelerationFunction f = [](const std::vector<Vec3>&, const std::vector<Vec3>&,
                                    std::vector<Vec3>&) {};
  EXPECT_THROW(integrate_step(f, {}, s, 0.1, implicit(IntegratorKind::Newmark)),
               std::invalid_argument);
}

}  // namespace
}  // namespace sphcut
