#pragma once
// Per-pair second- and first-derivative weights of one particle's stencil, computed once
// on reference positions (thesis Eqs. 2.5-2.6, corrected as DESIGN.md section 2 asks).
#include <vector>

#include "sphcut/core/kernel.hpp"
#include "sphcut/core/material.hpp"
#include "sphcut/core/types.hpp"

namespace sphcut {

enum class OperatorKind : std::uint8_t;

// For neighbour b of a: hessian * V_b-weighted so that sum_b hessian_ab (f_b - f_a)
// estimates the Hessian of f at a, and the same for the gradient.
struct PairWeights {
  Mat3 hessian;
  Vec3 gradient;
};

// Weights of particle a at `center` for the neighbours at `neighbors` (all of volume
// `volume`; the kernel is normalised over the stencil, Eq. 2.4). For OperatorKind::Corrected
// the 9 unknowns (gradient and Hessian) come from a Taylor moment system solved once, so
// every polynomial of degree <= 2 is differentiated exactly; the gradient is always the
// corrected one. Throws std::runtime_error if the stencil cannot determine them.
void pair_weights(OperatorKind kind, const M5Kernel& kernel, Real spacing, const Vec3& center,
                  const std::vector<Vec3>& neighbors, Real volume,
                  std::vector<PairWeights>& weights);

// B = (lambda + mu) H + mu tr(H) I: the Navier-Cauchy block of one pair (DESIGN.md 2).
Mat3 navier_block(const Mat3& hessian_weight, const LameParameters& lame);

}  // namespace sphcut
