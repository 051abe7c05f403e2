#pragma once
// Smoothed-aggregation algebraic multigrid for the implicit step's system (I - beta K) over
// the free rows (docs/implicit.md#multigrid): a V-cycle used as the preconditioner of CG,
// time.solver.preconditioner "multigrid".
//
// Why written here rather than taken from a package: the packaged AMG libraries that fit
// (hypre's BoomerAMG, libhypre-dev; Trilinos ML/MueLu; PETSc GAMG) are MPI libraries: a
// user of sphcut would have to link MPI and the library would have to call MPI_Init (or
// require its caller to), which a simulation embedded in a viewer or in Python cannot
// assume; their OpenMP paths do not promise results independent of the thread count, and
// none reads the 3x3 block-CSR operator without a copy into its own format. The operator
// here is SPD with 3x3 blocks and lives on a lattice, so a small aggregation AMG is enough.
//
// Hierarchy (docs/implicit.md#multigrid): on a lattice (the model's, passed in), aggregates
// of the rows of one parity class (the 8 interleaved sub-lattices of spacing 2h) in a
// 2x2x2 block of that sub-lattice's cells, halved again at every level. The SPH gradient is
// odd, so each checkerboard pattern (constant on each sub-lattice) has no gradient in the
// bulk: smoothly modulated, these are low-energy modes of K which point smoothers cannot
// reduce and aggregates mixing parities cannot represent (with them the iterations grew
// as block Jacobi's, about as 1/h). Without a lattice: greedy aggregation of strongly
// coupled rows (Vanek, Mandel & Brezina 1996). The tentative prolongator carries the three
// translations (a 3x3 identity block per fine row), optionally smoothed by one damped
// block-Jacobi step; coarse matrices by the Galerkin product P^T A P, down to at most
// `coarsest_rows` rows, solved there by a dense Cholesky factor. Smoother: Chebyshev on
// D^-1 A (D the 3x3 diagonal blocks), the same polynomial before and after the coarse
// correction, so the V-cycle is a symmetric positive definite operator (a valid CG
// preconditioner). Every loop computes each row on one thread and every sum in a fixed
// order: results do not depend on the thread count.
#include <cstdint>
#include <memory>
#include <vector>

#include "sphcut/core/types.hpp"

namespace sphcut {

struct CompiledOperator;
struct Lattice;

// A square or rectangular matrix of 3x3 blocks in compressed rows (columns sorted).
struct BlockMatrix {
  Index columns_count = 0;
  std::vector<Index> offsets{0};  // (rows + 1)
  std::vector<Index> columns;     // (entries)
  std::vector<Mat3> blocks;       // (entries)
  Index rows() const { return static_cast<Index>(offsets.size()) - 1; }
  Index entries() const { return static_cast<Index>(columns.size()); }
};

struct MultigridLevel {
  BlockMatrix a;                       // the level's matrix
  std::vector<Mat3> inverse_diagonal;  // (rows) inverse 3x3 diagonal blocks of a
  Real lambda_max = 0;                 // upper bound of the spectrum of D^-1 a used by Chebyshev
  BlockMatrix prolongation;            // (rows) x (next level's rows); empty on the coarsest
  BlockMatrix restriction;             // its transpose
};

struct MultigridSettings {
  Real strength = 0.25;       // |A_ij| >= strength * max_k |A_ik| (k != i): strong coupling
  int smoothing_degree = 2;   // Chebyshev degree of each pre- and post-smoothing
  Index coarsest_rows = 120;  // a level at most this large is solved by dense Cholesky
  // Smoothing the tentative prolongator (smoothed aggregation) cuts the iterations a little
  // more but widens the coarse stencils and multiplies the build's cost: off by default.
  bool smooth_prolongation = false;
};

struct MultigridHierarchy {
  Real beta = 0;
  int smoothing_degree = 2;
  std::vector<Index> slot;      // (particles at build time) fine unknown of the particle, -1 none
  std::vector<Index> particle;  // (fine unknowns) its particle
  std::vector<MultigridLevel> levels;  // [0] the finest
  std::vector<Real> coarsest_factor;   // dense lower Cholesky factor of the coarsest a
  Index coarsest_size = 0;             // 3 x rows of the coarsest level
  bool coarsest_direct = false;  // false: coarsening stalled above coarsest_rows, smoothed only
  // Total block entries of all levels over those of the finest (operator complexity).
  Real complexity = 0;
};

// Scratch of the V-cycle (one set of vectors per level), kept in the solver's workspace.
struct MultigridScratch {
  std::vector<std::vector<Vec3>> x, b, r, d;
};

// The hierarchy of (I - beta K) over the rows of `op` that are not `fixed` (fixed may be
// empty: none). Null if a level's diagonal block or the coarsest matrix is not positive
// definite.
std::shared_ptr<const MultigridHierarchy> build_multigrid(const CompiledOperator& op,
                                                          Index particle_count, Real beta,
                                                          const std::vector<std::uint8_t>& fixed,
                                                          const Lattice* lattice = nullptr,
                                                          const MultigridSettings& settings = {});

// out = V-cycle applied to in, both over the fine unknowns (in the order of `particle`).
void apply_multigrid(const MultigridHierarchy& h, MultigridScratch& scratch,
                     const std::vector<Vec3>& in, std::vector<Vec3>& out);

}  // namespace sphcut
