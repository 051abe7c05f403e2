#include "sphcut/surface/particle_volume.hpp"

#include "sphcut/core/parallel.hpp"

namespace sphcut {

void current_volume_ratios(const Model& model, const State& state, const DisplayKernel& kernel,
                           std::vector<Real>& ratio) {
  const Index n = model.particle_count();
  ratio.assign(static_cast<std::size_t>(n), 0.0);
  const PairTable& pairs = model.pairs;
  const Real self = kernel.value(0);
#pragma omp parallel for schedule(static) if (n > parallel_threshold)
  for (Index a = 0; a < n; ++a) {
    if (!has_state(model.kind[a])) continue;
    const Vec3 xa = model.reference_position[a] + state.displacement[a];
    Real reference = self, current = self;
    for (Index k = pairs.offsets[a]; k < pairs.offsets[a + 1]; ++k) {
      const Index b = pairs.neighbor[k];
      if (pairs.severed[k] || !has_state(model.kind[b])) continue;
      reference += kernel.value_squared(
          (model.reference_position[a] - model.reference_position[b]).squaredNorm());
      current += kernel.value_squared(
          (xa - model.reference_position[b] - state.displacement[b]).squaredNorm());
    }
    ratio[a] = reference / current;  // current >= self > 0
  }
}

}  // namespace sphcut
