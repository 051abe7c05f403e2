#pragma once
// The linear system of an implicit step on the compiled operator (docs/implicit.md):
//   (I - beta K) x = b   over the operator's rows,
// K the block-CSR operator of compiled_operator.hpp (already divided by rho, so the mass
// matrix is the identity) and beta = dt (dt + T) for backward Euler, dt^2/4 + T dt/2 for
// Newmark. Solved matrix-free with a block-Jacobi preconditioner (the inverse of each
// row's 3x3 diagonal block of I - beta K): conjugate gradients when K is symmetric (the
// variational operator, before and after cuts: I - beta K is then symmetric positive
// definite), BiCGSTAB otherwise (the strong-form operators with ghost rules).
//
// Deterministic: every row is computed by one thread, and every dot product is summed in
// fixed chunks of rows (their partial sums added in chunk order), so 1 and 2 threads give
// bit-identical results.
#include <cstdint>
#include <vector>

#include "sphcut/core/compiled_operator.hpp"
#include "sphcut/core/types.hpp"

namespace sphcut {

enum class KrylovMethod : std::uint8_t {
  Automatic,  // conjugate gradients if the operator is measured symmetric, else BiCGSTAB
  ConjugateGradient,
  BiCgStab,
};

struct SolverSettings {
  KrylovMethod method = KrylovMethod::Automatic;
  // Stop when |b - A x| <= tolerance |b| (Euclidean over the rows). The right-hand side
  // of both schemes is the step's change (of velocity or acceleration), so the error
  // shrinks with the motion: near equilibrium the increments, and their errors, vanish.
  Real tolerance = 1e-8;
  int max_iterations = 500;
};

// What one solve did (the latest step's; State::solve).
struct SolveReport {
  KrylovMethod method = KrylovMethod::Automatic;  // the one used (never Automatic after a solve)
  int iterations = 0;
  Real residual = 0;  // |b - A x| / |b| reached (0 when b = 0)
  Real tolerance = 0;
  bool converged = true;
};

// Reused between steps; rebuilt when the operator (a cut: mark_topology_change) or beta
// changes. Arrays span all particles (the operator's columns are particle indices).
struct KrylovWorkspace {
  std::vector<Vec3> b, x, r, r0, p, v, s, z, t;  // (particles)
  std::vector<Mat3> preconditioner;              // (rows) (I - beta K_aa)^-1
  std::vector<Real> partial;                     // (chunks) partial sums of dot products
  Real beta = -1;                                // the beta of `preconditioner`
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
// particle count grows).
void prepare_workspace(const CompiledOperator& op, Index particle_count, Real beta,
                       KrylovWorkspace& work);

// Solves (I - beta K) x = work.b starting from work.x; the solution is left in work.x.
// prepare_workspace must have been called for this operator and beta.
SolveReport solve_implicit_system(const CompiledOperator& op, const SolverSettings& settings,
                                  KrylovWorkspace& work);

}  // namespace sphcut
