#include "sphcut/shape/winding_number.hpp"

#include <gtest/gtest.h>

#include "test_meshes.hpp"

namespace sphcut {
namespace {

TEST(WindingNumber, OneInsideZeroOutsideMinusOneWhenWoundInward) {
  TriangleMesh sphere = test_meshes::uv_sphere(1.0, Vec3::Zero(), 24, 12);
  // Round-off of the solid angle sum: a few ulps per triangle, 1e-12 is ample.
  EXPECT_NEAR(winding_number(sphere, Vec3(0.1, 0.2, -0.3)), 1.0, 1e-12);
  EXPECT_NEAR(winding_number(sphere, Vec3(0.9, 0, 0)), 1.0, 1e-12);
  EXPECT_NEAR(winding_number(sphere, Vec3(1.5, 0.2, 0)), 0.0, 1e-12);
  EXPECT_NEAR(winding_number(sphere, Vec3(0, 0, 7)), 0.0, 1e-12);
  for (auto& t : sphere.triangles) std::swap(t[1], t[2]);
  EXPECT_NEAR(winding_number(sphere, Vec3(0.1, 0.2, -0.3)), -1.0, 1e-12);
}

TEST(WindingNumber, SmallHoleOnlyBlursNearTheHole) {
  TriangleMesh sphere = test_meshes::uv_sphere(1.0, Vec3::Zero(), 24, 12);
  sphere.triangles.erase(sphere.triangles.begin() + 100, sphere.triangles.begin() + 102);
  // Two missing triangles subtend a small solid angle from the centre: w stays near 1.
  EXPECT_GT(winding_number(sphere, Vec3::Zero()), 0.98);
  EXPECT_LT(winding_number(sphere, Vec3(0, 0, 3)), 0.02);
}

TEST(WindingNumber, BatchEqualsSingleEvaluations) {
  const TriangleMesh sphere = test_meshes::uv_sphere(1.0, Vec3::Zero(), 12, 6);
  const std::vector<Vec3> points = {Vec3(0, 0, 0), Vec3(2, 0, 0), Vec3(0.5, 0.5, 0.5)};
  const std::vector<Real> w = winding_numbers(sphere, points);
  for (std::size_t i = 0; i < points.size(); ++i)
    EXPECT_EQ(w[i], winding_number(sphere, points[i]));  // same sum order: bit-identical
}

}  // namespace
}  // namespace sphcut
