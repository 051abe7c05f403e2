// The implicit step's linear solver (krylov_solver.hpp): symmetry measurement, CG and
// BiCGSTAB against dense solves, iteration limits, determinism across thread counts.
#include "sphcut/core/krylov_solver.hpp"

#include <gtest/gtest.h>
#include <omp.h>

#include <Eigen/Dense>
#include <cstdint>
#include <cstring>

#include "sphcut/core/model.hpp"
#include "sphcut/core/stability.hpp"

namespace sphcut {
namespace {

ModelSpec clamped_block(OperatorKind op, Index nx, Index ny, Index nz, Real nu = 0.3) {
  ModelSpec spec;
  spec.material = {1.0, nu, 0.1, 1.0};
  spec.body.counts = {nx, ny, nz};
  spec.body.spacing = 1.0;
  spec.operator_kind = op;
  spec.gravity = Vec3(0, 0, -0.01);
  spec.boundaries.faces[static_cast<int>(Face::MinusX)].type = FaceType::Fixed;
  return spec;
}

// Deterministic pseudo-random right-hand side on the rows.
void fill_random(const Model& m, std::vector<Vec3>& b) {
  std::uint64_t seed = 12345;
  auto next = [&seed] {
    seed = seed * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<Real>(seed >> 11) / static_cast<Real>(1ull << 53) - 0.5;
  };
  for (Index p : m.op.rows) b[p] = Vec3(next(), next(), next());
}

// Relative error of the workspace's x against the dense solution of (I - beta K) x = b.
Real dense_error(const Model& m, const KrylovWorkspace& w) {
  const Index n = m.op.row_count();
  const Eigen::MatrixXd a =
      Eigen::MatrixXd::Identity(3 * n, 3 * n) - w.beta * dense_matrix(m.op, m.particle_count());
  Eigen::VectorXd b(3 * n), x(3 * n);
  for (Index r = 0; r < n; ++r) {
    b.segment<3>(3 * r) = w.b[m.op.rows[r]];
    x.segment<3>(3 * r) = w.x[m.op.rows[r]];
  }
  const Eigen::VectorXd exact = a.partialPivLu().solve(b);
  return (x - exact).norm() / exact.norm();
}

TEST(KrylovSolver, VariationalOperatorIsSymmetricAndStrongFormIsNot) {
  const Model variational = build_model(clamped_block(OperatorKind::Variational, 6, 5, 4));
  const Real av = operator_asymmetry(variational.op, variational.particle_count());
  ModelSpec corrected_spec = clamped_block(OperatorKind::Corrected, 6, 5, 4);
  const Model corrected = build_model(corrected_spec);
  const Real ac = operator_asymmetry(corrected.op, corrected.particle_count());
  corrected_spec.boundaries.stress_free_rule = StressFreeRule::Copy;
  corrected_spec.operator_kind = OperatorKind::Thesis;
  const Model thesis = build_model(corrected_spec);
  const Real at = operator_asymmetry(thesis.op, thesis.particle_count());
  std::printf("asymmetry: variational %.3g, corrected (traction-free) %.3g, thesis (copy) %.3g\n",
              av, ac, at);
  // Round-off only: the variational operator is the Hessian of an energy.
  EXPECT_LT(av, symmetry_tolerance);
  // The ghost rules make the strong forms non-symmetric by entries of order one.
  EXPECT_GT(ac, 1e-3);
  EXPECT_GT(at, 1e-3);
}

TEST(KrylovSolver, ConjugateGradientMatchesTheDenseSolve) {
  const Model m = build_model(clamped_block(OperatorKind::Variational, 6, 4, 3));
  KrylovWorkspace w;
  // beta of backward Euler at 100x the explicit limit: the system is badly conditioned.
  const Real dt = 100 * estimate_stability(m).dt_beeman;
  prepare_workspace(m.op, m.particle_count(), dt * dt, w);
  ASSERT_TRUE(w.symmetric);
  fill_random(m, w.b);
  const SolverSettings settings{KrylovMethod::Automatic, 1e-12, 2000};
  const SolveReport r = solve_implicit_system(m.op, settings, w);
  std::printf("CG: %d iterations, residual %.3g, error %.3g\n", r.iterations, r.residual,
              dense_error(m, w));
  EXPECT_EQ(r.method, KrylovMethod::ConjugateGradient);
  EXPECT_TRUE(r.converged);
  EXPECT_LE(r.residual, 1e-12);
  // The error is bounded by the condition number (about 1 + beta kappa_max, ~1e5 here)
  // times the residual: 1e-12 * 1e5.
  EXPECT_LT(dense_error(m, w), 1e-7);
}

TEST(KrylovSolver, BiCgStabMatchesTheDenseSolveOfANonsymmetricOperator) {
  ModelSpec spec = clamped_block(OperatorKind::Corrected, 6, 4, 3);
  spec.boundaries.stress_free_rule = StressFreeRule::Copy;  // non-symmetric, no growing mode
  const Model m = build_model(spec);
  KrylovWorkspace w;
  const Real dt = 10 * estimate_stability(m).dt_beeman;
  prepare_workspace(m.op, m.particle_count(), dt * dt, w);
  ASSERT_FALSE(w.symmetric);
  fill_random(m, w.b);
  const SolverSettings settings{KrylovMethod::Automatic, 1e-12, 2000};
  const SolveReport r = solve_implicit_system(m.op, settings, w);
  std::printf("BiCGSTAB: %d iterations, residual %.3g, error %.3g\n", r.iterations, r.residual,
              dense_error(m, w));
  EXPECT_EQ(r.method, KrylovMethod::BiCgStab);
  EXPECT_TRUE(r.converged);
  EXPECT_LE(r.residual, 1e-12);
  EXPECT_LT(dense_error(m, w), 1e-8);  // condition number ~1e3 times the residual
}

TEST(KrylovSolver, StopsAtMaxIterationsAndSaysSo) {
  const Model m = build_model(clamped_block(OperatorKind::Variational, 6, 4, 3));
  KrylovWorkspace w;
  prepare_workspace(m.op, m.particle_count(), 1e4, w);
  fill_random(m, w.b);
  const SolveReport r = solve_implicit_system(m.op, {KrylovMethod::Automatic, 1e-12, 3}, w);
  EXPECT_EQ(r.iterations, 3);
  EXPECT_FALSE(r.converged);
  EXPECT_GT(r.residual, 1e-12);
  EXPECT_EQ(r.tolerance, 1e-12);
}

TEST(KrylovSolver, ZeroRightHandSideGivesZeroWithoutIterating) {
  const Model m = build_model(clamped_block(OperatorKind::Variational, 4, 3, 3));
  KrylovWorkspace w;
  prepare_workspace(m.op, m.particle_count(), 10, w);
  for (Index p : m.op.rows) w.x[p] = Vec3(1, 2, 3);  // a warm start that is wrong
  const SolveReport r = solve_implicit_system(m.op, {}, w);
  EXPECT_EQ(r.iterations, 0);
  EXPECT_TRUE(r.converged);
  for (Index p : m.op.rows) EXPECT_EQ(w.x[p], Vec3::Zero());
}

bool bit_identical(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(Vec3)) == 0;
}

// Above parallel_threshold rows the loops and reductions run on several threads; the
// fixed chunks of the dot products keep the sums, and so every iterate, to the bit.
TEST(KrylovSolver, OneAndTwoThreadsAreBitIdentical) {
  for (OperatorKind op : {OperatorKind::Variational, OperatorKind::Corrected}) {
    ModelSpec spec = clamped_block(op, 18, 16, 15);
    spec.boundaries.stress_free_rule = StressFreeRule::Copy;
    const Model m = build_model(spec);
    ASSERT_GT(m.op.row_count(), 4096);
    std::vector<Vec3> result[2];
    int iterations[2] = {0, 0};
    const int threads_before = omp_get_max_threads();
    for (int t = 0; t < 2; ++t) {
      omp_set_num_threads(t + 1);
      KrylovWorkspace w;
      prepare_workspace(m.op, m.particle_count(), 50, w);
      fill_random(m, w.b);
      iterations[t] =
          solve_implicit_system(m.op, {KrylovMethod::Automatic, 1e-6, 500}, w).iterations;
      result[t] = w.x;
    }
    omp_set_num_threads(threads_before);
    EXPECT_GT(iterations[0], 2);
    EXPECT_EQ(iterations[0], iterations[1]);
    EXPECT_TRUE(bit_identical(result[0], result[1])) << "operator " << int(op);
  }
}

}  // namespace
}  // namespace sphcut
