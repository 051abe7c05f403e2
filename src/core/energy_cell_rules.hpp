#pragma once
// The per-pair rules that make an energy cell of the variational operator
// (variational_operator.cpp) and of the nonlinear models' deformation gradient
// (deformation_gradient.cpp): one definition, so the two cannot drift apart.
#include <optional>

#include "sphcut/core/types.hpp"

namespace sphcut {

struct Model;

// The odd image of a ghost beyond fixed faces: reflected across each of them in turn,
// w_g = 2 d(p) - w_image with p the foot point on the face, so that the face holds the
// prescribed displacement and every affine field meeting it is reproduced. Unlike Eq.
// 2.23 the rule does not involve the consulting particle, which keeps the clamp a
// condition on the ghosts alone. Empty when the ghost lies beyond a stress-free face
// too (then it is left out, like the stress-free ghosts), or when the image has no state
// (a body too thin for it, or an image cut out of the body).
struct OddImage {
  Index particle;
  Real sign;
  Vec3 constant;
};
std::optional<OddImage> odd_image(const Model& model, Index ghost);

// Whether a cut lies between c and m (their pair is severed). An odd image is never
// farther from c than its ghost, so it is among c's pairs when it is not c itself.
bool severed_from(const Model& model, Index c, Index m);

// The corrected gradient weights: g = A^T k with sum r g^T = I on the spanned directions.
// A stencil that spans fewer than 3 dimensions (a sliver or a lone particle left by cuts)
// measures gradients only along what it spans: the pseudo-inverse keeps the energy
// positive semi-definite there and zero in the directions it cannot see.
Mat3 gradient_correction(const Mat3& moment);

}  // namespace sphcut
