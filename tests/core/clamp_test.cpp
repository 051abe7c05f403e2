#include "sphcut/core/clamp.hpp"

#include <gtest/gtest.h>

#include <numbers>

#include "sphcut/core/model.hpp"
#include "sphcut/core/stability.hpp"
#include "sphcut/core/state.hpp"

namespace sphcut {
namespace {

TEST(Clamp, AffineKeyframesInterpolateLinearlyAndHoldOutside) {
  PrescribedMotion m;
  m.affine = {{1.0, {}}, {3.0, {}}};
  m.affine[1].field.offset = Vec3(2, 0, 0);
  m.affine[1].field.gradient(1, 1) = 0.5;
  const Vec3 xi(1, 2, 3);
  EXPECT_EQ(m.displacement(xi, 0), Vec3::Zero());
  EXPECT_NEAR((m.displacement(xi, 2) - Vec3(1, 0.5, 0)).norm(), 0, 1e-15);
  EXPECT_NEAR((m.velocity(xi, 2) - Vec3(1, 0.5, 0)).norm(), 0, 1e-15);  // change / 2 s
  EXPECT_EQ(m.velocity(xi, 4), Vec3::Zero());
  EXPECT_NEAR((m.displacement(xi, 9) - Vec3(2, 1, 0)).norm(), 0, 1e-15);
  m.affine[1].time = 1.0;
  EXPECT_THROW(validate(m, "clamps[0].motion"), std::invalid_argument);
}

TEST(Clamp, RigidKeyframesTurnAtAConstantRateWithTheMatchingVelocity) {
  PrescribedMotion m;
  m.kind = MotionKind::Rigid;
  m.pivot = Vec3(1, 0, 0);
  m.rigid = {{0.0, Vec3::Zero(), Vec3::Zero()},
             {2.0, Vec3(0, 0, 0.4), Vec3(0, 0, std::numbers::pi / 2)}};
  const Vec3 xi(2, 0, 0);
  // Half way: turned 45 degrees about z through the pivot, lifted 0.2.
  const Vec3 x = xi + m.displacement(xi, 1.0);
  EXPECT_NEAR((x - Vec3(1 + std::sqrt(0.5), std::sqrt(0.5), 0.2)).norm(), 0, 1e-14);
  // Velocity against a central difference (error ~ h^2 |x'''| = 1e-8 here).
  const Real h = 1e-4;
  const Vec3 fd = (m.displacement(xi, 1.0 + h) - m.displacement(xi, 1.0 - h)) / (2 * h);
  EXPECT_NEAR((m.velocity(xi, 1.0) - fd).norm(), 0, 1e-7);
}

// A ball clamped at its bottom cap settles under gravity: no drift, no growth, and the force
// on the clamp equals the ball's weight (in equilibrium the operator's forces sum to zero
// over the whole body, its translations being zero modes, so the clamp carries all of it).
TEST(Clamp, BallClampedAtItsBottomCapCarriesItsWeight) {
  constexpr Index per_diameter = 12;
  const Real dx = 1.0 / per_diameter, r = 0.5;
  ModelSpec s;
  s.body.counts = {per_diameter, per_diameter, per_diameter};
  s.body.spacing = dx;
  for (Index k = 0; k < per_diameter; ++k)
    for (Index j = 0; j < per_diameter; ++j)
      for (Index i = 0; i < per_diameter; ++i)
        s.body.inside.push_back((dx * Vec3(i + 0.5, j + 0.5, k + 0.5) - Vec3::Constant(r)).norm() <=
                                r);
  // E = 1, nu = 0.3, rho = 1, T = 1 (damps the lowest modes in a few time units, the
  // viscous limit keeps dt near 6e-4); g = 0.02 sags the ball by about rho g D^2 / E = 2 %.
  s.material = {1.0, 0.3, 1.0, 1.0};
  s.gravity = Vec3(0, 0, -0.02);
  const Model model = build_model(s);
  Clamp clamp;
  clamp.name = "cap";
  for (Index p : model.op.rows)
    if (model.reference_position[p].z() < 2 * dx) clamp.particles.push_back(p);
  ASSERT_GT(clamp.particles.size(), 10u);
  const std::vector<Clamp> clamps{clamp};

  const StabilityEstimate stability = estimate_stability(model);
  const Real dt = 0.9 * stability.dt_beeman;
  State state = make_state(model);
  ClampWorkspace ws;
  const Real weight = model.particle_mass * static_cast<Real>(model.op.rows.size()) * 0.02;
  Vec3 reaction = Vec3::Zero();
  std::vector<Vec3> earlier;
  const Real end = 7.0;
  while (state.time < end) {
    step_with_clamps(model, clamps, state, dt, {}, ws);
    if (earlier.empty() && state.time >= end - 2.0) earlier = state.displacement;
  }
  reaction = clamp_reaction(model, clamp, state);
  Real drift = 0, sag = 0, speed = 0;
  for (Index p : model.op.rows) {
    drift = std::max(drift, (state.displacement[p] - earlier[p]).norm());
    sag = std::max(sag, state.displacement[p].norm());
    speed = std::max(speed, state.velocity[p].norm());
  }
  std::printf(
      "ball %d per diameter, %zu particles, %zu clamped, dt %.3g, %lld steps: "
      "reaction %.6g %.6g %.6g, weight %.6g, sag %.4g, drift over 2 s %.3g\n",
      per_diameter, model.op.rows.size(), clamp.particles.size(), dt,
      static_cast<long long>(state.step), reaction.x(), reaction.y(), reaction.z(), weight, sag,
      drift);
  // The bound: the force on the clamp is the weight within 1 %, pointing down.
  EXPECT_NEAR(reaction.z() / -weight, 1.0, 0.01);
  EXPECT_LT(std::abs(reaction.x()), 0.01 * weight);  // a symmetric ball: no side force
  EXPECT_LT(std::abs(reaction.y()), 0.01 * weight);
  // Settled: the last 2 s moved it by under 1 % of its sag.
  EXPECT_LT(drift, 0.01 * sag);
  for (Index p : clamp.particles) EXPECT_EQ(state.displacement[p], Vec3::Zero());
}

// The ball of the test above, smaller, and its bottom-cap clamp.
struct ClampedBall {
  Model model;
  Clamp clamp;
};

ClampedBall clamped_ball(Index per_diameter) {
  const Real dx = 1.0 / static_cast<Real>(per_diameter), r = 0.5;
  ModelSpec s;
  s.body.counts = {per_diameter, per_diameter, per_diameter};
  s.body.spacing = dx;
  for (Index k = 0; k < per_diameter; ++k)
    for (Index j = 0; j < per_diameter; ++j)
      for (Index i = 0; i < per_diameter; ++i)
        s.body.inside.push_back((dx * Vec3(i + 0.5, j + 0.5, k + 0.5) - Vec3::Constant(r)).norm() <=
                                r);
  s.material = {1.0, 0.3, 1.0, 1.0};
  s.gravity = Vec3(0, 0, -0.02);
  ClampedBall b{build_model(s), {}};
  b.clamp.name = "cap";
  for (Index p : b.model.op.rows)
    if (b.model.reference_position[p].z() < 2 * dx) b.clamp.particles.push_back(p);
  return b;
}

// Clamps with the implicit integrators (implicit_step_with_clamps: the clamped rows
// eliminated): the ball settles to the explicit integrator's equilibrium and the clamp
// carries its weight, at steps far above the explicit limit.
TEST(Clamp, ImplicitBallClampedAtItsBottomCapMatchesTheExplicitEquilibrium) {
  const ClampedBall ball = clamped_ball(8);
  const Model& model = ball.model;
  const std::vector<Clamp> clamps{ball.clamp};
  ASSERT_GT(ball.clamp.particles.size(), 10u);
  const Real weight = model.particle_mass * static_cast<Real>(model.op.rows.size()) * 0.02;
  const Real limit = estimate_stability(model).dt_beeman;
  auto settle = [&](IntegratorKind kind, Real dt, Real end) {
    IntegratorSettings settings;
    settings.kind = kind;
    settings.solver.tolerance = 1e-10;
    State state = make_state(model);
    ClampWorkspace ws;
    int iterations = 0;
    while (state.time < end) {
      step_with_clamps(model, clamps, state, dt, settings, ws);
      iterations = std::max(iterations, state.solve.iterations);
      EXPECT_TRUE(state.solve.converged);
    }
    std::printf("%s dt %.3g (%.0f x the explicit limit), %lld steps, most iterations %d\n",
                kind == IntegratorKind::Beeman
                    ? "beeman"
                    : (kind == IntegratorKind::Newmark ? "newmark" : "backward_euler"),
                dt, dt / limit, static_cast<long long>(state.step), iterations);
    return state;
  };
  // Explicit to rest as in the test above (T = 1 damps the lowest modes in a few units).
  const State beeman = settle(IntegratorKind::Beeman, 0.9 * limit, 9.0);
  Real sag = 0;
  for (Index p : model.op.rows) sag = std::max(sag, beeman.displacement[p].norm());
  const Vec3 beeman_reaction = clamp_reaction(model, ball.clamp, beeman);
  // Backward Euler at dt = 0.25 (its damping T + dt) and Newmark at 0.05 (only T damps).
  for (const auto& [kind, dt] :
       {std::pair{IntegratorKind::BackwardEuler, 0.25}, std::pair{IntegratorKind::Newmark, 0.05}}) {
    const State s = settle(kind, dt, 9.0);
    Real difference = 0;
    for (Index p : model.op.rows)
      difference = std::max(difference, (s.displacement[p] - beeman.displacement[p]).norm());
    const Vec3 reaction = clamp_reaction(model, ball.clamp, s);
    std::printf("  reaction z %.6g (beeman %.6g, weight %.6g), max |d - d_beeman| / sag %.3g\n",
                reaction.z(), beeman_reaction.z(), weight, difference / sag);
    // The bounds: the same equilibrium within 1 %, the weight within 1 %.
    EXPECT_LT(difference, 0.01 * sag);
    EXPECT_NEAR(reaction.z() / -weight, 1.0, 0.01);
    EXPECT_NEAR(reaction.z() / beeman_reaction.z(), 1.0, 0.01);
    EXPECT_LT(std::abs(reaction.x()), 0.01 * weight);
    for (Index p : ball.clamp.particles) EXPECT_EQ(s.displacement[p], Vec3::Zero());
  }
}

// A moving clamp with an implicit integrator: after every step the clamped particles are
// exactly at their motion of the new time (Dirichlet values, not a penalty).
TEST(Clamp, ImplicitStepsPutTheClampedParticlesOnTheirMotion) {
  ClampedBall ball = clamped_ball(6);
  ball.clamp.motion.kind = MotionKind::Rigid;
  ball.clamp.motion.pivot = Vec3(0.5, 0.5, 0);
  ball.clamp.motion.rigid = {RigidKeyframe{0, Vec3::Zero(), Vec3::Zero()},
                             RigidKeyframe{2, Vec3(0, 0, -0.05), Vec3(0, 0, 0.3)}};
  const std::vector<Clamp> clamps{ball.clamp};
  for (IntegratorKind kind : {IntegratorKind::BackwardEuler, IntegratorKind::Newmark}) {
    IntegratorSettings settings;
    settings.kind = kind;
    State state = make_state(ball.model);
    ClampWorkspace ws;
    for (int n = 0; n < 12; ++n) {
      step_with_clamps(ball.model, clamps, state, 0.25, settings, ws);
      ASSERT_TRUE(state.solve.converged);
      for (Index p : ball.clamp.particles) {
        const Vec3& xi = ball.model.reference_position[p];
        ASSERT_EQ(state.displacement[p], ball.clamp.motion.displacement(xi, state.time));
        ASSERT_EQ(state.velocity[p], ball.clamp.motion.velocity(xi, state.time));
      }
    }
    // The free particles followed: the ball's top turned with the clamp (0.3 rad about z
    // through the pivot, so the top's mean x-y displacement is small but its twist is not).
    Real twist = 0;
    for (Index p : ball.model.op.rows) twist = std::max(twist, state.displacement[p].norm());
    EXPECT_GT(twist, 0.05);
  }
}

}  // namespace
}  // namespace sphcut
