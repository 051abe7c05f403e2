#pragma once
// The immutable description of a simulation (DESIGN.md section 4): lattice, kinds,
// reference positions, neighbour pairs with their operator blocks and source rules,
// and the compiled operator. Built once from a ModelSpec; changed only by explicit edits.
#include <vector>

#include "sphcut/core/body.hpp"
#include "sphcut/core/boundary.hpp"
#include "sphcut/core/compiled_operator.hpp"
#include "sphcut/core/deformation_gradient.hpp"
#include "sphcut/core/material.hpp"
#include "sphcut/core/source_rule.hpp"
#include "sphcut/core/types.hpp"

namespace sphcut {

enum class OperatorKind : std::uint8_t {
  // Per-particle Taylor correction of the kernel Hessian: reproduces every linear and
  // quadratic field exactly (DESIGN.md section 2). With traction-free ghosts it is not
  // symmetric and grows modes on slender bodies and at high nu (docs/physics.md).
  Corrected,
  // The plain SPH second derivative of thesis Eq. 2.6 with the normalised kernel.
  Thesis,
  // Forces from the discrete elastic energy sum_a V_a psi(grad w_a) (corrected gradients,
  // plus a pairwise hourglass term): symmetric, so stable for every nu, and traction-free
  // as its natural boundary condition (stress-free ghosts are not used); exact for every
  // affine field meeting the face conditions. The default. See variational_operator.hpp.
  Variational,
};

struct ModelSpec {
  Material material;
  BoxBody body;
  Real smoothing_ratio = 0.75;  // h / dx
  OperatorKind operator_kind = OperatorKind::Variational;
  BoxBoundaries boundaries;
  Vec3 gravity = Vec3::Zero();  // body acceleration
};

// Throws std::invalid_argument naming the field when the spec is not usable.
void validate(const ModelSpec& spec);

// Neighbour pairs of the material particles (rows), in CSR form, with what set-up
// computed once for each pair (DESIGN.md section 2).
struct PairTable {
  std::vector<Index> offsets;   // (particles + 1); ghost rows are empty
  std::vector<Index> neighbor;  // (pairs) particle b of pair (a, b)
  // (pairs) B_ab = V_b[(lambda+mu) H + mu tr(H) I], what the strong-form operators compile;
  // empty for the variational operator, which never reads it (1.9 kB per particle).
  std::vector<Mat3> block;
  std::vector<Vec3> gradient_weight;  // (pairs) g_ab with grad w_a ~ sum_b g_ab (w_b - w_a)^T
  std::vector<Index> rule;            // (pairs) source rule of b as seen by a; -1: b itself
  // (pairs) 1 when a cut lies between a and b: b then acts towards a as a stress-free
  // ghost. The strong-form operators read `rule` (a copy of particles on a's side); the
  // variational operator leaves the pair out of a's stencil (traction-free is its
  // natural boundary condition).
  std::vector<std::uint8_t> severed;
};

struct Model {
  ModelSpec spec;
  LameParameters lame{};
  Lattice lattice;
  Real smoothing_length = 0;
  Real particle_volume = 0;  // V = dx^3
  Real particle_mass = 0;    // rho V

  std::vector<Vec3> reference_position;  // (particles) xi
  std::vector<ParticleKind> kind;        // (particles)
  std::vector<Index> nearest_material;   // (particles) itself for material; the link for ghosts
  std::vector<Index> display_rule;       // (particles) rule used to show a ghost; -1 for material

  PairTable pairs;
  RuleTable rules;
  CompiledOperator op;
  // The energy cells of the nonlinear material models (docs/nonlinear.md); empty for the
  // linear model, whose forces are `op`.
  DeformationStencil deformation;

  Index particle_count() const { return static_cast<Index>(kind.size()); }
  Index count(ParticleKind k) const;
  std::size_t memory_bytes() const;
};

// Builds lattice, neighbours, operator blocks, ghost rules and the compiled operator.
Model build_model(const ModelSpec& spec);

// Effective value of particle b as particle a's pair `pair` sees it.
Vec3 source_value(const Model& model, Index pair, const std::vector<Vec3>& w);

// Value shown for particle p in output: its own for material, its display rule for ghosts.
Vec3 displayed_value(const Model& model, Index particle, const std::vector<Vec3>& w);

}  // namespace sphcut
