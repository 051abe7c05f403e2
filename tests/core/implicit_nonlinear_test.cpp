// Implicit integration with the nonlinear models (issue 11, docs/nonlinear.md "Implicit
// integration"): the tangent stiffness, a rigid rotation under the implicit step, clamps.
#include "sphcut/core/implicit_nonlinear.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <random>

#include "nonlinear_test_support.hpp"
#include "sphcut/core/clamp.hpp"
#include "sphcut/core/compiled_operator.hpp"
#include "sphcut/core/integrator.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/core/stability.hpp"
#include "sphcut/core/state.hpp"

namespace sphcut {
namespace {

using testing::free_box;

class ImplicitNonlinear : public ::testing::TestWithParam<MaterialModel> {};

INSTANTIATE_TEST_SUITE_P(Models, ImplicitNonlinear,
                         ::testing::Values(MaterialModel::Corotational, MaterialModel::NeoHookean),
                         [](const ::testing::TestParamInfo<MaterialModel>& model_info) {
                           return std::string(model_info.param == MaterialModel::Corotational
                                                  ? "Corotational"
                                                  : "NeoHookean");
                         });

// A box with a fixed face (odd images) and a cut through it, damped: every kind of stencil
// entry the tangent assembles.
ModelSpec clamped_box(MaterialModel model) {
  ModelSpec s = free_box(model, {7, 5, 4});
  s.material.relaxation_time = 0.3;
  s.boundaries.faces[static_cast<int>(Face::MinusX)].type = FaceType::Fixed;
  return s;
}

Real largest_block(const CompiledOperator& op) {
  Real m = 0;
  for (const Mat3& b : entry_blocks(op)) m = std::max(m, b.cwiseAbs().maxCoeff());
  return m;
}

// At rest both models linearise to Hooke's law, so the tangent is the linear variational
// operator (K_d + w K_u = (1 + w T) K): the same energy cells, assembled another way.
// Tolerance 1e-12 of the largest block: round-off of sums of ~100 terms.
TEST_P(ImplicitNonlinear, TangentAtRestIsTheLinearOperator) {
  Model m = build_model(clamped_box(GetParam()));
  testing::cut_at_x(m, 0.6);
  const std::vector<Vec3> zero(m.particle_count(), Vec3::Zero());
  const Real weight = 7.0, t = m.spec.material.relaxation_time;
  const CompiledOperator k = nonlinear_tangent(m, zero, weight);
  const BlockArray linear = entry_blocks(m.op);
  ASSERT_EQ(k.blocks.size(), linear.size());
  Real difference = 0;
  for (std::size_t e = 0; e < k.blocks.size(); ++e)
    difference =
        std::max(difference, (k.blocks[e] - (1 + weight * t) * linear[e]).cwiseAbs().maxCoeff());
  std::printf("tangent at rest - (1 + w T) K: %.2e of %.2e\n", difference, largest_block(k));
  EXPECT_LT(difference, 1e-12 * largest_block(k));
}

// d a / d d v by central differences (step 1e-6 of |d| ~ 0.1: truncation ~1e-12, round-off
// ~1e-10 relative) against K v. Neo-Hookean at a random finite strain (the analytic
// d^2 psi / dF^2); corotational at a 90 degree rigid rotation, where the fixed-rotation
// tangent is exact (the stress vanishes, so the rotation's own derivative contributes
// nothing). The damping part, weight w: K_u v = d a / d u v at u = 0. Tolerance 1e-6 of
// |K v|: the differences' error with margin.
TEST_P(ImplicitNonlinear, TangentIsTheForceDerivative) {
  const Model m = build_model(clamped_box(GetParam()));
  const std::size_t n = static_cast<std::size_t>(m.particle_count());
  std::mt19937 rng(7);
  std::uniform_real_distribution<Real> uniform(-1.0, 1.0);
  std::vector<Vec3> d(n, Vec3::Zero()), v(n, Vec3::Zero());
  const Mat3 q = Eigen::AngleAxis<Real>(0.5 * 3.14159265358979323846, Vec3(1, 2, 3).normalized())
                     .toRotationMatrix();
  if (GetParam() == MaterialModel::Corotational) {
    // A free box for the rotation: no fixed face to hold it.
    const Model free = build_model(free_box(GetParam(), {7, 5, 4}));
    d = testing::rigid_rotation(free, q, testing::body_centre(free));
    for (Index p : free.op.rows) v[p] = Vec3(uniform(rng), uniform(rng), uniform(rng));
    const CompiledOperator k = nonlinear_tangent(free, d, 0);
    std::vector<Vec3> kv(n, Vec3::Zero()), ap(n, Vec3::Zero()), am(n, Vec3::Zero()), work;
    apply(k, v, kv, false);
    const Real eps = 1e-6;
    std::vector<Vec3> dp = d, dm = d, zero(n, Vec3::Zero());
    for (Index p : free.op.rows) {
      dp[p] += eps * v[p];
      dm[p] -= eps * v[p];
    }
    evaluate_acceleration(free, dp, zero, work, ap);
    evaluate_acceleration(free, dm, zero, work, am);
    Real err = 0, scale = 0;
    for (Index p : free.op.rows) {
      err = std::max(err, (kv[p] - (ap[p] - am[p]) / (2 * eps)).norm());
      scale = std::max(scale, kv[p].norm());
    }
    std::printf("corotational at 90 degrees: |K v - da/dd v| %.2e of %.2e\n", err, scale);
    EXPECT_LT(err, 1e-6 * scale);
    return;
  }
  for (Index p : m.op.rows) {
    d[p] = 0.1 * Vec3(uniform(rng), uniform(rng), uniform(rng));
    v[p] = Vec3(uniform(rng), uniform(rng), uniform(rng));
  }
  const Real weight = 3.0;
  const CompiledOperator k = nonlinear_tangent(m, d, weight);
  std::vector<Vec3> kv(n, Vec3::Zero()), ap(n, Vec3::Zero()), am(n, Vec3::Zero()), work;
  apply(k, v, kv, false);
  const Real eps = 1e-6;
  const std::vector<Vec3> zero(n, Vec3::Zero());
  std::vector<Vec3> dp = d, dm = d, up = zero, um = zero;
  for (Index p : m.op.rows) {
    dp[p] += eps * v[p];
    dm[p] -= eps * v[p];
    up[p] += eps * v[p];
    um[p] -= eps * v[p];
  }
  std::vector<Vec3> fd(n, Vec3::Zero());
  evaluate_acceleration(m, dp, zero, work, ap);
  evaluate_acceleration(m, dm, zero, work, am);
  for (Index p : m.op.rows) fd[p] = (ap[p] - am[p]) / (2 * eps);
  evaluate_acceleration(m, d, up, work, ap);
  evaluate_acceleration(m, d, um, work, am);
  for (Index p : m.op.rows) fd[p] += weight * (ap[p] - am[p]) / (2 * eps);
  Real err = 0, scale = 0;
  for (Index p : m.op.rows) {
    err = std::max(err, (kv[p] - fd[p]).norm());
    scale = std::max(scale, kv[p].norm());
  }
  std::printf("neo_hookean at |d| ~ 0.1: |K v - (da/dd + w da/du) v| %.2e of %.2e\n", err, scale);
  EXPECT_LT(err, 1e-6 * scale);
}

// issue 11: a rigid rotation is force-free; under the implicit step (both schemes, dt 20
// times the explicit limit) a body at rest turned by 90 degrees stays where it is. Tolerance
// 1e-10 of the displacement (the forces are round-off, ~1e-14 of the unit-strain scale, and
// the solves reach 1e-8 of a right-hand side that is itself round-off).
TEST_P(ImplicitNonlinear, RigidRotationStaysForceFree) {
  ModelSpec spec = free_box(GetParam());
  spec.material.relaxation_time = 0.1;
  const Model m = build_model(spec);
  const Mat3 q = Eigen::AngleAxis<Real>(0.5 * 3.14159265358979323846, Vec3(1, 2, 3).normalized())
                     .toRotationMatrix();
  const std::vector<Vec3> d = testing::rigid_rotation(m, q, testing::body_centre(m));
  const Real dt = 20 * estimate_stability(m).dt_beeman;
  for (const IntegratorKind kind : {IntegratorKind::BackwardEuler, IntegratorKind::Newmark}) {
    State s = make_state(m);
    s.displacement = d;
    IntegratorSettings settings;
    settings.kind = kind;
    for (int i = 0; i < 5; ++i) step(m, s, dt, settings);
    Real moved = 0, speed = 0, size = 0;
    for (Index p : m.op.rows) {
      moved = std::max(moved, (s.displacement[p] - d[p]).norm());
      speed = std::max(speed, s.velocity[p].norm() * dt);
      size = std::max(size, d[p].norm());
    }
    std::printf("%s: moved %.2e, |u| dt %.2e of |d| %.2e\n",
                kind == IntegratorKind::BackwardEuler ? "backward Euler" : "Newmark", moved, speed,
                size);
    EXPECT_LT(moved, 1e-10 * size);
    EXPECT_LT(speed, 1e-10 * size);
    EXPECT_TRUE(s.solve.converged);
  }
}

// Clamps with the implicit nonlinear step: a block hanging from a clamp on its top layer
// settles (backward Euler, dt 50 times the explicit limit) where the clamp carries its
// weight: the reaction equals m g summed over the free particles within 1e-6 (the solves'
// tolerance, over the settled state), and the free particles are at rest.
TEST_P(ImplicitNonlinear, ClampedBlockCarriesItsWeight) {
  ModelSpec spec = free_box(GetParam(), {4, 4, 6});
  spec.material.relaxation_time = 0.05;
  spec.gravity = Vec3(0, 0, -0.05);
  const Model m = build_model(spec);
  Clamp clamp;
  clamp.name = "top";
  for (Index p : m.op.rows)
    if (m.lattice.coord_of(p)[2] == spec.body.counts[2] - 1) clamp.particles.push_back(p);
  const std::vector<Clamp> clamps{clamp};
  ClampWorkspace ws;
  State s = make_state(m);
  IntegratorSettings settings;
  settings.kind = IntegratorKind::BackwardEuler;
  settings.solver.preconditioner = PreconditionerKind::Cholesky;
  const Real dt = 50 * estimate_stability(m).dt_beeman;
  for (int i = 0; i < 60; ++i) step_with_clamps(m, clamps, s, dt, settings, ws);
  EXPECT_TRUE(s.solve.converged);
  const Real weight =
      m.particle_mass * spec.gravity.z() *
      static_cast<Real>(m.op.row_count() - static_cast<Index>(clamp.particles.size()));
  const Vec3 reaction = clamp_reaction(m, clamp, s);
  Real speed = 0, sag = 0;
  for (Index p : m.op.rows) {
    speed = std::max(speed, s.velocity[p].norm());
    sag = std::min(sag, s.displacement[p].z());
  }
  std::printf("reaction %.8e (weight of the free particles %.8e), sag %.3e, |u| %.2e\n",
              reaction.z(), weight, sag, speed);
  // The reaction sums m a over the clamp's particles, a = K w + c: the pull of the hanging
  // body (its weight, the internal forces summing to zero) plus their own weight.
  const Real own = m.particle_mass * spec.gravity.z() * static_cast<Real>(clamp.particles.size());
  EXPECT_NEAR(reaction.z() - own, weight, 1e-6 * std::abs(weight));
  EXPECT_LT(sag, 0);
  EXPECT_LT(speed * dt, 1e-6 * std::abs(sag));
}

}  // namespace
}  // namespace sphcut
