#pragma once
// The per-particle deformation gradient of the nonlinear material models (issue 11,
// docs/nonlinear.md), on reference positions with the linearly corrected kernel gradient:
//   F_c = I + sum_b (d_b|c - d_c) g_cb^T,   sum_b (xi_b - xi_c) g_cb^T = I,
// so every affine displacement (a rigid rotation included) gives its F exactly. The
// stencil is the variational operator's (variational_operator.hpp): neighbours with state
// and the odd images of ghosts beyond fixed faces; stress-free ghosts and pairs severed by
// a cut are left out (traction-free is the energy's natural boundary condition). Each
// stencil entry also carries the pair's hourglass stiffness gamma_cb, so that the
// nonlinear forces use the same energy cells as the linear operator.
#include <vector>

#include "sphcut/core/types.hpp"

namespace sphcut {

struct Model;

// One pair (c, b) of an energy cell: d_b|c - d_c = sign d_particle + constant - d_c.
struct StencilEntry {
  Vec3 gradient;       // g_cb, the corrected kernel gradient weight
  Vec3 offset;         // xi_b - xi_c
  Real hourglass = 0;  // gamma_cb = alpha mu V W~_cb / |xi_b - xi_c|^2
  Index particle = 0;  // b, or the odd image of the fixed ghost b
  Real sign = 1;       // -1 for an odd image reflected an odd number of times
  Vec3 constant;       // the fixed faces' prescribed displacement for an odd image
};

// Which entries read a particle: d (dE/dd_p) = sum over its incidences of coefficient *
// (dE/d Delta_entry), coefficient -1 as the cell's own particle, sign as a neighbour.
struct StencilIncidence {
  Index entry = 0;
  Real coefficient = 0;
};

// Immutable, compiled from the model; recompiled by the model's edits (cuts).
struct DeformationStencil {
  std::vector<Index> cells;                  // (cells) particle of each cell (with state)
  std::vector<Index> cell_of;                // (particles) its cell; -1 without state
  std::vector<Index> offsets;                // (cells + 1) into entries
  std::vector<StencilEntry> entries;         // (entries)
  std::vector<Index> entry_cell;             // (entries) cell of each entry
  std::vector<Index> incidence_offsets;      // (particles + 1) into incidences
  std::vector<StencilIncidence> incidences;  // (incidences) in increasing entry order

  Index cell_count() const { return static_cast<Index>(cells.size()); }
  bool empty() const { return cells.empty(); }
  std::size_t memory_bytes() const;
};

DeformationStencil compile_deformation_stencil(const Model& model);

// The stencil after an edit of the model (a cut severing pairs, a conversion to ghosts):
// the cells of `particles` compiled afresh and every other cell's entries copied from
// `previous` (the stencil before the edit), then the incidences rebuilt. Every cell the edit
// changed must be among `particles` (model_edit.cpp passes the operator rows it
// recompiles, which include them); the result is then bit for bit
// compile_deformation_stencil(model). The kernel sums and moment inversions, the costly
// part, are done only for those cells; the splice is a copy, linear in the stencil's size.
DeformationStencil recompile_deformation_cells(const Model& model,
                                               const DeformationStencil& previous,
                                               const std::vector<Index>& particles);

// d_b|c - d_c of entry e of cell c; without the constant for a velocity (the fixed faces'
// displacement is constant in time).
inline Vec3 entry_difference(const DeformationStencil& s, Index c, Index e,
                             const std::vector<Vec3>& d, bool with_constant = true) {
  const StencilEntry& x = s.entries[e];
  const Vec3 v = x.sign * d[x.particle] - d[s.cells[c]];
  return with_constant ? Vec3(v + x.constant) : v;
}

// sum_b (d_b|c - d_c) g_cb^T of cell c: F - I for a displacement, dF/dt for a velocity
// (with_constant = false).
Mat3 displacement_gradient(const DeformationStencil& s, Index c, const std::vector<Vec3>& d,
                           bool with_constant = true);

}  // namespace sphcut
