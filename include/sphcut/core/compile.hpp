#pragma once
// Compiles pair blocks and source rules into the sparse block operator (DESIGN.md 3):
// row a of K w + c is sum_b B_ab (w_b|a - w_a) / rho + gravity, with w_b|a expanded
// through b's source rule into real particles.
#include <vector>

#include "sphcut/core/compiled_operator.hpp"

namespace sphcut {

struct Model;

CompiledOperator compile_operator(const Model& model);

// Only the rows of `rows` (particles with state, in increasing order), as they are in a
// full compile of the model now: the recompile of a model edit (DESIGN.md section 3).
CompiledOperator compile_operator_rows(const Model& model, const std::vector<Index>& rows);
// The same into `out`; the variational operator reuses the capacity of out's arrays.
void compile_operator_rows(const Model& model, const std::vector<Index>& rows,
                           CompiledOperator& out);

// Replaces op's rows by the patch's (adding the patch rows op lacks) and drops the rows
// of particles that no longer have state. When every patch row's columns are among its old
// row's and no row is dropped (a cut), the rows keep their slots: a coupling the patch row
// lost stays as an explicit zero block, so a row's entries are a superset of a fresh
// compile's, with the same products otherwise (a zero block adds a zero to the row's sum).
void splice_rows(CompiledOperator& op, const CompiledOperator& patch,
                 const std::vector<ParticleKind>& kind);

}  // namespace sphcut
