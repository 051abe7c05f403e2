#pragma once
// Which points of a ScalarGrid an update may have changed: what the density field tells
// marching cubes so that it redoes only the changed part of the surface (thesis 4.2 and
// 5.2: the incremental updates, carried through to the mesh).
#include <cstdint>
#include <vector>

#include "sphcut/core/types.hpp"
#include "sphcut/surface/scalar_grid.hpp"

namespace sphcut {

struct GridChanges {
  using Word = std::uint64_t;
  static constexpr Index word_bits = 64;

  // Every point may have changed (a full pass, a new geometry); bits is then not used.
  bool all = true;
  Index words_per_line = 0;  // ceil(points[0] / 64)
  // (lines * words_per_line) bit i % 64 of word i / 64 of line j + points[1] * k: point
  // (i, j, k) may have changed. A superset of the changed points is always allowed.
  std::vector<Word> bits;

  // Sized for `geometry` with no point marked (all = false), or every point (all = true).
  void reset(const GridGeometry& geometry, bool every_point);
  // Marks points first..last (inclusive, 0 <= first <= last < points[0]) of a line. Lines
  // are independent: threads may mark different lines at once.
  void mark(Index line, Index first, Index last) {
    Word* row = bits.data() + std::size_t(line) * std::size_t(words_per_line);
    const Index w0 = first / word_bits, w1 = last / word_bits;
    if (w0 == w1) {
      row[w0] |= bit_range(first % word_bits, last % word_bits);
      return;
    }
    row[w0] |= bit_range(first % word_bits, word_bits - 1);
    for (Index w = w0 + 1; w < w1; ++w) row[w] = ~Word{0};
    row[w1] |= bit_range(0, last % word_bits);
  }
  // The number of marked points (of point_count when all).
  Index count(const GridGeometry& geometry) const;

  // Bits from..to (inclusive, 0 <= from <= to < 64) set.
  static Word bit_range(Index from, Index to) {
    const Word up_to = to == word_bits - 1 ? ~Word{0} : (Word{1} << (to + 1)) - 1;
    return up_to & ~((Word{1} << from) - 1);
  }
};

}  // namespace sphcut
