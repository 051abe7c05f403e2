// The smoothed-aggregation multigrid preconditioner (multigrid.hpp) inside the implicit
// step's CG (krylov_solver.hpp): iterations independent of the refinement, the same
// solution as block Jacobi, through a cut, with fixed (Dirichlet) rows, thread counts.
#include "sphcut/core/multigrid.hpp"

#include <gtest/gtest.h>
#include <omp.h>

#include <Eigen/Dense>
#include <cstdint>
#include <cstring>

#include "sphcut/core/krylov_solver.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/cutting/split.hpp"

namespace sphcut {
namespace {

// A cube of side 1 at n particles per side (E = rho = 1), clamped at its base.
ModelSpec clamped_cube(Index nx, Index ny, Index nz, Real nu = 0.3) {
  ModelSpec spec;
  spec.material = {1.0, nu, 0.0, 1.0};
  spec.body.counts = {nx, ny, nz};
  spec.body.spacing = 1.0 / static_cast<Real>(nz);
  spec.operator_kind = OperatorKind::Variational;
  spec.gravity = Vec3(0, 0, -0.01);
  spec.boundaries.faces[static_cast<int>(Face::MinusZ)].type = FaceType::Fixed;
  return spec;
}

// A vertical plane x = x0 through the upper half (z > 0.45) of the cube, along y.
CutSurface upper_half_plane(Real x0) {
  CutSurface s;
  s.origin = Vec3(x0, -1, 0.45);
  s.edge = Vec3::UnitZ();
  s.sweep = Vec3::UnitY();
  s.edge_length = 2;
  s.sweep_length = 3;
  return s;
}

// Deterministic pseudo-random vector on the rows.
void fill_random(const Model& m, std::vector<Vec3>& b) {
  std::uint64_t seed = 12345;
  auto next = [&seed] {
    seed = seed * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<Real>(seed >> 11) / static_cast<Real>(1ull << 53) - 0.5;
  };
  for (Index p : m.op.rows) b[p] = Vec3(next(), next(), next());
}

SolveReport solve(const Model& m, Real beta, PreconditionerKind pk, Real tolerance,
                  KrylovWorkspace& w) {
  prepare_workspace(m.op, m.particle_count(), beta, w, pk, &m.lattice);
  fill_random(m, w.b);
  for (Index p : m.op.rows) w.x[p].setZero();
  SolverSettings settings{KrylovMethod::Automatic, tolerance, 5000};
  settings.preconditioner = pk;
  return solve_implicit_system(m.op, settings, w);
}

// Relative error of w.x against the dense solution of (I - beta K_ff) x = b_f (the free
// rows; all rows when w.fixed is empty).
Real dense_error(const Model& m, const KrylovWorkspace& w) {
  std::vector<Index> free_rows;
  for (Index r = 0; r < m.op.row_count(); ++r)
    if (w.fixed.empty() || !w.fixed[static_cast<std::size_t>(m.op.rows[r])]) free_rows.push_back(r);
  const Eigen::MatrixXd a = Eigen::MatrixXd::Identity(3 * m.op.row_count(), 3 * m.op.row_count()) -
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
  const Eigen::VectorXd exact = aff.llt().solve(bf);
  return (xf - exact).norm() / exact.norm();
}

// Mesh independence. The cube of side L = 1 (nu = 0.45, as tissue) refined from 8 to 16 and 24
// particles per side at a fixed beta E / (rho L^2) = 1 (dt = L / c for backward Euler: a wave
// crossing the body per step, as a 60 Hz frame does for a few centimetres of tissue), so beta
// kappa_max grows as n^2 (kappa_max ~ c^2 / h^2). Block Jacobi's iterations grow about as n (the
// square root of the condition number: measured 147, 262, 374 at 8^3, 16^3, 24^3); the V-cycle's
// nearly not: at 24^3 at most 1.6x those at 8^3 (measured 31, 40, 47: the unsmoothed aggregation's
// slow growth with the number of levels, docs/implicit.md#multigrid).
TEST(Multigrid, IterationsAreIndependentOfTheRefinement) {
  const Real beta = 1.0;
  int jacobi[3] = {0, 0, 0}, multigrid[3] = {0, 0, 0};
  const Index sizes[3] = {8, 16, 24};
  for (int k = 0; k < 3; ++k) {
    const Model m = build_model(clamped_cube(sizes[k], sizes[k], sizes[k], 0.45));
    KrylovWorkspace wj, wm;
    // Block Jacobi, the contrast, at 8^3 and 16^3 only (at 24^3 it alone would take most of
    // the test's time).
    const SolveReport rj =
        k < 2 ? solve(m, beta, PreconditionerKind::BlockJacobi, 1e-8, wj) : SolveReport{};
    const SolveReport rm = solve(m, beta, PreconditionerKind::Multigrid, 1e-8, wm);
    ASSERT_TRUE(rj.converged);
    ASSERT_TRUE(rm.converged);
    EXPECT_EQ(rm.preconditioner, PreconditionerKind::Multigrid);
    EXPECT_TRUE(rm.refactored);  // the hierarchy was built for this solve
    jacobi[k] = rj.iterations;
    multigrid[k] = rm.iterations;
    std::printf(
        "n = %d (%d rows): block Jacobi %d iterations, multigrid %d (%zu levels, "
        "operator complexity %.2f)\n",
        sizes[k], m.op.row_count(), rj.iterations, rm.iterations, wm.multigrid->levels.size(),
        wm.multigrid->complexity);
  }
  EXPECT_LE(multigrid[2], 1.6 * multigrid[0]);
  EXPECT_LE(multigrid[1], 1.6 * multigrid[0]);
  EXPECT_GT(jacobi[1], 1.5 * jacobi[0]);  // what the multigrid removes (measured 1.78x)
  EXPECT_LT(multigrid[1], jacobi[1] / 3);
}

// The same solution as block Jacobi, both against the dense solve: tolerance 1e-10 on a
// system of condition ~1e3 bounds the error by ~1e-7.
TEST(Multigrid, SolvesTheSameSystemAsBlockJacobi) {
  const Model m = build_model(clamped_cube(7, 6, 5));
  KrylovWorkspace wj, wm;
  const Real beta = 0.5;
  ASSERT_TRUE(solve(m, beta, PreconditionerKind::BlockJacobi, 1e-10, wj).converged);
  ASSERT_TRUE(solve(m, beta, PreconditionerKind::Multigrid, 1e-10, wm).converged);
  Real difference = 0, largest = 0;
  for (Index p : m.op.rows) {
    difference = std::max(difference, (wj.x[p] - wm.x[p]).norm());
    largest = std::max(largest, wj.x[p].norm());
  }
  std::printf("max |x_jacobi - x_multigrid| / max |x| = %.3g; dense errors %.3g, %.3g\n",
              difference / largest, dense_error(m, wj), dense_error(m, wm));
  EXPECT_LT(difference / largest, 1e-7);
  EXPECT_LT(dense_error(m, wm), 1e-7);
}

// Dirichlet rows (a clamp): the hierarchy is built on the free rows only; the solve is that
// of the principal subsystem, as for the other preconditioners.
TEST(Multigrid, FixedRowsAreEliminated) {
  const Model m = build_model(clamped_cube(8, 6, 5));
  KrylovWorkspace w;
  w.fixed.assign(static_cast<std::size_t>(m.particle_count()), 0);
  for (Index p : m.op.rows)
    if (m.reference_position[p].x() > 1.0) w.fixed[static_cast<std::size_t>(p)] = 1;
  const SolveReport r = solve(m, 1.0, PreconditionerKind::Multigrid, 1e-10, w);
  EXPECT_TRUE(r.converged);
  EXPECT_EQ(r.preconditioner, PreconditionerKind::Multigrid);
  const Real error = dense_error(m, w);
  std::printf("fixed rows: %d iterations, error %.3g\n", r.iterations, error);
  EXPECT_LT(error, 1e-7);  // condition ~1e3 x tolerance 1e-10
  for (Index p : m.op.rows)
    if (w.fixed[static_cast<std::size_t>(p)]) {
      EXPECT_EQ(w.x[p], Vec3::Zero());
    }
}

// A cut changes rows: the workspace is invalidated (mark_topology_change), the hierarchy is
// rebuilt for the cut operator, solves it to the tolerance, in about as many iterations.
TEST(Multigrid, IsRebuiltAtACutAndSolvesTheCutSystem) {
  Model m = build_model(clamped_cube(12, 8, 8));
  KrylovWorkspace w;
  const Real beta = 1.0;
  const SolveReport before = solve(m, beta, PreconditionerKind::Multigrid, 1e-10, w);
  const std::shared_ptr<const MultigridHierarchy> kept = w.multigrid;
  // A vertical cut through the upper half, along y (the split test's geometry).
  split_along(m, upper_half_plane(0.5 + 0.5 / 8), m.reference_position);
  w.valid = false;  // what mark_topology_change does
  const SolveReport after = solve(m, beta, PreconditionerKind::Multigrid, 1e-10, w);
  EXPECT_NE(w.multigrid, kept);
  EXPECT_TRUE(after.refactored);
  EXPECT_TRUE(after.converged);
  const Real error = dense_error(m, w);
  std::printf("before the cut %d iterations, after %d; error %.3g\n", before.iterations,
              after.iterations, error);
  EXPECT_LT(error, 1e-7);
  EXPECT_LE(after.iterations, 2 * before.iterations);
  // Same operator and beta: the next solve keeps the hierarchy.
  const std::shared_ptr<const MultigridHierarchy> rebuilt = w.multigrid;
  EXPECT_FALSE(solve(m, beta, PreconditionerKind::Multigrid, 1e-10, w).refactored);
  EXPECT_EQ(w.multigrid, rebuilt);
}

bool bit_identical(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(Vec3)) == 0;
}

// Above parallel_threshold rows the hierarchy's construction and the V-cycle run on several
// threads: each row by one thread, each sum in a fixed order, so bit-identical results.
TEST(Multigrid, OneAndTwoThreadsAreBitIdentical) {
  const Model m = build_model(clamped_cube(18, 16, 16));
  ASSERT_GT(m.op.row_count(), 4096);
  std::vector<Vec3> result[2];
  int iterations[2] = {0, 0};
  const int threads_before = omp_get_max_threads();
  for (int t = 0; t < 2; ++t) {
    omp_set_num_threads(t + 1);
    KrylovWorkspace w;
    iterations[t] = solve(m, 1.0, PreconditionerKind::Multigrid, 1e-8, w).iterations;
    result[t] = w.x;
  }
  omp_set_num_threads(threads_before);
  EXPECT_GT(iterations[0], 2);
  EXPECT_EQ(iterations[0], iterations[1]);
  EXPECT_TRUE(bit_identical(result[0], result[1]));
}

}  // namespace
}  // namespace sphcut
