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

// Whether the rule of this ghost depends on the consulting particle. It does for the
// linear extrapolation of Eq. 2.23 (ghosts beyond fixed faces only, or beyond any fixed
// face with the copy rule); the traction-free fit and the copy rule are the same for all.
bool rule_depends_on_consultant(const GhostRuleContext& context, const Int3& ghost);

// The rule of `ghost` as `consultant` (a material particle) sees it.
void ghost_rule(const GhostRuleContext& context, const Int3& ghost, const Int3& consultant,
                std::vector<SourceTerm>& terms, Vec3& constant);

}  // namespace sphcut
