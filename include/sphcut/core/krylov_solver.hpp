#pragma once
// The linear system of an implicit step on the compiled operator (docs/implicit.md):
//   (I - beta K) x = b   over the operator's rows,
// K the block-CSR operator of compiled_operator.hpp (already divided by rho, so the mass
// matrix is the identity) and beta = dt (dt + T) for backward Euler, dt^2/4 + T dt/2 for
// Newmark; rows held by a clamp are eliminated (KrylovWorkspace::fixed). Solved matrix-free
// with a block-Jacobi preconditioner (the inverse of each row's 3x3 diagonal block of
// I - beta K), a kept factorisation or a multigrid V-cycle (PreconditionerKind), the
// mat-vec through the compiled operator's `apply` (the lattice's shared stencil where rows
// are bitwise the stencil): conjugate gradients when K is symmetric
// (the variational operator, before and after cuts: I - beta K is then symmetric positive
// definite), BiCGSTAB otherwise (the strong-form operators with ghost rules).
//
// Deterministic: every row is computed by one thread, and every dot product is summed in
// fixed chunks of rows (their partial sums added in chunk order), so 1 and 2 threads give
// bit-identical results.
#include <cstdint>
#include <memory>
#include <vector>

#include "sphcut/core/compiled_operator.hpp"
#include "sphcut/core/multigrid.hpp"
#include "sphcut/core/types.hpp"

namespace sphcut {

enum class KrylovMethod : std::uint8_t {
  Automatic,  // conjugate gradients if the operator is measured symmetric, else BiCGSTAB
  ConjugateGradient,
  BiCgStab,
};

// The preconditioner of the solve (docs/implicit.md#preconditioners). The two factorisations
// are of I - beta K over the free rows (symmetric operators only: a measured non-symmetric
// operator falls back to block Jacobi, and SolveReport::preconditioner says so) and are
// kept between steps and across cuts, serving as a preconditioner of the changed operator
// until the iterations it has cost beyond those right after factoring add up to the
// factorisation's own cost (both counted in floating-point operations, so the rule is
// deterministic): then the next step refactors. Each factorisation runs on one thread, so
// results do not depend on the thread count.
enum class PreconditionerKind : std::uint8_t {
  BlockJacobi,         // the inverse of each row's 3x3 diagonal block
  IncompleteCholesky,  // Eigen::IncompleteCholesky (Lin-More, AMD ordering)
  Cholesky,            // Eigen::SimplicialLLT (AMD ordering): exact until the operator changes
  // A smoothed-aggregation V-cycle (multigrid.hpp), built in parallel for each operator,
  // fixed rows and beta (so rebuilt at every topology change); symmetric operators only.
  Multigrid,
};

struct SolverSettings {
  KrylovMethod method = KrylovMethod::Automatic;
  // Stop when |b - A x| <= tolerance |b| (Euclidean over the rows). The right-hand side
  // of both schemes is the step's change (of velocity or acceleration), so the error
  // shrinks with the motion: near equilibrium the increments, and their errors, vanish.
  Real tolerance = 1e-8;
  int max_iterations = 500;
  PreconditionerKind preconditioner = PreconditionerKind::BlockJacobi;
};

// What one solve did (the latest step's; State::solve).
struct SolveReport {
  KrylovMethod method = KrylovMethod::Automatic;  // the one used (never Automatic after a solve)
  PreconditionerKind preconditioner = PreconditionerKind::BlockJacobi;  // the one used
  // A factorisation preconditioner was (re)computed, or the multigrid hierarchy built, for
  // this solve.
  bool refactored = false;
  int iterations = 0;
  Real residual = 0;  // |b - A x| / |b| reached (0 when b = 0)
  Real tolerance = 0;
  bool converged = true;
};

// Reused between steps; rebuilt when the operator (a cut: mark_topology_change) or beta
// changes. Arrays span all particles (the operator's columns are particle indices).
struct SparseFactor;  // a factorisation of I - beta K (krylov_solver.cpp)

struct KrylovWorkspace {
  std::vector<Vec3> b, x, r, r0, p, v, s, z, t;  // (particles)
  std::vector<Mat3> preconditioner;              // (rows) (I - beta K_aa)^-1; I on fixed rows
  // (particles) 1 for a particle whose row is held by a Dirichlet condition (a clamp): the
  // system is then (I - beta K_ff) x_f = b_f over the free rows f, x = b = 0 on the fixed
  // ones (the prescribed values enter through b). Empty: no fixed rows. Changing it needs
  // valid = false.
  std::vector<std::uint8_t> fixed;
  // The factorisation preconditioner (settings.preconditioner), immutable once built and
  // shared by copies of the workspace; null: none yet. It may belong to an earlier operator
  // (before a cut) or to other fixed rows: it is then a preconditioner of the current one.
  std::shared_ptr<const SparseFactor> factor;
  bool factor_current = false;            // `factor` belongs to the current operator and fixed rows
  int factor_iterations = 0;              // iterations of the first solve after factoring
  Real factor_excess = 0;                 // iterations beyond those since, with a stale factor
  bool refactor = false;                  // the next prepare_workspace factors afresh
  Eigen::VectorXd factor_in, factor_out;  // (unknowns of `factor`) scratch of its solves
  // The multigrid preconditioner of the current operator, fixed rows and beta (null: none),
  // immutable and shared by copies of the workspace, and its scratch.
  std::shared_ptr<const MultigridHierarchy> multigrid;
  MultigridScratch multigrid_scratch;
  std::vector<Vec3> multigrid_in, multigrid_out;  // (fine unknowns)
  bool multigrid_built = false;                   // built by the latest prepare_workspace
  std::vector<Vec3> product;                      // (particles) K x of the mat-vec
  std::vector<Real> partial;                      // (chunks) partial sums of dot products
  Real beta = -1;                                 // the beta of `preconditioner`
  // Largest |K_ab - K_ba^T| over the largest |K_ab| entry, measured on the operator.
  Real asymmetry = 0;
  bool symmetric = false;
  bool valid = false;  // preconditioner and symmetry belong to the current operator
};

// Relative asymmetry of the operator: max over entries of |K_ab - K_ba^T| (a missing
// transposed entry counting as zero) over max |K_ab|. 0 for a symmetric operator.
Real operator_asymmetry(const CompiledOperator& op, Index particle_count);

// Below this relative asymmetry the operator counts as symmetric: the variational
// operator's is round-off (measured below 1e-15, after cuts too), the strong-form ones'
// are of order 1e-2 and more.
constexpr Real symmetry_tolerance = 1e-10;

// Measures symmetry (when the workspace is not valid) and builds the preconditioner for
// beta (when it is not the workspace's); sizes the arrays (allocating only when the
// particle count grows). A factorisation preconditioner is computed when there is none, when
// beta changed, or when `refactor` is set (by the previous solve, or by
// restart_preconditioner).
// `lattice` (the model's) lets the multigrid aggregate by the lattice's parity classes
// (multigrid.hpp); without it the aggregation is algebraic (strong couplings).
void prepare_workspace(const CompiledOperator& op, Index particle_count, Real beta,
                       KrylovWorkspace& work,
                       PreconditionerKind preconditioner = PreconditionerKind::BlockJacobi,
                       const Lattice* lattice = nullptr);

// Drops a kept factorisation, so that the next step factors the operator in force: a run
// calls it where it writes a checkpoint, since a resumed run starts without one, and both
// then solve with the same factor.
void restart_preconditioner(KrylovWorkspace& work);

// Solves (I - beta K) x = work.b starting from work.x; the solution is left in work.x.
// prepare_workspace must have been called for this operator and beta.
SolveReport solve_implicit_system(const CompiledOperator& op, const SolverSettings& settings,
                                  KrylovWorkspace& work);

}  // namespace sphcut
