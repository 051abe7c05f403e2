#include "sphcut/core/neighbors.hpp"

#include <algorithm>
#include <cmath>

namespace sphcut {

NeighborList find_neighbors(const std::vector<Vec3>& positions, Real radius,
                            const std::vector<bool>& wanted) {
  const Index n = static_cast<Index>(positions.size());
  NeighborList list;
  list.offsets.assign(n + 1, 0);
  if (n == 0) return list;

  Vec3 lo = positions[0], hi = positions[0];
  for (const Vec3& x : positions) {
    lo = lo.cwiseMin(x);
    hi = hi.cwiseMax(x);
  }
  Int3 cells;
  for (int a = 0; a < 3; ++a)
    cells[a] = std::max<Index>(1, static_cast<Index>(std::floor((hi[a] - lo[a]) / radius)) + 1);
  auto cell_of = [&](const Vec3& x) {
    Int3 c;
    for (int a = 0; a < 3; ++a)
      c[a] = std::clamp<Index>(static_cast<Index>(std::floor((x[a] - lo[a]) / radius)), 0,
                               cells[a] - 1);
    return c;
  };
  auto flat = [&](const Int3& c) { return c[0] + cells[0] * (c[1] + cells[1] * c[2]); };

  // Counting sort of particles into cells (CSR), stable so the order is deterministic.
  const Index cell_count = cells[0] * cells[1] * cells[2];
  std::vector<Index> cell_start(cell_count + 1, 0), cell_particles(n);
  std::vector<Index> particle_cell(n);
  for (Index i = 0; i < n; ++i) {
    particle_cell[i] = flat(cell_of(positions[i]));
    ++cell_start[particle_cell[i] + 1];
  }
  for (Index c = 0; c < cell_count; ++c) cell_start[c + 1] += cell_start[c];
  {
    std::vector<Index> fill(cell_start.begin(), cell_start.end() - 1);
    for (Index i = 0; i < n; ++i) cell_particles[fill[particle_cell[i]]++] = i;
  }

  const Real r2 = radius * radius;
  std::vector<Index> found;
  for (Index i = 0; i < n; ++i) {
    list.offsets[i + 1] = list.offsets[i];
    if (!wanted[i]) continue;
    found.clear();
    const Int3 c = cell_of(positions[i]);
    for (Index dz = -1; dz <= 1; ++dz)
      for (Index dy = -1; dy <= 1; ++dy)
        for (Index dx = -1; dx <= 1; ++dx) {
          const Int3 nc{c[0] + dx, c[1] + dy, c[2] + dz};
          if (nc[0] < 0 || nc[1] < 0 || nc[2] < 0 || nc[0] >= cells[0] || nc[1] >= cells[1] ||
              nc[2] >= cells[2])
            continue;
          const Index f = flat(nc);
          for (Index k = cell_start[f]; k < cell_start[f + 1]; ++k) {
            const Index j = cell_particles[k];
            if (j != i && (positions[j] - positions[i]).squaredNorm() < r2) found.push_back(j);
          }
        }
    std::sort(found.begin(), found.end());
    list.neighbors.insert(list.neighbors.end(), found.begin(), found.end());
    list.offsets[i + 1] = static_cast<Index>(list.neighbors.size());
  }
  return list;
}

}  // namespace sphcut
