#include "sphcut/shape/winding_number.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>

#include "sphcut/io/mesh_import.hpp"
#include "sphcut/shape/mesh_body.hpp"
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

// The culled lattice evaluation against the brute-force one at the same points: every point
// on the same side of 1/2 and equally (un)defined, for a closed sphere, a sphere with a hole,
// a hollow shell (two sheets: the cavity is a second far component, w = 0 there) and the
// shipped liver mesh; and sample_mesh_body's particles are inside_flags' exactly.
TEST(WindingNumber, CulledLatticeEvaluationClassifiesEveryPointAsBruteForce) {
  TriangleMesh holed = test_meshes::uv_sphere(1.0, Vec3::Zero(), 24, 12);
  holed.triangles.erase(holed.triangles.begin() + 100, holed.triangles.begin() + 104);
  TriangleMesh shell = test_meshes::uv_sphere(1.0, Vec3::Zero(), 24, 12);
  TriangleMesh cavity = test_meshes::uv_sphere(0.5, Vec3::Zero(), 24, 12);
  const Index offset = static_cast<Index>(shell.vertices.size());
  shell.vertices.insert(shell.vertices.end(), cavity.vertices.begin(), cavity.vertices.end());
  for (auto t : cavity.triangles)
    shell.triangles.push_back({t[0] + offset, t[2] + offset, t[1] + offset});
  const TriangleMesh liver =
      read_mesh_file(std::filesystem::path(SPHCUT_SOURCE_DIR) / "scenes/meshes/liver.obj");
  struct Case {
    const char* name;
    const TriangleMesh* mesh;
    Real spacing;
  };
  const TriangleMesh sphere = test_meshes::uv_sphere(1.0, Vec3(0.1, -0.2, 0.3), 24, 12);
  for (const Case& c : {Case{"sphere", &sphere, 0.1}, Case{"holed sphere", &holed, 0.1},
                        Case{"shell", &shell, 0.1}, Case{"liver", &liver, 0.012}}) {
    const BoxBody body = sample_mesh_body(*c.mesh, c.spacing, c.name);
    std::vector<Vec3> points;
    for (Index k = 0; k < body.counts[2]; ++k)
      for (Index j = 0; j < body.counts[1]; ++j)
        for (Index i = 0; i < body.counts[0]; ++i)
          points.push_back(body.origin + c.spacing * Vec3(i + 0.5, j + 0.5, k + 0.5));
    // Wall times are printed for docs/shapes.md, not asserted (tests assert no timings).
    const auto t0 = std::chrono::steady_clock::now();
    const std::vector<Real> brute = winding_numbers(*c.mesh, points);
    const auto t1 = std::chrono::steady_clock::now();
    const std::vector<Real> fast =
        lattice_winding_numbers(*c.mesh, body.origin, c.spacing, body.counts);
    const auto t2 = std::chrono::steady_clock::now();
    std::printf("%s: %zu points, %zu triangles: brute force %.3f s, culled %.3f s\n", c.name,
                points.size(), c.mesh->triangles.size(),
                std::chrono::duration<double>(t1 - t0).count(),
                std::chrono::duration<double>(t2 - t1).count());
    ASSERT_EQ(fast.size(), brute.size());
    Index differ = 0, inside = 0;
    for (std::size_t p = 0; p < brute.size(); ++p) {
      const auto defined = [](Real w) { return std::abs(w) <= 0.2 || std::abs(w - 1) <= 0.2; };
      if ((fast[p] >= 0.5) != (brute[p] >= 0.5) || defined(fast[p]) != defined(brute[p])) ++differ;
      inside += brute[p] >= 0.5;
    }
    EXPECT_EQ(differ, 0) << c.name;
    EXPECT_GT(inside, 0) << c.name;
    EXPECT_EQ(body.inside, inside_flags(*c.mesh, points, c.name)) << c.name;
  }
}

}  // namespace
}  // namespace sphcut
