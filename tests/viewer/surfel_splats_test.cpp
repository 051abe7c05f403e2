// Surfel splats: one disc per surface particle, in the plane normal to its normal, none
// for interior particles and ghosts (zero normals).
#include "surfel_splats.hpp"

#include <gtest/gtest.h>

namespace sphcut::viewer {
namespace {

// Single-precision geometry of size ~1: a few float epsilons of rounding.
constexpr float tol = 1e-5f;

TEST(SurfelSplats, ADiscPerSurfaceParticleNormalToItsNormal) {
  const std::vector<Vec3> positions = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)};
  const std::vector<Vec3> normals = {Vec3(0, 0, 1), Vec3::Zero(), Vec3(1, 1, 0).normalized()};
  const float radius = 0.3f;
  const int segments = 12;
  const LitMesh m = surfel_splats(positions, normals, radius, segments);
  // Two discs (the middle particle is interior): a centre and a ring each, a fan of
  // `segments` triangles.
  ASSERT_EQ(m.positions.size(), 2u * (segments + 1));
  EXPECT_EQ(m.indices.size(), 2u * 3 * segments);
  for (int disc = 0; disc < 2; ++disc) {
    const std::size_t p = disc == 0 ? 0 : 2;
    const Vec3f centre = positions[p].cast<float>(), n = normals[p].cast<float>();
    const std::size_t base = static_cast<std::size_t>(disc) * (segments + 1);
    EXPECT_LT((m.positions[base] - centre).norm(), tol);
    for (int k = 1; k <= segments; ++k) {
      const Vec3f r = m.positions[base + static_cast<std::size_t>(k)] - centre;
      EXPECT_NEAR(r.norm(), radius, tol);
      EXPECT_NEAR(r.dot(n), 0.0f, tol);  // in the tangent plane: oriented, not camera-facing
    }
    for (int k = 0; k <= segments; ++k)
      EXPECT_LT((m.normals[base + static_cast<std::size_t>(k)] - n).norm(), tol);
  }
}

TEST(SurfelSplats, NoNormalsNoSplats) {
  EXPECT_TRUE(surfel_splats({Vec3::Zero()}, {Vec3::Zero()}, 0.5f).positions.empty());
  EXPECT_TRUE(surfel_splats({Vec3::Zero()}, {}, 0.5f).positions.empty());
}

}  // namespace
}  // namespace sphcut::viewer
