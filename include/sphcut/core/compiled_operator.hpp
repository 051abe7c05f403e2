#pragma once
// The right-hand side compiled into one sparse block operator (DESIGN.md section 3):
// acceleration_a = sum_k K_ak w_k + c_a, with w = d + T u, K already divided by rho and
// c holding the boundary constants and gravity.
#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "sphcut/core/shared_stencil.hpp"
#include "sphcut/core/types.hpp"

namespace sphcut {

struct CompiledOperator {
  std::vector<Index> rows;     // (rows) particle index of each row (the material particles)
  std::vector<Index> offsets;  // (rows + 1)
  std::vector<Index> columns;  // (entries) particle index k
  std::vector<Mat3> blocks;    // (entries) K_ak; an exactly zero block is no coupling (below)
  std::vector<Vec3> constant;  // (rows) c_a
  // Derived from the arrays above by compile_operator and kept up to date by splice_rows:
  // the rows that are bitwise the lattice's common stencil (shared_stencil.hpp). Ignored
  // when it does not describe this many rows (an operator assembled by hand).
  SharedStencil stencil;

  Index row_count() const { return static_cast<Index>(rows.size()); }
  std::size_t memory_bytes() const;
};

// Empties op (no rows, no stencil), keeping its arrays' capacity for the next fill: a cut's
// recompile refills megabytes of patch from cut to cut.
void clear_keeping_capacity(CompiledOperator& op);

// Whether an entry's block is exactly zero. A cut's splice keeps the slots of the couplings
// it removes as such explicit zeros (splice_rows, compile.hpp), so the entries of a cut
// operator are a superset of a fresh compile's; what builds a pattern from the entries (the
// sparse factor, the multigrid hierarchy, the checksum) leaves them out.
inline bool is_explicit_zero(const Mat3& block) { return (block.array() == 0).all(); }

// The operator as a dense (3 rows) x (3 rows) matrix, rows and columns in the order of
// `rows`: for spectra of small models (tests, the growing-mode probe).
Eigen::MatrixXd dense_matrix(const CompiledOperator& op, Index particle_count);

// out[rows[r]] = sum K w + (with_constant ? c : 0) for every row; other entries untouched.
// Shared and classed rows read the stencil's or class's blocks. A row applied without
// pairs is bit for bit apply_reference's (the same products summed in the same order); a
// paired one (shared_stencil.hpp) differs from it by the pairs' round-off. Either way the
// result is the same for any number of threads.
void apply(const CompiledOperator& op, const std::vector<Vec3>& w, std::vector<Vec3>& out,
           bool with_constant = true);

// A float copy of the blocks of the rows that are neither the shared stencil's nor a
// class's (the only blocks `apply` streams from memory): IntegratorSettings::float_blocks,
// docs/performance.md. Row r's blocks are block[begin[r]] .. block[begin[r + 1] - 1], in
// the order of its columns; a shared or classed row has none: it reads its stencil or class,
// paired ones in double, unpaired ones rounded to float as its own copy would be (so that
// which carries a row never shows). Products and sums stay double, so a row's result
// differs from the double one by at most 2^-24 sum_e |K_e| |w_e| (each block entry rounded
// once) plus the sums' double round-off.
struct FloatRows {
  std::vector<Eigen::Matrix3f> block;
  std::vector<Index> begin;  // (rows + 1)
  // Whether this was built for an operator of `rows` rows with `entries` blocks to copy.
  bool describes(const CompiledOperator& op) const;
  std::size_t memory_bytes() const;
};
FloatRows make_float_rows(const CompiledOperator& op);

// apply with the non-shared rows' blocks read from `rows_f` (make_float_rows(op)).
void apply_float(const CompiledOperator& op, const FloatRows& rows_f, const std::vector<Vec3>& w,
                 std::vector<Vec3>& out, bool with_constant = true);

// Beeman's corrector fused into apply (integrator.cpp, docs/performance.md): for every row p,
// out[p] = sum K w + c as apply writes it, then
// velocity[p] += (dt / 12) (5 out[p] + 8 acceleration[p] - previous_acceleration[p]),
// the expression of the unfused corrector, so the result is bit for bit the same.
struct BeemanCorrector {
  const Vec3* acceleration;
  const Vec3* previous_acceleration;
  Vec3* velocity;
  Real dt;
};
// With `rows_f` non-null, the non-shared rows' blocks come from it (apply_float).
void apply_beeman(const CompiledOperator& op, const std::vector<Vec3>& w, std::vector<Vec3>& out,
                  const BeemanCorrector& corrector, const FloatRows* rows_f = nullptr);

// The instruction set of the kernel for runs of stencil or class rows: AVX2 where the CPU
// has it (four particles per instruction), else the x86-64 baseline (two). Both do each
// particle's operations in the same order without FMA, so they give the same bits; tests
// switch between them to check. set_kernel_isa returns false (and changes nothing) when the
// CPU lacks the instruction set. Process-wide: not to be switched while applying.
enum class KernelIsa : std::uint8_t { Baseline, Avx2, Avx512 };
KernelIsa kernel_isa();
bool set_kernel_isa(KernelIsa isa);

// The same from the per-row blocks alone (the stencil ignored): the reference path.
void apply_reference(const CompiledOperator& op, const std::vector<Vec3>& w, std::vector<Vec3>& out,
                     bool with_constant = true);

}  // namespace sphcut
