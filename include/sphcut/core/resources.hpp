#pragma once
// Memory a model will need, estimated from its spec before anything is allocated, so
// that a scene too large for the machine is refused up front instead of swapping or
// being killed half-way through set-up.
#include <cstddef>
#include <optional>

#include "sphcut/core/model.hpp"

namespace sphcut {

struct MemoryEstimate {
  std::size_t model_bytes = 0;  // pair table, rules, compiled operator, per-particle arrays
  std::size_t state_bytes = 0;  // State arrays
  std::size_t peak_bytes = 0;   // during set-up, with the transient buffers
};

MemoryEstimate estimate_memory(const ModelSpec& spec);

// Memory the system can still give (MemAvailable of /proc/meminfo), if known.
std::optional<std::size_t> available_memory_bytes();

// Throws std::runtime_error with the estimate when the peak exceeds `available`
// (the machine's available memory when not given).
void check_memory(const ModelSpec& spec,
                  std::optional<std::size_t> available = available_memory_bytes());

}  // namespace sphcut
