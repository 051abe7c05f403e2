#pragma once
// Comparing operators that cuts spliced with fresh compiles.
#include "sphcut/core/compile.hpp"
#include "sphcut/core/compiled_operator.hpp"

namespace sphcut::test_support {

// op without its explicit zero blocks (compile.hpp): the entries a fresh compile of the
// same model holds. The stencil is not carried over.
inline CompiledOperator without_explicit_zeros(const CompiledOperator& op) {
  CompiledOperator out;
  out.rows = op.rows;
  out.constant = op.constant;
  out.offsets.push_back(0);
  for (Index r = 0; r < op.row_count(); ++r) {
    for (Index e = op.offsets[r]; e < op.offsets[r + 1]; ++e)
      if (!is_explicit_zero(op.blocks[e])) {
        out.columns.push_back(op.columns[e]);
        out.blocks.push_back(op.blocks[e]);
      }
    out.offsets.push_back(static_cast<Index>(out.columns.size()));
  }
  return out;
}

}  // namespace sphcut::test_support
