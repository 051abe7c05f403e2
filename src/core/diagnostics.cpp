#include "sphcut/core/diagnostics.hpp"

#include <cmath>

#include "sphcut/core/model.hpp"
#include "sphcut/core/nonlinear_force.hpp"
#include "sphcut/core/state.hpp"

namespace sphcut {

Real kinetic_energy(const Model& model, const State& state) {
  Real sum = 0;
  for (Index p : model.op.rows) sum += state.velocity[p].squaredNorm();
  return 0.5 * model.particle_mass * sum;
}

Mat3 displacement_gradient(const Model& model, const std::vector<Vec3>& w, Index a) {
  Mat3 g = Mat3::Zero();
  for (Index e = model.pairs.offsets[a]; e < model.pairs.offsets[a + 1]; ++e)
    g += (source_value(model, e, w) - w[a]) * model.pairs.gradient_weight[e].transpose();
  return g;
}

Real elastic_energy(const Model& model, const State& state) {
  if (model.spec.material.model != MaterialModel::Linear)
    return nonlinear_elastic_energy(model, state.displacement);
  const LameParameters& l = model.lame;
  Real sum = 0;
  for (Index p : model.op.rows) {
    const Mat3 g = displacement_gradient(model, state.displacement, p);
    const Mat3 strain = 0.5 * (g + g.transpose());
    sum += l.mu * strain.squaredNorm() + 0.5 * l.lambda * strain.trace() * strain.trace();
  }
  return model.particle_volume * sum;
}

Real max_displacement(const Model& model, const State& state) {
  Real m = 0;
  for (Index p : model.op.rows) m = std::max(m, state.displacement[p].norm());
  return m;
}

std::optional<Index> first_non_finite(const Model& model, const State& state) {
  for (Index p : model.op.rows)
    if (!state.displacement[p].allFinite() || !state.velocity[p].allFinite() ||
        !state.acceleration[p].allFinite())
      return p;
  return std::nullopt;
}

std::optional<Index> first_runaway(const Model& model, const State& state, Real bound) {
  const Real bound2 = bound * bound;
  for (Index p : model.op.rows)
    if (!(state.displacement[p].squaredNorm() <= bound2)) return p;
  return std::nullopt;
}

}  // namespace sphcut
