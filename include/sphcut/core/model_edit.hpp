#pragma once
// The core's edits of a built model (DESIGN.md sections 3-4): a cut severs neighbour
// pairs, a conversion turns material particles into stress-free ghosts. Each edit rewrites
// the pair data it touches and recompiles only the operator rows that depend on it; the
// caller then calls mark_topology_change on its State. The cutting module decides what to
// edit; these functions know no scalpel.
#include <vector>

#include "sphcut/core/types.hpp"

namespace sphcut {

struct Model;

// Pair `pair` = (a, b) of model.pairs gets a cut between a and b: towards a, b acts as a
// stress-free ghost (thesis 3.3) that copies the average of `references` (particles with
// state on a's side of the cut, thesis step 4(b)). The strong-form operators use that
// copy; the variational operator drops the pair from a's energy cell, its natural
// boundary condition being traction-free. b, if it has state, becomes a hybrid.
struct PairCut {
  Index pair;
  std::vector<Index> references;
};

struct EditResult {
  Index pairs_severed = 0;        // pairs newly severed
  Index hybrids_created = 0;      // material particles that became hybrids
  Index particles_converted = 0;  // particles that became ghosts
  Index ghosts_relinked = 0;      // ghosts whose rules were relinked to other particles
  Index rows_recompiled = 0;      // operator rows recompiled
  std::vector<Index> recompiled;  // their particles, increasing
};

// Severs the pairs (already severed ones are left as they are) and recompiles.
EditResult sever_pairs(Model& model, const std::vector<PairCut>& cuts);

// The set-up the edits of a cut `cut_length` long need, done before the first one
// (CuttingSession::prepare), so that no frame waits for fresh pages (written_capacity.hpp):
// model.rules' room for the rules of the cuts to come, and the scratch every recompile keeps
// from edit to edit, written by compiling (and dropping) the rows a cut that long through the
// middle of the body recompiles. Changes no result: the model's operator and rules are the
// same as before.
void prepare_edits(Model& model, Real cut_length);

// Turns the given particles with state into stress-free ghosts (thesis 3.2): each is
// linked to its direct neighbours (the six along the axes) with state; ghosts whose rules
// referred to a converted particle relink to the nearest particles with state; towards
// each consulting particle a ghost with several links answers with its best link by
// thesis Eq. 3.3, averaging ties. Particles without state are ignored.
EditResult convert_to_ghosts(Model& model, const std::vector<Index>& particles);

// The links of a ghost at `ghost` as particle `consultant` sees it (thesis Eq. 3.3): the
// link maximising the cosine between ghost->consultant and ghost->link, with every link
// within `tie` of the maximum averaged. Returns indices into `links`.
std::vector<std::size_t> best_links(const Vec3& ghost, const Vec3& consultant,
                                    const std::vector<Vec3>& links, Real tie = 1e-6);

}  // namespace sphcut
