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
  // (rows of the operator it was derived from) 1: the row is bitwise the stencil.
  std::vector<std::uint8_t> shared;
  Index shared_rows = 0;  // how many rows are 1 in `shared`

  // Whether this describes an operator with `rows` rows (else it is ignored).
  bool describes(Index rows) const { return shared.size() == static_cast<std::size_t>(rows); }
  std::size_t memory_bytes() const;
};

// The most common row of `op` (ties: the first), and the rows bitwise equal to it. No
// stencil (every row its own) when no row pattern occurs twice.
SharedStencil derive_shared_stencil(const CompiledOperator& op);

// Whether row r of `op` is bitwise the stencil: same length, same column offsets, same
// blocks (compared as bits, so -0.0 and 0.0 differ and NaN equals itself).
bool row_matches(const SharedStencil& stencil, const CompiledOperator& op, Index r);

}  // namespace sphcut
