#pragma once
// The right-hand side compiled into one sparse block operator (DESIGN.md section 3):
// acceleration_a = sum_k K_ak w_k + c_a, with w = d + T u, K already divided by rho and
// c holding the boundary constants and gravity.
#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "sphcut/core/huge_page_allocator.hpp"
#include "sphcut/core/shared_stencil.hpp"
#include "sphcut/core/types.hpp"

namespace sphcut {

// The operator's blocks: megabytes that a cut extends (huge_page_allocator.hpp).
using BlockArray = std::vector<Mat3, HugePageAllocator<Mat3>>;

struct CompiledOperator {
  std::vector<Index> rows;     // (rows) particle index of each row (the material particles)
  std::vector<Index> offsets;  // (rows + 1)
  std::vector<Index> columns;  // (entries) particle index k
  // K_ak, an exactly zero block being no coupling (below), where block_start says; read
  // them through row_blocks.
  BlockArray blocks;
  // Where each row's blocks are (docs/performance.md, "Blocks stored only where rows
  // differ"). Empty: every row's own, blocks[offsets[r] .. offsets[r + 1]). Else row r's own
  // blocks start at blocks[block_start[r]] (its offsets[r + 1] - offsets[r] of them), or,
  // with kStoredInStencil, the row is bitwise the stencil or its class, whose blocks it
  // reads: then its columns are exactly the row plus the stencil's or class's offsets, and the
  // stencil describes the operator. compile_operator and splice_rows store this way; a cut's
  // splice appends the rows it changes, leaving holes it packs when they outgrow the rest.
  std::vector<Index> block_start;  // (rows, or empty)
  static constexpr Index kStoredInStencil = -1;
  std::vector<Vec3> constant;  // (rows) c_a
  // Derived from the arrays above by compile_operator and kept up to date by splice_rows:
  // the rows that are bitwise the lattice's common stencil (shared_stencil.hpp). Ignored
  // when it does not describe this many rows (an operator assembled by hand).
  SharedStencil stencil;

  Index row_count() const { return static_cast<Index>(rows.size()); }
  std::size_t memory_bytes() const;
};

// Row r's blocks, in the order of its columns (block_start above).
inline const Mat3* row_blocks(const CompiledOperator& op, Index r) {
  if (op.block_start.empty()) return op.blocks.data() + op.offsets[r];
  const Index at = op.block_start[r];
  if (at >= 0) return op.blocks.data() + at;
  const SharedStencil& s = op.stencil;
  if (s.shared[r]) return s.block.data();
  return s.class_block.data() + s.class_begin[s.class_of[r] - 1];
}

// The block of entry e (offsets[r] <= e < offsets[r + 1]) of row r.
inline const Mat3& entry_block(const CompiledOperator& op, Index r, Index e) {
  return row_blocks(op, r)[e - op.offsets[r]];
}

// Every row's blocks stored again in entry order (block_start empty): before the stencil is
// dropped or derived afresh, which the stored rows would otherwise read.
void expand_blocks(CompiledOperator& op);

// Stores only the blocks of the rows that are neither the stencil's nor a class's with their
// columns (block_start above), packed in row order. Does nothing when the stencil does not
// describe op.
void store_only_differing_blocks(CompiledOperator& op);

// The room cuts get for the rows they make store blocks (splice_rows appends them): an
// eighth of the operator's entries, at 46^3 the rows of about 12 cut surfaces, reserved at
// once because growing the array copies every stored block.
constexpr std::size_t kCutRoomFraction = 8;

// Reserves that room and writes it once, so that the cuts that use it do not wait for fresh
// pages (about 10 us per 4 kB page here, docs/performance.md): CuttingSession does this
// before its first cut. No block room when every row stores its blocks (cuts then write in
// place). The stencil's class arrays get room for the classes cuts add as well.
void reserve_cut_room(CompiledOperator& op);

// Drops the stencil and classes (every row applied by its own blocks): expand_blocks, then
// no stencil. For the reference comparisons of tests and benchmarks.
void drop_stencil(CompiledOperator& op);

// The blocks of every entry, in entry order (as `blocks` is when block_start is empty).
BlockArray entry_blocks(const CompiledOperator& op);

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

// w as planes (structure of arrays): the x of every particle, then every y, then every z,
// as State::work_planes holds them for the fused step. The run kernel loads a run's
// neighbours from planes with contiguous vector loads instead of de-interleaving x y z
// triples (docs/performance.md, "Structure of arrays for w"); the products and sums are the
// same, so every result is bit for bit the interleaved one's.
struct Vec3Planes {
  const Real* x;
  const Real* y;
  const Real* z;
};
// apply with w given as planes: bit for bit the interleaved apply.
void apply(const CompiledOperator& op, const Vec3Planes& w, std::vector<Vec3>& out,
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
void apply_beeman(const CompiledOperator& op, const Vec3Planes& w, std::vector<Vec3>& out,
                  const BeemanCorrector& corrector, const FloatRows* rows_f = nullptr);

// The instruction set of the kernel for runs of stencil or class rows: AVX2 where the CPU
// has it (four particles per instruction), else the x86-64 baseline (two). Both do each
// particle's operations in the same order without FMA, so they give the same bits; tests
// switch between them to check. set_kernel_isa returns false (and changes nothing) when the
// CPU lacks the instruction set. Process-wide: not to be switched while applying. The density
// field's cone (surface/density_field.cpp) follows it too: AVX-512 or the baseline.
enum class KernelIsa : std::uint8_t { Baseline, Avx2, Avx512 };
KernelIsa kernel_isa();
bool set_kernel_isa(KernelIsa isa);

// The same from the per-row blocks alone (the stencil ignored): the reference path.
void apply_reference(const CompiledOperator& op, const std::vector<Vec3>& w, std::vector<Vec3>& out,
                     bool with_constant = true);

}  // namespace sphcut
