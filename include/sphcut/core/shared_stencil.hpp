#pragma once
// The lattice's common stencil, derived from a compiled operator (docs/performance.md):
// away from faces, ghosts, hybrids, clamps and cuts every row of the operator holds the
// same blocks at the same column offsets (column particle minus row particle). Those rows
// are found by comparing rows bitwise, so the compiled operator stays the single source of
// truth: a shared row reads its blocks from the one stencil (a few kB that stay in cache)
// instead of streaming its own, and gives bit for bit the result of its own blocks. A row
// that a cut recompiles is compared again and drops out of the class when it differs.
#include <cstdint>
#include <vector>

#include "sphcut/core/types.hpp"

namespace sphcut {

struct CompiledOperator;

struct SharedStencil {
  std::vector<Index> offset;  // (entries of the stencil) column particle - row particle
  std::vector<Mat3> block;    // (entries of the stencil)
  // The blocks rounded to float, for float mode when the stencil is not paired (what the
  // rows' FloatRows copies would hold; a paired stencil reads double pair blocks).
  std::vector<Mat3> block_float;
  // (rows of the operator it was derived from) 1: the row is bitwise the stencil.
  std::vector<std::uint8_t> shared;
  Index shared_rows = 0;  // how many rows are 1 in `shared`

  // The stencil's pairs: the interior stencils of the elasticity operators are
  // point-symmetric (a lattice and an isotropic material are unchanged by x -> -x), so the
  // entries at offsets o and -o hold the same block up to the round-off of their assembly
  // (1.9e-16 relative, measured). The kernel then adds P (w[p + o] + w[p - o]) once per
  // pair, P the mean of the two blocks: half the block products of the row. Its result is
  // the row's own up to a stated round-off (docs/performance.md), no longer bit for bit.
  // Empty: every entry is applied, bit for bit the row's own blocks.
  //
  // With `pairing` (derive_shared_stencil's default) every point-symmetric row is applied
  // paired, whatever carries it: derive_shared_stencil and splice_rows put each such row in
  // the stencil or in a class (a class of its own when no other row shares its pattern), so
  // that a row's result depends on its own blocks alone, not on the history that chose the
  // stencil (derived before a cut and kept through it, or afresh on the cut model by a
  // checkpoint restore or a rebuild). clear_pairs turns it off.
  std::vector<Index> pair_offset;  // o > 0 of each pair
  std::vector<Mat3> pair_block;    // (B_o + B_-o) / 2
  Index centre = -1;               // the entry at offset 0 (with pairs), or -1
  bool paired() const { return !pair_offset.empty(); }

  // Further row classes (derive_shared_stencil): row patterns other than the stencil's
  // that at least kMinClassRows rows share bitwise, such as the rows of one kind of face,
  // edge or corner. A classed row reads its blocks from its class (in cache) instead of
  // streaming its own; with the same products in the same order, bit for bit. Class c's
  // entries are class_offset/class_block[class_begin[c] .. class_begin[c + 1]);
  // class_block_float holds them rounded to float (what a row's FloatRows copy would
  // hold), so that float mode too gives a classed row exactly its own result: which rows
  // are classed never shows in a result, so it may depend on history (splice_rows
  // classes the rows it recompiles by their own patterns; a fresh derivation may class them
  // differently).
  // A point-symmetric class (with `pairing`) is applied by its pairs, as the stencil:
  // class_pair_offset/class_pair_block[class_pair_begin[c] .. class_pair_begin[c + 1]) and
  // the centre entry class_centre[c] (an index into class_offset, or -1). Its blocks stay
  // double in float mode too (as the stencil's), so that it does not matter which carries
  // a row. Other classes have an empty range.
  std::vector<std::uint16_t> class_of;  // (rows, or empty) the row's class + 1; 0: none
  std::vector<Index> class_begin;       // (classes + 1)
  std::vector<Index> class_offset;      // column particle - row particle
  std::vector<Mat3> class_block;
  std::vector<Mat3> class_block_float;
  std::vector<Index> class_pair_begin;  // (classes + 1)
  std::vector<Index> class_pair_offset;
  std::vector<Mat3> class_pair_block;
  std::vector<Index> class_centre;  // (classes)
  bool pairing = false;
  // Particles between lattice neighbours along y (points per x line, ghosts included):
  // class rows with no neighbour along x in their class (those of an x face, or on either
  // side of a cut across x) are applied in runs along y, rows p, p + run_stride, ...
  // (compiled_operator.cpp), which vectorise where runs of one would not. 0: no such runs.
  // Set by compile_operator; which runs carry a row never shows in its result.
  Index run_stride = 0;
  Index class_entries = 0;  // entries of all classed rows together
  Index classed_rows = 0;   // how many rows have a class

  // Whether this describes an operator with `rows` rows (else it is ignored).
  bool describes(Index rows) const { return shared.size() == static_cast<std::size_t>(rows); }
  // Whether the classes describe such an operator too.
  bool classes_describe(Index rows) const {
    return describes(rows) && class_of.size() == static_cast<std::size_t>(rows);
  }
  Index class_count() const {
    return class_begin.empty() ? 0 : static_cast<Index>(class_begin.size()) - 1;
  }
  bool class_paired(Index c) const { return class_pair_begin[c + 1] > class_pair_begin[c]; }
  std::size_t memory_bytes() const;
};

// The most common row of `op` (ties: the first), and the rows bitwise equal to it, paired
// when point-symmetric. No stencil (every row its own) when no row pattern occurs twice.
// Then the classes: every other pattern at least kMinClassRows rows share (at most
// kMaxClasses, the most common first; ties by first row) and every point-symmetric one,
// numbered in order of their first row. `pairing` on.
constexpr Index kMinClassRows = 8;   // below it, the class's blocks cost more than they save
constexpr Index kMaxClasses = 4096;  // of the frequent ones; the point-symmetric ones come on top
SharedStencil derive_shared_stencil(const CompiledOperator& op);

// The class + 1 for row r of `from`, a row splice_rows brings in that is not the stencil's:
// with `pairing` and a point-symmetric row, the class of its pattern (added when new), else
// 0 (an unpaired class never showing in a result, the rest are left to classes_for_new_rows).
std::uint16_t class_for_new_row(SharedStencil& stencil, const CompiledOperator& from, Index r);

// class_for_new_row for each of `rows` in turn (the same classes, added in the same order),
// the rows' pairs found on the OpenMP threads.
std::vector<std::uint16_t> paired_classes_for_new_rows(SharedStencil& stencil,
                                                       const CompiledOperator& from,
                                                       const std::vector<Index>& rows);

// Classes for rows of `from` that a splice brings in without one (not the stencil's, not
// point-symmetric): each row bitwise equal to an existing class joins it, and every other
// pattern that at least kMinClassRows of `rows` share becomes a new class (unpaired, in
// order of its first row; none once the stencil has 2 kMaxClasses classes). The class + 1 of each
// row of `rows`, 0 for none. A classed unpaired row gives its own blocks' bits, so this changes no
// result, only which rows stream their blocks: after a cut, the rows along it share a few patterns
// (docs/performance.md).
std::vector<std::uint16_t> classes_for_new_rows(SharedStencil& stencil,
                                                const CompiledOperator& from,
                                                const std::vector<Index>& rows);

// Whether row r's entries at o and -o exist for every o and agree within kPairTolerance
// (as pair_stencil checks a stencil).
bool row_is_point_symmetric(const CompiledOperator& op, Index r);

// Every row applied by its own blocks again, bit for bit (the stencil's and classes' pairs
// removed, `pairing` off): for the reference comparisons of tests and benchmarks.
void clear_pairs(SharedStencil& stencil);

// Recounts class_entries and classed_rows from class_of (after splice_rows edits it).
void count_classes(SharedStencil& stencil, const CompiledOperator& op);

// Fills the pairs of a stencil whose entries at o and -o exist for every o and agree
// within `tolerance` relative to the larger block (entrywise); leaves them empty
// otherwise. derive_shared_stencil does this for the stencil and the classes.
// kPairTolerance is far above the assembly's round-off and far below any physical
// asymmetry (a face or a cut changes blocks by O(1)).
constexpr Real kPairTolerance = 1e-13;
void pair_stencil(SharedStencil& stencil, Real tolerance);

// Whether row r of `op` is bitwise class c of the stencil (as row_matches).
bool row_matches_class(const SharedStencil& stencil, Index c, const CompiledOperator& op, Index r);

// Whether row r of `op` is bitwise the stencil: same length, same column offsets, same
// blocks (compared as bits, so -0.0 and 0.0 differ and NaN equals itself).
bool row_matches(const SharedStencil& stencil, const CompiledOperator& op, Index r);

}  // namespace sphcut
