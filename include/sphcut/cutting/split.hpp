#pragma once
// Cutting by splitting particles (thesis 3.3.2): a cut surface separates the particles
// near it into sides A and B; every particle across the surface from a particle acts
// towards it as a stress-free ghost (a hybrid), copying the nearest particle on the
// consultant's side, and a pass over the particles next to the cut adds the diagonal
// links of edges (thesis figure 3-7). The edits go through the core's sever_pairs, which
// recompiles only the rows they touch.
#include <vector>

#include "sphcut/core/model_edit.hpp"
#include "sphcut/cutting/cut_surface.hpp"

namespace sphcut {

struct Model;

struct SplitResult {
  Index near_particles = 0;  // particles projecting onto the surface within the support
  Index side_a = 0;          // of them, on the negative side of the normal
  Index side_b = 0;          // on the positive side (or on the plane)
  Index edge_links = 0;      // pairs severed by the edge pass
  EditResult edit;           // what the model edit did
};

// Splits the model along `surface`. `positions` (one per particle) are where the
// separation is decided: the reference positions (the thesis's choice, stable while the
// tissue moves under the blade) or the current ones.
SplitResult split_along(Model& model, const CutSurface& surface,
                        const std::vector<Vec3>& positions);

}  // namespace sphcut
