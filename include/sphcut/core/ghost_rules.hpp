#pragma once
// Source rules of the ghost particles around a box (thesis 2.3, DESIGN.md sections 2-3).
#include <vector>

#include "sphcut/core/body.hpp"
#include "sphcut/core/boundary.hpp"
#include "sphcut/core/material.hpp"
#include "sphcut/core/source_rule.hpp"

namespace sphcut {

struct GhostRuleContext {
  const Lattice& lattice;
  const BoxBoundaries& boundaries;
  LameParameters lame;
};

// The material particle a ghost is linked to: the nearest one (its clamped coordinate).
Int3 nearest_material_coord(const Lattice& lattice, const Int3& ghost);

// Whether the rule of this ghost depends on the consulting particle: it does for the
// linear extrapolation of Eq. 2.23, which every ghost beyond a fixed face uses; the
// traction-free and copy rules of ghosts beyond stress-free faces only are the same for all.
bool rule_depends_on_consultant(const GhostRuleContext& context, const Int3& ghost);

// The rule of `ghost` as `consultant` (a material particle) sees it.
void ghost_rule(const GhostRuleContext& context, const Int3& ghost, const Int3& consultant,
                std::vector<SourceTerm>& terms, Vec3& constant);

}  // namespace sphcut
