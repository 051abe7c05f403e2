#include "sphcut/surface/grid_changes.hpp"

#include "count_bits.hpp"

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
  // Changes are a few per cent of the points: most words are empty.
  for (const Word w : bits)
    if (w != 0) marked += count_bits(w);
  return marked;
}

}  // namespace sphcut
