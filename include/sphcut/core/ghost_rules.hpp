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

// The material particle a ghost is linked to: the nearest one (a box: its clamped
// coordinate; a shaped body: the first of nearest_material_coords, the ghost itself when
// that is empty).
Int3 nearest_material_coord(const Lattice& lattice, const Int3& ghost);

// Thesis linkGhost: the material particles nearest to `ghost`, every one equally near (in
// lattice order), searched within lattice.layers steps; empty when none lies that close (a
// ghost of a shaped body that no kernel reaches). A material point is its own.
std::vector<Int3> nearest_material_coords(const Lattice& lattice, const Int3& ghost);

// Outward unit normal at a ghost estimated from the lattice: minus the normalised sum of the
// unit directions to the material points within two steps (along each axis). Beyond a box
// face, away from edges, it is the face normal exactly (the sum is symmetric tangentially).
Vec3 lattice_normal(const Lattice& lattice, const Int3& ghost);
// The outward unit normal of the triangle nearest to x (ties: the lowest index), for the
// ghosts of a body sampled from a mesh (BoxBody::surface, not empty).
Vec3 mesh_normal(const std::vector<std::array<Vec3, 3>>& triangles, const Vec3& x);

// The traction-free rule along a given outward normal n (used for every ghost of a shaped
// body, with n = lattice_normal): w_g = mean over the nearest s of w_s + G_s (xi_g - xi_s),
// G_s the least-squares gradient over the material 3x3x3 block around s subject to
// sigma(G_s) n = 0. Exact for every affine field with sigma n = 0. Appends to `terms`.
void traction_free_rule_along(const GhostRuleContext& context, const Int3& ghost,
                              const Vec3& normal, const std::vector<Int3>& nearest,
                              std::vector<SourceTerm>& terms);

// Whether the rule of this ghost depends on the consulting particle: it does for the
// linear extrapolation of Eq. 2.23, which every ghost beyond a fixed face uses; the
// traction-free and copy rules of ghosts beyond stress-free faces only are the same for all.
bool rule_depends_on_consultant(const GhostRuleContext& context, const Int3& ghost);

// The rule of `ghost` as `consultant` (a material particle) sees it.
void ghost_rule(const GhostRuleContext& context, const Int3& ghost, const Int3& consultant,
                std::vector<SourceTerm>& terms, Vec3& constant);

}  // namespace sphcut
