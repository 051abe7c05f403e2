#pragma once
// An energy-based (variational) operator. The strong-form Hessian operator with
// traction-free ghosts is not symmetric, and its spectrum acquires eigenvalues with a
// positive real part for thin bodies and high Poisson ratios (measured: docs/physics.md).
// Deriving the forces from a discrete energy makes the operator symmetric negative
// semi-definite, hence stable for every nu in (-1, 0.5), with sigma n = 0 as the natural
// condition on free faces:
//   E = sum_c V_c [ psi(G_c) + 1/2 sum_b gamma_cb |e_cb|^2 ],
//   G_c = sum_b (w_b|c - w_c) g_cb^T      (linearly corrected kernel gradient; stencil:
//                                          material neighbours and fixed-face ghosts),
//   psi(G) = lambda/2 tr(G)^2 + mu/4 |G + G^T|^2,
//   e_cb = (w_b|c - w_c) - G_c (xi_b - xi_c)   (what G_c does not explain of the pair),
//   gamma_cb = alpha mu V_b W~_cb / |xi_b - xi_c|^2,
// and rho V a_t = -dE/dw_t. The hourglass term (Ganzenmueller 2015) gives the odd-even
// modes that central gradients cannot see a stiffness; it vanishes for affine fields
// everywhere and, on the uniform interior stencil, for quadratic ones, so the interior
// stays exact for quadratics and every affine field meeting the conditions is exact.
// The stencil spans two neighbour hops (125 blocks per row for h = 0.75 dx).
#include <vector>

#include "sphcut/core/compiled_operator.hpp"

namespace sphcut {

struct Model;

// Hourglass stiffness alpha, relative to mu.
constexpr double variational_hourglass_stiffness = 1.0;

// How the energy cells whose neighbours all have state are summed. Such a cell reads only
// its stencil's lattice offsets and which of its pairs are severed; Replayed evaluates one
// cell of each such pattern (the uniform interior, a planar cut's sides) and adds its bits
// for every other, Evaluated evaluates each. The two give the same operator to the bit;
// Evaluated is the reference the tests hold Replayed to.
enum class InteriorCells { Replayed, Evaluated };

CompiledOperator compile_variational_operator(const Model& model,
                                              InteriorCells interior = InteriorCells::Replayed);

// Only the rows of `rows` (particles with state, increasing): after an edit of the model
// (a cut) these rows are identical to the bit with those of a full compile.
CompiledOperator compile_variational_rows(const Model& model, const std::vector<Index>& rows,
                                          InteriorCells interior = InteriorCells::Replayed);
// The same into `out`, reusing the capacity of its arrays.
void compile_variational_rows(const Model& model, const std::vector<Index>& rows,
                              CompiledOperator& out,
                              InteriorCells interior = InteriorCells::Replayed);

// Lattice steps along each axis within which a particle's energy cell reaches (one hop).
Index variational_reach(const Model& model);

// Sizes the scratch the calling thread keeps from recompile to recompile for `rows` rows
// summed cell by cell (those a cut makes) and writes it once (written_capacity.hpp), so
// that a first cut finds its pages mapped. Changes no result.
void reserve_variational_scratch(const Model& model, Index rows);

}  // namespace sphcut
