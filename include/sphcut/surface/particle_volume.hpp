#pragma once
// How much each particle's volume has changed: the weights that make the organ's density
// field a volume fraction that stays 1 inside stretched or compressed tissue.
//
// Eq. 2.8 with rest masses gives a density of about 1/J where the tissue is dilated by J,
// so at iso 0.8 a body stretched by some 17 % shows holes. With each particle's mass scaled
// by its current volume ratio J_b the field stays about 1 inside whatever the strain.
#include <vector>

#include "sphcut/core/model.hpp"
#include "sphcut/core/state.hpp"
#include "sphcut/surface/display_kernel.hpp"

namespace sphcut {

// J_b ~ rho_ref(b) / rho_cur(b) for every particle with state (0 for ghosts): the display
// kernel's density at b summed over the same particles in the reference and in the
// current configuration, namely b itself and its operator pairs whose partner has state and
// is not across a cut (severed). Using one set of neighbours for both sums makes the ratio
// insensitive to free faces and to cuts, where a particle has lost neighbours in both.
// Display supports wider than the operator's reach use the neighbours it has.
// ratio: (particles), resized.
void current_volume_ratios(const Model& model, const State& state, const DisplayKernel& kernel,
                           std::vector<Real>& ratio);

}  // namespace sphcut
