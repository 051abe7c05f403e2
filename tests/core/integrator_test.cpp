#include "sphcut/core/integrator.hpp"

#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "core/operator_test_support.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/core/model_edit.hpp"
#include "sphcut/core/state.hpp"
#include "sphcut/cutting/split.hpp"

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

// The fused Beeman step of `step` (linear model: predictor writing w directly, corrector
// inside the operator's kernel) against the unfused passes of integrate_step with
// evaluate_acceleration. Bound 0: every value is computed by the same expression in the
// same order, and the build contracts nothing into FMAs (no -march, no -ffast-math).
ModelSpec fused_cube(int n, OperatorKind op) { return test_support::cuttable_cube(n, op); }

void unfused_step(const Model& model, State& state, Real dt,
                  const IntegratorSettings& settings = {}) {
  std::vector<Vec3>& work = state.work;
  const AccelerationFunction acceleration =
      [&model, &work](const std::vector<Vec3>& d, const std::vector<Vec3>& u,
                      std::vector<Vec3>& a) { evaluate_acceleration(model, d, u, work, a); };
  integrate_step(acceleration, model.op.rows, state, dt, settings);
}

bool bitwise_equal(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(Vec3)) == 0;
}

void start_dilated(const Model& m, State& s) {
  const Vec3 centre = 0.5 * m.lattice.body.extent();
  for (Index p : m.op.rows) s.displacement[p] = 0.01 * (m.reference_position[p] - centre);
}

void expect_same_state(const State& a, const State& b, const char* what) {
  EXPECT_TRUE(bitwise_equal(a.displacement, b.displacement)) << what;
  EXPECT_TRUE(bitwise_equal(a.velocity, b.velocity)) << what;
  EXPECT_TRUE(bitwise_equal(a.acceleration, b.acceleration)) << what;
  EXPECT_TRUE(bitwise_equal(a.previous_acceleration, b.previous_acceleration)) << what;
  EXPECT_EQ(a.step, b.step) << what;
  EXPECT_EQ(a.history, b.history) << what;
}

// Through a split (in-place splice of the operator) at step 8 and a conversion of cut
// particles to ghosts (rows removed) at step 16, with and without the shared stencil.
TEST(Integrator, FusedBeemanIsBitwiseTheUnfusedPassesThroughCuts) {
  const CutSurface plane = test_support::plane_x_at(6.3);
  for (OperatorKind kind : {OperatorKind::Corrected, OperatorKind::Variational})
    for (bool with_stencil : {true, false}) {
      Model fused = build_model(fused_cube(13, kind));
      if (!with_stencil) drop_stencil(fused.op);
      Model plain = fused;
      State sf = make_state(fused), sp = make_state(plain);
      start_dilated(fused, sf);
      start_dilated(plain, sp);
      for (int k = 0; k < 24; ++k) {
        if (k == 8 || k == 16) {
          for (Model* m : {&fused, &plain}) {
            if (k == 8) {
              split_along(*m, plane, m->reference_position);
            } else {
              std::vector<Index> doomed;
              for (Index p : m->op.rows)
                if (std::abs(m->reference_position[p].x() - 6.5) < 0.1 &&
                    m->reference_position[p].y() < 6)
                  doomed.push_back(p);
              ASSERT_GT(convert_to_ghosts(*m, doomed).particles_converted, 0);
            }
            if (!with_stencil) drop_stencil(m->op);
          }
          mark_topology_change(sf);
          mark_topology_change(sp);
        }
        step(fused, sf, 0.01, {});
        unfused_step(plain, sp, 0.01);
      }
      expect_same_state(sf, sp, with_stencil ? "stencil" : "per-row blocks");
    }
}

TEST(Integrator, FusedBeemanIsBitIdenticalOnOneAndTwoThreadsAndUnfused) {
  // 17^3 = 4913 rows: above parallel_threshold, so two threads really split the rows.
  const Model m = build_model(fused_cube(17, OperatorKind::Corrected));
  State result[2];
  for (int threads : {1, 2}) {
    omp_set_num_threads(threads);
    State s = make_state(m), plain = make_state(m);
    start_dilated(m, s);
    start_dilated(m, plain);
    for (int k = 0; k < 10; ++k) {
      step(m, s, 0.01, {});
      unfused_step(m, plain, 0.01);
    }
    expect_same_state(s, plain, threads == 1 ? "1 thread" : "2 threads");
    result[threads - 1] = s;
  }
  omp_set_num_threads(2);
  expect_same_state(result[0], result[1], "1 against 2 threads");
}

// Euler-Cromer with a(t) known, the integrator's own steps and Beeman's restart after a
// split whose rows were marked (mark_rows_changed, as CuttingSession does), writes w as
// planes in its own pass too: bitwise the unfused passes, on one and two threads (17^3
// rows: above parallel_threshold).
TEST(Integrator, FusedEulerCromerIsBitwiseTheUnfusedPassesThroughASplit) {
  const CutSurface plane = test_support::plane_x_at(8.3);
  const Model start = build_model(fused_cube(17, OperatorKind::Variational));
  for (const IntegratorKind kind : {IntegratorKind::Beeman, IntegratorKind::EulerCromer}) {
    IntegratorSettings settings;
    settings.kind = kind;
    State result[2];
    for (int threads : {1, 2}) {
      omp_set_num_threads(threads);
      Model fused = start, plain = start;
      State sf = make_state(fused), sp = make_state(plain);
      start_dilated(fused, sf);
      start_dilated(plain, sp);
      for (int k = 0; k < 10; ++k) {
        if (k == 4) {
          const SplitResult cf = split_along(fused, plane, fused.reference_position);
          const SplitResult cp = split_along(plain, plane, plain.reference_position);
          ASSERT_GT(cf.edit.rows_recompiled, 0);
          mark_rows_changed(fused, sf, cf.edit.recompiled);
          mark_rows_changed(plain, sp, cp.edit.recompiled);
          ASSERT_TRUE(sf.acceleration_valid) << "the restart has a(t)";
        }
        step(fused, sf, 0.01, settings);
        unfused_step(plain, sp, 0.01, settings);
      }
      expect_same_state(sf, sp, threads == 1 ? "1 thread" : "2 threads");
      result[threads - 1] = sf;
    }
    omp_set_num_threads(2);
    expect_same_state(result[0], result[1], "1 against 2 threads");
  }
}

// IntegratorSettings::float_blocks against double steps through a cut. Per step the float
// copy changes a row's acceleration by at most
//   B_k = max_r (2^-24 + 2 (m + 1) 2^-53) sum_e |K_e| |w_e|
// (tests/core/compiled_operator_test.cpp). An acceleration error entering at step k moves
// d by about (N - k) dt^2 of it by step N (a free particle's response: velocity error dt,
// then carried for the remaining steps); the elastic coupling over these 30 steps
// (omega dt < 0.05, omega t < 1.5) amplifies that by less than the factor 10 allowed.
TEST(Integrator, FloatBlocksStayWithinTheirRoundOffBoundThroughACut) {
  const CutSurface plane = test_support::plane_x_at(6.3);
  const Real dt = 0.01;
  const int n = 30;
  Model md = build_model(fused_cube(13, OperatorKind::Corrected));
  Model mf = md;
  State sd = make_state(md), sf = make_state(mf);
  start_dilated(md, sd);
  start_dilated(mf, sf);
  IntegratorSettings with_float;
  with_float.float_blocks = true;
  double estimate = 0;
  for (int k = 0; k < n; ++k) {
    if (k == 10) {
      split_along(md, plane, md.reference_position);
      split_along(mf, plane, mf.reference_position);
      mark_topology_change(sd);
      mark_topology_change(sf);
    }
    step(md, sd, dt, {});
    step(mf, sf, dt, with_float);
    // B_k from this step's w (state.work) over the rows the float copy serves.
    const CompiledOperator& op = mf.op;
    double b = 0;
    for (Index r = 0; r < op.row_count(); ++r) {
      if (op.stencil.describes(op.row_count()) && op.stencil.shared[r]) continue;
      double magnitude = 0;
      for (Index e = op.offsets[r]; e < op.offsets[r + 1]; ++e)
        magnitude = std::max(
            magnitude,
            (entry_block(op, r, e).cwiseAbs() * sf.work[op.columns[e]].cwiseAbs()).maxCoeff());
      const double m_len = op.offsets[r + 1] - op.offsets[r];
      b = std::max(
          b, (std::ldexp(1.0, -24) + 2 * (m_len + 1) * std::ldexp(1.0, -53)) * m_len * magnitude);
    }
    estimate += (n - k) * dt * dt * b;
  }
  EXPECT_TRUE(sf.float_rows_valid);
  double difference = 0;
  for (Index p : md.op.rows)
    difference =
        std::max(difference, (sf.displacement[p] - sd.displacement[p]).cwiseAbs().maxCoeff());
  EXPECT_GT(difference, 0.0);  // the float path really ran
  EXPECT_LE(difference, 10 * estimate);
  std::printf("float blocks: max |d_float - d_double| = %.3g, bound %.3g\n", difference,
              10 * estimate);
}

// mark_rows_changed after a split: a(t) of the recompiled rows is the new operator's, the
// others' is kept, and the restart is mark_topology_change's Euler-Cromer step. From an
// a(t) that is K (d + T u) + c of every row, both restarts start from the same a(t) up to
// the order of the sums (the per-row sum here, the stencil's paired kernel in apply): each
// of some 125 products is rounded once, so 1e-13 of the sum of their magnitudes bounds it.
TEST(Integrator, ARestartAfterASplitRecomputesOnlyTheRecompiledRows) {
  // A partial cut: rows on both sides of its end change.
  const CutSurface plane = test_support::plane_x_at(6.3, 9);
  Model m = build_model(fused_cube(13, OperatorKind::Variational));
  State s = make_state(m);
  start_dilated(m, s);
  for (int k = 0; k < 5; ++k) step(m, s, 0.01, {});
  evaluate_acceleration(m, s.displacement, s.velocity, s.work, s.acceleration);
  const SplitResult cut = split_along(m, plane, m.reference_position);
  ASSERT_GT(cut.edit.pairs_severed, 0);
  ASSERT_EQ(static_cast<Index>(cut.edit.recompiled.size()), cut.edit.rows_recompiled);
  ASSERT_LT(cut.edit.rows_recompiled, m.op.row_count() / 2);

  State confined = s, full = s;
  mark_rows_changed(m, confined, cut.edit.recompiled);
  EXPECT_TRUE(confined.acceleration_valid);
  EXPECT_EQ(confined.history, 0);
  mark_topology_change(full);
  std::vector<Vec3> fresh(s.acceleration.size(), Vec3::Zero());
  evaluate_acceleration(m, s.displacement, s.velocity, full.work, fresh);
  const Real t = m.spec.material.relaxation_time;
  for (Index r = 0; r < m.op.row_count(); ++r) {
    const Index i = m.op.rows[r];
    const bool recompiled =
        std::binary_search(cut.edit.recompiled.begin(), cut.edit.recompiled.end(), i);
    if (!recompiled) {
      ASSERT_EQ(confined.acceleration[i], s.acceleration[i]) << "kept row " << i;
    }
    Real magnitude = m.op.constant[r].norm();
    for (Index e = m.op.offsets[r]; e < m.op.offsets[r + 1]; ++e) {
      const Index j = m.op.columns[e];
      magnitude += entry_block(m.op, r, e).norm() * (s.displacement[j] + t * s.velocity[j]).norm();
    }
    ASSERT_LE((confined.acceleration[i] - fresh[i]).norm(), 1e-13 * magnitude) << "row " << i;
  }
  // The restarts go on alike.
  for (int k = 0; k < 20; ++k) {
    step(m, confined, 0.01, {});
    step(m, full, 0.01, {});
  }
  Real largest = 0, difference = 0;
  for (const Index i : m.op.rows) {
    largest = std::max(largest, full.displacement[i].norm());
    difference = std::max(difference, (confined.displacement[i] - full.displacement[i]).norm());
  }
  EXPECT_LE(difference, 1e-12 * largest);

  // Without a valid a(t) (here: after a conversion) nothing is computed.
  State invalid = s;
  invalid.acceleration_valid = false;
  mark_rows_changed(m, invalid, cut.edit.recompiled);
  EXPECT_FALSE(invalid.acceleration_valid);
}

}  // namespace
}  // namespace sphcut
