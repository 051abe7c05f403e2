// Surfel normals from the particles alone: the faces, edges and corners of a box get their
// geometric outward normals, the interior none, and a cut's two faces opposite normals.
#include "sphcut/surface/surfel_normals.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>

#include "sphcut/core/kernel.hpp"
#include "sphcut/core/model.hpp"

namespace sphcut {
namespace {

// The normals are sums over a symmetric lattice neighbourhood: exact up to the rounding
// of some 30 terms of size ~1 (1e-12 leaves ample room).
constexpr Real exact = 1e-12;

Model cube() {
  ModelSpec spec;
  spec.body.counts = {7, 7, 7};
  spec.body.spacing = 0.5;
  return build_model(spec);
}

Index at(const Model& m, int x, int y, int z) { return m.lattice.index_of(Int3{x, y, z}); }

void expect_normal(const std::vector<Vec3>& normals, Index p, const Vec3& expected) {
  EXPECT_LT((normals[p] - expected.normalized()).norm(), exact)
      << "particle " << p << ": " << normals[p].transpose();
}

TEST(SurfelNormals, BoxFacesEdgesAndCornersPointOutwardsAndTheInteriorHasNone) {
  const Model m = cube();
  const std::vector<Vec3> n = surfel_normals(m, m.reference_position);
  ASSERT_EQ(n.size(), static_cast<std::size_t>(m.particle_count()));
  expect_normal(n, at(m, 3, 3, 0), Vec3(0, 0, -1));
  expect_normal(n, at(m, 3, 3, 6), Vec3(0, 0, 1));
  expect_normal(n, at(m, 6, 3, 3), Vec3(1, 0, 0));
  expect_normal(n, at(m, 3, 0, 3), Vec3(0, -1, 0));
  expect_normal(n, at(m, 6, 6, 3), Vec3(1, 1, 0));     // an edge: the bisector
  expect_normal(n, at(m, 0, 0, 0), Vec3(-1, -1, -1));  // a corner: the diagonal
  // Two layers in, no neighbour is missing: the sum cancels.
  for (int z = 2; z <= 4; ++z) EXPECT_EQ(n[at(m, 3, 3, z)], Vec3::Zero()) << z;
  for (Index p = 0; p < m.particle_count(); ++p)
    if (!has_state(m.kind[p])) {
      EXPECT_EQ(n[p], Vec3::Zero()) << p;
    }
}

TEST(SurfelNormals, TheSurfaceFractionSeparatesFacesFromTheInterior) {
  // The fraction |sum W r| / sum W |r| on a face of the undeformed lattice, which
  // surfel_surface_fraction must lie well below.
  const Model m = cube();
  const M5Kernel kernel(m.smoothing_length);
  const Index a = at(m, 3, 3, 0);
  Vec3 sum = Vec3::Zero();
  Real scale = 0;
  for (Index e = m.pairs.offsets[a]; e < m.pairs.offsets[a + 1]; ++e) {
    const Index b = m.pairs.neighbor[e];
    if (!has_state(m.kind[b])) continue;
    const Vec3 r = m.reference_position[a] - m.reference_position[b];
    sum += kernel.value(r.norm()) * r;
    scale += kernel.value(r.norm()) * r.norm();
  }
  std::printf("face particle: |sum W r| / sum W |r| = %.3f\n", sum.norm() / scale);
  EXPECT_GT(sum.norm() / scale, 2 * surfel_surface_fraction);
}

TEST(SurfelNormals, ACutGivesItsTwoFacesOppositeNormals) {
  // The pairs across the plane x = 2 (between columns 3 and 4, at x = 1.75 and 2.25: the
  // particles sit at the cell centres) severed, as a split cut through the cube leaves them.
  Model m = cube();
  for (Index a = 0; a < m.particle_count(); ++a)
    for (Index e = m.pairs.offsets[a]; e < m.pairs.offsets[a + 1]; ++e) {
      const Index b = m.pairs.neighbor[e];
      if ((m.reference_position[a].x() < 2) != (m.reference_position[b].x() < 2))
        m.pairs.severed[e] = 1;
    }
  const std::vector<Vec3> n = surfel_normals(m, m.reference_position);
  expect_normal(n, at(m, 3, 3, 3), Vec3(1, 0, 0));
  expect_normal(n, at(m, 4, 3, 3), Vec3(-1, 0, 0));
  EXPECT_EQ(n[at(m, 1, 3, 3)], Vec3::Zero());
}

TEST(SurfelNormals, FollowTheCurrentPositions) {
  // A rigid rotation about z by 90 degrees turns the +x face's normal into +y.
  const Model m = cube();
  const Mat3 rotation = Eigen::AngleAxisd(std::acos(-1.0) / 2, Vec3::UnitZ()).toRotationMatrix();
  std::vector<Vec3> x = m.reference_position;
  for (Vec3& p : x) p = rotation * p;
  const std::vector<Vec3> n = surfel_normals(m, x);
  expect_normal(n, at(m, 6, 3, 3), Vec3(0, 1, 0));
}

}  // namespace
}  // namespace sphcut
