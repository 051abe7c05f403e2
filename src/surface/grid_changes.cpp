#include "sphcut/surface/grid_changes.hpp"

#include <bit>

namespace sphcut {

void GridChanges::reset(const GridGeometry& geometry, bool every_point) {
  all = every_point;
  words_per_line = (geometry.points[0] + word_bits - 1) / word_bits;
  const std::size_t size =
      every_point ? 0 : std::size_t(words_per_line) * geometry.points[1] * geometry.points[2];
  bits.assign(size, 0);
}

Index GridChanges::count(const GridGeometry& geometry) const {
  if (all) return geometry.point_count();
  Index marked = 0;
  for (const Word w : bits) marked += std::popcount(w);
  return marked;
}

}  // namespace sphcut
