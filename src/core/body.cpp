#include "sphcut/core/body.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace sphcut {

Vec3 BoxBody::extent() const { return Vec3(counts[0], counts[1], counts[2]) * spacing; }

void validate(const BoxBody& body) {
  for (int axis = 0; axis < 3; ++axis) {
    if (body.counts[axis] < 1) {
      std::ostringstream m;
      m << "counts[" << axis << "] = " << body.counts[axis]
        << ": a body needs at least one particle"
        << " along each axis";
      throw std::invalid_argument(m.str());
    }
  }
  if (!std::isfinite(body.spacing) || body.spacing <= 0) {
    std::ostringstream m;
    m << "spacing = " << body.spacing << ": must be > 0";
    throw std::invalid_argument(m.str());
  }
  if (!body.origin.allFinite()) throw std::invalid_argument("origin: must be finite");
  if (body.inside.empty()) return;
  const std::size_t points =
      static_cast<std::size_t>(body.counts[0]) * body.counts[1] * body.counts[2];
  if (body.inside.size() != points) {
    std::ostringstream m;
    m << "inside: " << body.inside.size() << " flags for " << points << " lattice points";
    throw std::invalid_argument(m.str());
  }
  if (std::none_of(body.inside.begin(), body.inside.end(), [](std::uint8_t f) { return f; }))
    throw std::invalid_argument("inside: no lattice point is material");
}

Index ghost_layers_for(Real smoothing_ratio) {
  // The small slack keeps 2.5 * 0.8 = 2 layers from becoming 3 through round-off.
  return static_cast<Index>(std::ceil(2.5 * smoothing_ratio - 1e-9));
}

Int3 Lattice::dims() const {
  return {body.counts[0] + 2 * layers, body.counts[1] + 2 * layers, body.counts[2] + 2 * layers};
}

Index Lattice::particle_count() const {
  const Int3 d = dims();
  return d[0] * d[1] * d[2];
}

Index Lattice::index_of(const Int3& c) const {
  const Int3 d = dims();
  return (c[0] + layers) + d[0] * ((c[1] + layers) + d[1] * (c[2] + layers));
}

Int3 Lattice::coord_of(Index p) const {
  const Int3 d = dims();
  return {p % d[0] - layers, (p / d[0]) % d[1] - layers, p / (d[0] * d[1]) - layers};
}

Vec3 Lattice::position_of(const Int3& c) const {
  return body.origin + body.spacing * Vec3(c[0] + 0.5, c[1] + 0.5, c[2] + 0.5);
}

bool Lattice::in_box(const Int3& c) const {
  for (int axis = 0; axis < 3; ++axis)
    if (c[axis] < 0 || c[axis] >= body.counts[axis]) return false;
  return true;
}

bool Lattice::is_material(const Int3& c) const {
  if (!in_box(c)) return false;
  if (body.inside.empty()) return true;
  const std::size_t k =
      static_cast<std::size_t>(c[0]) +
      static_cast<std::size_t>(body.counts[0]) *
          (static_cast<std::size_t>(c[1]) + static_cast<std::size_t>(body.counts[1]) * c[2]);
  return body.inside[k] != 0;
}

}  // namespace sphcut
