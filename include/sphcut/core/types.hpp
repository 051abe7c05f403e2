#pragma once
// The scalar, vector and index types the whole library shares.
#include <Eigen/Core>
#include <array>
#include <cstdint>

namespace sphcut {

using Real = double;
using Vec3 = Eigen::Matrix<Real, 3, 1>;
using Mat3 = Eigen::Matrix<Real, 3, 3>;
using Index = std::int32_t;  // particle, pair and rule indices
using Int3 = std::array<Index, 3>;

// What a particle is. Ghosts are passive: their displacement is whatever the
// rule of the consulting particle says (thesis 2.3).
enum class ParticleKind : std::uint8_t { Material = 0, Ghost = 1 };

}  // namespace sphcut
