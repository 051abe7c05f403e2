#include "sphcut/surface/organ_surface.hpp"

#include <chrono>
#include <sstream>
#include <stdexcept>

#include "sphcut/core/parallel.hpp"
#include "sphcut/surface/marching_cubes.hpp"
#include "sphcut/surface/particle_volume.hpp"

namespace sphcut {
namespace {

using Clock = std::chrono::steady_clock;

Real seconds_since(Clock::time_point start) {
  return std::chrono::duration<Real>(Clock::now() - start).count();
}

const SurfaceSettings& validated(const SurfaceSettings& settings) {
  validate(settings);
  return settings;
}

}  // namespace

void validate(const SurfaceSettings& settings) {
  validate(settings.density);
  if (settings.update_every < 0) {
    std::ostringstream m;
    m << "update_every = " << settings.update_every << ": must be >= 0";
    throw std::invalid_argument(m.str());
  }
  if (settings.formats.empty())
    throw std::invalid_argument("formats = []: name at least one of \"vtp\", \"obj\", \"ply\"");
}

OrganSurface::OrganSurface(const SurfaceSettings& settings, Real dx)
    : settings_(validated(settings)),
      field_(settings.density, dx),
      offset_(settings.face_offset
                  ? planar_face_offset(settings.density.kernel, settings.density.support_ratio, dx,
                                       settings.density.iso)
                  : 0.0),
      extractor_(offset_) {}

const TriangleMesh& OrganSurface::update(const std::vector<Vec3>& positions,
                                         const std::vector<std::uint8_t>& contributes,
                                         const std::vector<Real>* weights) {
  const auto start = Clock::now();
  const ScalarGrid& grid = field_.update(positions, contributes, weights);
  last_.density = field_.last_update();
  last_.density_seconds = seconds_since(start);
  const auto mc_start = Clock::now();
  const TriangleMesh& mesh = extractor_.update(grid, field_.iso_value(), field_.changes());
  last_.marching_cubes = extractor_.last_update();
  last_.marching_cubes_seconds = seconds_since(mc_start);
  last_.seconds = seconds_since(start);
  total_seconds_ += last_.seconds;
  ++updates_;
  return mesh;
}

const TriangleMesh& OrganSurface::update(const Model& model, const State& state) {
  const Index n = model.particle_count();
  positions_.resize(static_cast<std::size_t>(n));
  contributes_.resize(static_cast<std::size_t>(n));
  // Each particle's entries depend on it alone: a parallel loop gives the serial arrays.
#pragma omp parallel for if (n >= parallel_threshold) schedule(static)
  for (Index p = 0; p < n; ++p) {
    const bool own = has_state(model.kind[p]);
    contributes_[p] = own ? 1 : 0;
    // Ghosts do not contribute: their position is never read, so it need not be shown.
    positions_[p] = own ? Vec3(model.reference_position[p] + state.displacement[p])
                        : model.reference_position[p];
  }
  if (settings_.field == SurfaceField::Density) return update(positions_, contributes_);
  current_volume_ratios(model, state, field_.kernel(), weights_);
  return update(positions_, contributes_, &weights_);
}

}  // namespace sphcut
