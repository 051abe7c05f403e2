#pragma once
// Turning a list of particle indices with repeats into the increasing set of them.
#include <algorithm>
#include <cstdint>
#include <vector>

#include "sphcut/core/types.hpp"

namespace sphcut {

// Sorts `found` (indices in 0 .. particle_count - 1) and removes the repeats. A short list
// (a cut's rows, some thousands among 10^5 particles) is sorted, so that its cost follows
// what a cut touches; a long one is marked in a flag per particle and read back in order,
// which is linear in the body but cheaper than sorting millions.
inline void sort_unique(std::vector<Index>& found, Index particle_count) {
  if (found.size() * 16 < static_cast<std::size_t>(particle_count)) {
    std::sort(found.begin(), found.end());
    found.erase(std::unique(found.begin(), found.end()), found.end());
    return;
  }
  std::vector<std::uint8_t> flag(static_cast<std::size_t>(particle_count), 0);
  for (const Index p : found) flag[static_cast<std::size_t>(p)] = 1;
  found.clear();
  for (Index p = 0; p < particle_count; ++p)
    if (flag[static_cast<std::size_t>(p)]) found.push_back(p);
}

}  // namespace sphcut
