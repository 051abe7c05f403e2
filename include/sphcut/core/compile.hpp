#pragma once
// Compiles pair blocks and source rules into the sparse block operator (DESIGN.md 3):
// row a of K w + c is sum_b B_ab (w_b|a - w_a) / rho + gravity, with w_b|a expanded
// through b's source rule into real particles.
#include <vector>

#include "sphcut/core/compiled_operator.hpp"

namespace sphcut {

struct Model;

CompiledOperator compile_operator(const Model& model);

}  // namespace sphcut
