// The implicit step's linear solver (krylov_solver.hpp): symmetry measurement, CG and
// BiCGSTAB against dense solves, iteration limits, determinism across thread counts, fixed
// (Dirichlet) rows and the factorisation preconditioners.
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

// Dirichlet rows (a clamp, implicit_step_with_clamps): the fixed rows are eliminated, the
// free ones solve the principal subsystem (I - beta K_ff) x_f = b_f.
TEST(KrylovSolver, FixedRowsAreEliminatedFromTheSystem) {
  const Model m = build_model(clamped_block(OperatorKind::Variational, 6, 4, 3));
  const Real dt = 100 * estimate_stability(m).dt_beeman;
  for (PreconditionerKind pk :
       {PreconditionerKind::BlockJacobi, PreconditionerKind::IncompleteCholesky,
        PreconditionerKind::Cholesky}) {
    KrylovWorkspace w;
    w.fixed.assign(static_cast<std::size_t>(m.particle_count()), 0);
    std::vector<Index> free_rows;
    for (Index r = 0; r < m.op.row_count(); ++r) {
      const Index p = m.op.rows[r];
      if (m.reference_position[p].x() > 4.0)
        w.fixed[static_cast<std::size_t>(p)] = 1;  // the +x end, as a clamp would hold it
      else
        free_rows.push_back(r);
    }
    prepare_workspace(m.op, m.particle_count(), dt * dt, w, pk);
    fill_random(m, w.b);  // nonzero on the fixed rows too: the solver must ignore them
    for (Index p : m.op.rows) w.x[p] = Vec3(1, 1, 1);  // a warm start, wrong on the fixed rows
    SolverSettings settings{KrylovMethod::Automatic, 1e-12, 2000};
    settings.preconditioner = pk;
    const SolveReport r = solve_implicit_system(m.op, settings, w);
    EXPECT_TRUE(r.converged);
    EXPECT_EQ(r.preconditioner, pk);
    const Eigen::MatrixXd a =
        Eigen::MatrixXd::Identity(3 * m.op.row_count(), 3 * m.op.row_count()) -
        w.beta * dense_matrix(m.op, m.particle_count());
    const Index nf = static_cast<Index>(free_rows.size());
    Eigen::MatrixXd aff(3 * nf, 3 * nf);
    Eigen::VectorXd bf(3 * nf), xf(3 * nf);
    for (Index i = 0; i < nf; ++i) {
      for (Index j = 0; j < nf; ++j)
        aff.block<3, 3>(3 * i, 3 * j) = a.block<3, 3>(3 * free_rows[i], 3 * free_rows[j]);
      bf.segment<3>(3 * i) = w.b[m.op.rows[free_rows[i]]];
      xf.segment<3>(3 * i) = w.x[m.op.rows[free_rows[i]]];
    }
    const Eigen::VectorXd exact = aff.partialPivLu().solve(bf);
    const Real error = (xf - exact).norm() / exact.norm();
    std::printf("fixed rows, preconditioner %d: %d iterations, error %.3g\n", int(pk), r.iterations,
                error);
    EXPECT_LT(error, 1e-7);  // as ConjugateGradientMatchesTheDenseSolve: cond ~1e5 x 1e-12
    for (Index p : m.op.rows)
      if (w.fixed[static_cast<std::size_t>(p)]) {
        EXPECT_EQ(w.x[p], Vec3::Zero());
        EXPECT_EQ(w.b[p], Vec3::Zero());
      }
  }
}

// The factorisations: the Cholesky factor solves the system it belongs to in one iteration
// (up to round-off), the incomplete one in fewer than block Jacobi.
TEST(KrylovSolver, FactorisationPreconditionersCutTheIterations) {
  const Model m = build_model(clamped_block(OperatorKind::Variational, 8, 5, 4));
  const Real dt = 100 * estimate_stability(m).dt_beeman;
  int iterations[3] = {0, 0, 0};
  for (PreconditionerKind pk :
       {PreconditionerKind::BlockJacobi, PreconditionerKind::IncompleteCholesky,
        PreconditionerKind::Cholesky}) {
    KrylovWorkspace w;
    prepare_workspace(m.op, m.particle_count(), dt * dt, w, pk);
    fill_random(m, w.b);
    SolverSettings settings{KrylovMethod::Automatic, 1e-10, 2000};
    settings.preconditioner = pk;
    const SolveReport r = solve_implicit_system(m.op, settings, w);
    iterations[static_cast<int>(pk)] = r.iterations;
    std::printf("preconditioner %d: %d iterations, error %.3g\n", int(pk), r.iterations,
                dense_error(m, w));
    EXPECT_TRUE(r.converged);
    EXPECT_EQ(r.refactored, pk != PreconditionerKind::BlockJacobi);
    EXPECT_LT(dense_error(m, w), 1e-5);  // cond ~1e5 times the residual 1e-10
  }
  EXPECT_LE(iterations[2], 2);  // exact factor: one step, two if round-off leaves 1e-10
  EXPECT_LT(iterations[1], iterations[0] / 2);
}

// After the operator changes (a cut, another material, other fixed rows) a kept factor
// preconditions the new system; when it needs too many iterations the next prepare
// refactors, and restart_preconditioner drops it.
TEST(KrylovSolver, AKeptFactorPreconditionsAChangedOperatorUntilItIsRenewed) {
  ModelSpec spec = clamped_block(OperatorKind::Variational, 8, 5, 4);
  const Model before = build_model(spec);
  // Every block changes, the volumetric part most: a stale factor is a poor one.
  spec.material.youngs_modulus = 3.0;
  spec.material.poisson_ratio = 0.49;
  const Model after = build_model(spec);
  const Real beta = 1e4;
  SolverSettings settings{KrylovMethod::Automatic, 1e-10, 2000};
  settings.preconditioner = PreconditionerKind::Cholesky;
  KrylovWorkspace w;
  prepare_workspace(before.op, before.particle_count(), beta, w, settings.preconditioner);
  fill_random(before, w.b);
  const SolveReport first = solve_implicit_system(before.op, settings, w);
  EXPECT_TRUE(first.refactored);
  const std::shared_ptr<const SparseFactor> kept = w.factor;
  w.valid = false;  // what mark_topology_change does
  prepare_workspace(after.op, after.particle_count(), beta, w, settings.preconditioner);
  EXPECT_EQ(w.factor, kept);
  fill_random(after, w.b);
  for (Index p : after.op.rows) w.x[p].setZero();
  const SolveReport stale = solve_implicit_system(after.op, settings, w);
  std::printf("fresh factor %d iterations, kept factor on the changed operator %d\n",
              first.iterations, stale.iterations);
  EXPECT_TRUE(stale.converged);
  EXPECT_FALSE(stale.refactored);
  EXPECT_LT(dense_error(after, w), 1e-5);
  // The renewal rule: refactor once the extra iterations' operations reach the
  // factorisation's; one solve here may or may not get there.
  EXPECT_GT(stale.iterations, 2 * first.iterations + 4);  // a poor preconditioner now
  EXPECT_EQ(w.factor_excess, static_cast<Real>(stale.iterations - first.iterations));
  w.refactor = true;  // as the rule sets it after enough such solves
  prepare_workspace(after.op, after.particle_count(), beta, w, settings.preconditioner);
  EXPECT_NE(w.factor, kept);
  for (Index p : after.op.rows) w.x[p].setZero();
  const SolveReport renewed = solve_implicit_system(after.op, settings, w);
  EXPECT_TRUE(renewed.refactored);
  EXPECT_LE(renewed.iterations, 2);
  restart_preconditioner(w);
  EXPECT_EQ(w.factor, nullptr);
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

// The incomplete factorisation is computed and applied on one thread: still bit-identical.
TEST(KrylovSolver, IncompleteCholeskyIsBitIdenticalOnOneAndTwoThreads) {
  const Model m = build_model(clamped_block(OperatorKind::Variational, 18, 16, 15));
  ASSERT_GT(m.op.row_count(), 4096);
  SolverSettings settings{KrylovMethod::Automatic, 1e-8, 500};
  settings.preconditioner = PreconditionerKind::IncompleteCholesky;
  std::vector<Vec3> result[2];
  int iterations[2] = {0, 0};
  const int threads_before = omp_get_max_threads();
  for (int t = 0; t < 2; ++t) {
    omp_set_num_threads(t + 1);
    KrylovWorkspace w;
    prepare_workspace(m.op, m.particle_count(), 50, w, settings.preconditioner);
    fill_random(m, w.b);
    iterations[t] = solve_implicit_system(m.op, settings, w).iterations;
    result[t] = w.x;
  }
  omp_set_num_threads(threads_before);
  EXPECT_GT(iterations[0], 1);
  EXPECT_EQ(iterations[0], iterations[1]);
  EXPECT_TRUE(bit_identical(result[0], result[1]));
}

}  // namespace
}  // namespace sphcut
