#pragma once
// The number of set bits of a 64-bit word. std::popcount without -mpopcnt (the build
// targets the x86-64 baseline) is a library call per word; this is a handful of
// instructions.
#include <cstdint>

#include "sphcut/core/types.hpp"

namespace sphcut {

inline Index count_bits(std::uint64_t w) {
  w = w - ((w >> 1) & 0x5555555555555555);
  w = (w & 0x3333333333333333) + ((w >> 2) & 0x3333333333333333);
  w = (w + (w >> 4)) & 0x0f0f0f0f0f0f0f0f;
  return static_cast<Index>((w * 0x0101010101010101) >> 56);
}

// count_bits, or with kHardware the popcnt instruction: for code inlined into a function
// compiled for it (__attribute__((target("popcnt")))), which runs only where the CPU has
// it. Elsewhere __builtin_popcountll is the library call.
template <bool kHardware>
inline __attribute__((always_inline)) Index count_bits_as(std::uint64_t w) {
  if constexpr (kHardware)
    return static_cast<Index>(__builtin_popcountll(w));
  else
    return count_bits(w);
}

}  // namespace sphcut
