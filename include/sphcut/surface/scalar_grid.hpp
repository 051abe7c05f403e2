#pragma once
// A scalar field sampled on a regular grid of points: the density field of the organ
// surface (thesis 2.1.3) and the input of marching cubes.
#include <vector>

#include "sphcut/core/types.hpp"

namespace sphcut {

// Grid points p(i, j, k) = origin + spacing * (i, j, k), 0 <= i < points[0], ...
struct GridGeometry {
  Vec3 origin = Vec3::Zero();
  Real spacing = 1;
  Int3 points{0, 0, 0};  // points per axis (cells per axis + 1)

  Index point_count() const { return points[0] * points[1] * points[2]; }
  // Linear index with i fastest: i + points[0] * (j + points[1] * k).
  Index index(Index i, Index j, Index k) const { return i + points[0] * (j + points[1] * k); }
  Vec3 point(Index i, Index j, Index k) const {
    return origin + spacing * Vec3(Real(i), Real(j), Real(k));
  }
};

struct ScalarGrid {
  GridGeometry geometry;
  std::vector<Real> values;  // (geometry.point_count()) indexed by geometry.index
};

}  // namespace sphcut
