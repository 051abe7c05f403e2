#pragma once
// Below this many particles a parallel loop costs more to start than it saves (and
// oversubscribed machines make it far worse), so loops run serially.
#include "sphcut/core/types.hpp"

namespace sphcut {
constexpr Index parallel_threshold = 4096;
}  // namespace sphcut
