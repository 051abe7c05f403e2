#pragma once
// The marching cubes case table (internal): for each of the 256 inside/outside patterns
// of a cell's corners, the triangles as triples of cell edges. Generated at first use
// from the face rule, not written out by hand.
//
// Corner c of a cell sits at offset (c & 1, (c >> 1) & 1, (c >> 2) & 1); bit c of a case
// index is 1 when corner c is inside. Edge e runs along axis e / 4 from its start corner:
//   x edges 0..3: start offset (0, e & 1, e >> 1)
//   y edges 4..7: start offset ((e - 4) & 1, 0, (e - 4) >> 1)
//   z edges 8..11: start offset ((e - 8) & 1, (e - 8) >> 1, 0)
#include <array>
#include <cstdint>

namespace sphcut::detail {

constexpr int cube_edge_count = 12;
// At most 12 crossing edges per cell, and a loop of n edges gives n - 2 triangles.
constexpr int max_case_triangles = 10;

struct CubeEdge {
  std::uint8_t axis;   // 0, 1, 2 for x, y, z
  std::uint8_t start;  // corner at the lower end
  std::uint8_t end;    // start + 2^axis
};

constexpr CubeEdge cube_edge(int e) {
  const int axis = e / 4, rest = e % 4;
  const int low = rest & 1, high = rest >> 1;
  // The two coordinates other than `axis`, in increasing axis order.
  const int start = axis == 0 ? 2 * low + 4 * high : axis == 1 ? low + 4 * high : low + 2 * high;
  return {static_cast<std::uint8_t>(axis), static_cast<std::uint8_t>(start),
          static_cast<std::uint8_t>(start + (1 << axis))};
}

struct MarchingCubesCase {
  std::uint8_t triangle_count = 0;
  // (triangle_count x 3) cell edges; each triangle counter-clockwise seen from outside
  std::array<std::array<std::uint8_t, 3>, max_case_triangles> triangles{};
};

// (256) indexed by the case index. Built once, thread-safe.
const std::array<MarchingCubesCase, 256>& marching_cubes_cases();

}  // namespace sphcut::detail
