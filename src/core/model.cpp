#include "sphcut/core/model.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "sphcut/core/compile.hpp"
#include "sphcut/core/ghost_rules.hpp"
#include "sphcut/core/kernel.hpp"
#include "sphcut/core/neighbors.hpp"
#include "sphcut/core/pair_operator.hpp"
#include "sphcut/core/resources.hpp"

namespace sphcut {
namespace {

[[noreturn]] void reject(const std::string& field, const std::string& what) {
  throw std::invalid_argument(field + ": " + what);
}

void validate_affine(const std::string& field, const AffineField& f) {
  if (!f.gradient.allFinite()) reject(field + ".gradient", "must be finite");
  if (!f.offset.allFinite()) reject(field + ".offset", "must be finite");
}

}  // namespace

void validate(const ModelSpec& spec) {
  try {
    validate(spec.material);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("material.") + e.what());
  }
  try {
    validate(spec.body);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("body.") + e.what());
  }
  if (!std::isfinite(spec.smoothing_ratio) || spec.smoothing_ratio < 0.6 ||
      spec.smoothing_ratio > 3.0) {
    std::ostringstream m;
    m << "smoothing_ratio = " << spec.smoothing_ratio
      << ": must lie in [0.6, 3] (h / dx; the M5 support 2.5 h must reach the edge-diagonal "
         "neighbours, sqrt(2) dx away, or the operator's Taylor correction is singular: "
         "ratios up to 0.566 fail; above 3 the stencil grows past 1000 neighbours)";
    throw std::invalid_argument(m.str());
  }
  if (spec.operator_kind != OperatorKind::Variational &&
      spec.boundaries.stress_free_rule == StressFreeRule::TractionFree &&
      spec.smoothing_ratio > 1.0 + 1e-12) {
    // The traction-free ghosts extrapolate a gradient over ceil(2.5 h / dx) layers; beyond
    // two layers that amplifies short waves (measured: eigenvalues with positive real
    // part at h = 1.5 dx), so larger kernels must use the copy rule for now.
    std::ostringstream m;
    m << "smoothing_ratio = " << spec.smoothing_ratio
      << ": the traction_free stress-free rule is verified stable only up to 1.0; use "
         "stress_free_rule \"copy\" or operator \"variational\" for larger kernels";
    throw std::invalid_argument(m.str());
  }
  if (spec.operator_kind == OperatorKind::Variational) {
    for (int axis = 0; axis < 3; ++axis) {
      if (spec.body.counts[axis] >= 2) continue;
      // Without stress-free ghosts a particle needs a neighbour along every axis to have
      // a 3D gradient.
      std::ostringstream m;
      m << "body.counts[" << axis << "] = " << spec.body.counts[axis]
        << ": the variational operator needs at least 2 particles along each axis (a "
           "gradient across the body); use operator \"corrected\" for a sheet one "
           "particle thick";
      throw std::invalid_argument(m.str());
    }
  }
  if (spec.material.model != MaterialModel::Linear &&
      spec.operator_kind != OperatorKind::Variational)
    reject(std::string("material.model = \"") + material_model_name(spec.material.model) + "\"",
           "the nonlinear models (\"corotational\", \"neo_hookean\") are built on the energy "
           "cells of operator \"variational\"; use it, or material.model \"linear\"");
  if (!spec.gravity.allFinite()) reject("gravity", "must be finite");
  if (!spec.body.inside.empty())
    for (int f = 0; f < face_count; ++f)
      if (spec.boundaries.faces[f].type == FaceType::Fixed)
        reject(std::string("boundaries.") + face_name(f),
               "a shaped (mesh) body has no box faces to fix; clamp a region instead");
  for (int f = 0; f < face_count; ++f)
    validate_affine(std::string("boundaries.") + face_name(f) + ".displacement",
                    spec.boundaries.faces[f].displacement);
}

Index Model::count(ParticleKind k) const {
  return static_cast<Index>(std::count(kind.begin(), kind.end(), k));
}

std::size_t Model::memory_bytes() const {
  return reference_position.capacity() * sizeof(Vec3) + kind.capacity() * sizeof(ParticleKind) +
         nearest_material.capacity() * sizeof(Index) + display_rule.capacity() * sizeof(Index) +
         pairs.offsets.capacity() * sizeof(Index) + pairs.neighbor.capacity() * sizeof(Index) +
         pairs.block.capacity() * sizeof(Mat3) + pairs.gradient_weight.capacity() * sizeof(Vec3) +
         pairs.rule.capacity() * sizeof(Index) + pairs.severed.capacity() + rules.memory_bytes() +
         op.memory_bytes() + deformation.memory_bytes();
}

Model build_model(const ModelSpec& spec) {
  validate(spec);
  check_memory(spec);
  Model model;
  model.spec = spec;
  model.lame = lame_parameters(spec.material);
  model.lattice = Lattice{spec.body, ghost_layers_for(spec.smoothing_ratio)};
  const Lattice& lat = model.lattice;
  const Real dx = spec.body.spacing;
  model.smoothing_length = spec.smoothing_ratio * dx;
  model.particle_volume = dx * dx * dx;
  model.particle_mass = spec.material.density * model.particle_volume;

  // Particles: the whole lattice, ghosts included, in lattice order (x fastest).
  const Index n = lat.particle_count();
  model.reference_position.resize(n);
  model.kind.resize(n);
  model.nearest_material.resize(n);
  model.display_rule.assign(n, -1);
  std::vector<bool> is_material(n);
  for (Index p = 0; p < n; ++p) {
    const Int3 c = lat.coord_of(p);
    model.reference_position[p] = lat.position_of(c);
    is_material[p] = lat.is_material(c);
    model.kind[p] = is_material[p] ? ParticleKind::Material : ParticleKind::Ghost;
    model.nearest_material[p] = is_material[p] ? p : lat.index_of(nearest_material_coord(lat, c));
  }

  // Neighbours within the kernel support, on reference positions, once.
  const M5Kernel kernel(model.smoothing_length);
  const NeighborList neighbors =
      find_neighbors(model.reference_position, kernel.support_radius(), is_material);

  // Ghost rules: shared when they do not depend on the consultant (DESIGN.md section 3).
  const GhostRuleContext context{lat, spec.boundaries, model.lame};
  std::vector<Index> shared_rule(n, -1);
  std::vector<SourceTerm> terms;
  Vec3 constant;
  for (Index p = 0; p < n; ++p) {
    if (is_material[p]) continue;
    const Int3 g = lat.coord_of(p);
    // A ghost of a shaped body beyond the ghost layers: no kernel reaches it, it has no rule.
    if (lat.shaped() && model.nearest_material[p] == p) continue;
    ghost_rule(context, g, lat.coord_of(model.nearest_material[p]), terms, constant);
    model.display_rule[p] = model.rules.add(terms, constant);
    if (!rule_depends_on_consultant(context, g)) shared_rule[p] = model.display_rule[p];
  }

  // Pair data: derivative weights, Navier block and source rule of every pair.
  PairTable& pairs = model.pairs;
  pairs.offsets = neighbors.offsets;
  pairs.neighbor = neighbors.neighbors;
  const std::size_t pair_count = pairs.neighbor.size();
  const bool strong_form = spec.operator_kind != OperatorKind::Variational;
  if (strong_form) pairs.block.resize(pair_count);
  pairs.gradient_weight.resize(pair_count);
  pairs.rule.assign(pair_count, -1);
  pairs.severed.assign(pair_count, 0);
  std::vector<Vec3> stencil;
  std::vector<PairWeights> weights;
  for (Index a = 0; a < n; ++a) {
    if (!is_material[a]) continue;
    stencil.clear();
    for (Index e = pairs.offsets[a]; e < pairs.offsets[a + 1]; ++e)
      stencil.push_back(model.reference_position[pairs.neighbor[e]]);
    pair_weights(spec.operator_kind, kernel, dx, model.reference_position[a], stencil,
                 model.particle_volume, weights);
    for (Index e = pairs.offsets[a]; e < pairs.offsets[a + 1]; ++e) {
      const Index b = pairs.neighbor[e];
      const PairWeights& wgt = weights[e - pairs.offsets[a]];
      if (strong_form) pairs.block[e] = navier_block(wgt.hessian, model.lame);
      pairs.gradient_weight[e] = wgt.gradient;
      if (is_material[b]) continue;
      if (shared_rule[b] >= 0) {
        pairs.rule[e] = shared_rule[b];
      } else {
        ghost_rule(context, lat.coord_of(b), lat.coord_of(a), terms, constant);
        pairs.rule[e] = model.rules.add(terms, constant);
      }
    }
  }

  model.op = compile_operator(model);
  if (spec.material.model != MaterialModel::Linear)
    model.deformation = compile_deformation_stencil(model);
  // Growth headroom of the vectors is memory the model never uses again.
  for (auto* v : {&model.op.columns, &model.op.rows, &model.op.offsets}) v->shrink_to_fit();
  // (The blocks keep the room store_only_differing_blocks reserves for cuts.)
  model.op.constant.shrink_to_fit();
  return model;
}

Vec3 source_value(const Model& model, Index pair, const std::vector<Vec3>& w) {
  const Index rule = model.pairs.rule[pair];
  return rule < 0 ? w[model.pairs.neighbor[pair]] : model.rules.evaluate(rule, w);
}

Vec3 displayed_value(const Model& model, Index particle, const std::vector<Vec3>& w) {
  const Index rule = model.display_rule[particle];
  return rule < 0 ? w[particle] : model.rules.evaluate(rule, w);
}

}  // namespace sphcut
