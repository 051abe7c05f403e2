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
// rule of the consulting particle says (thesis 2.3). A hybrid is a material particle
// next to a cut: it moves with its own state, and towards the particles across the cut
// it acts as a stress-free ghost (thesis 3.3).
enum class ParticleKind : std::uint8_t { Material = 0, Ghost = 1, Hybrid = 2 };

// Whether the particle has displacement and velocity of its own (a row of the operator).
constexpr bool has_state(ParticleKind kind) { return kind != ParticleKind::Ghost; }

}  // namespace sphcut
