#include "sphcut/cutting/blade_contact.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <stdexcept>
#include <vector>

namespace sphcut {
namespace {

const Real kRadius = default_contact_radius(1.0);  // sqrt 3 / 2 at spacing 1

// n^3 particles at spacing 1 from the origin.
std::vector<Vec3> lattice(int n) {
  std::vector<Vec3> x;
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) x.emplace_back(i, j, k);
  return x;
}

std::vector<std::uint8_t> all(std::size_t n) { return std::vector<std::uint8_t>(n, 1); }

Real segment_distance(const Vec3& x, const BladePose& pose, Real length) {
  const Real s = std::clamp((x - pose.tip).dot(pose.edge), Real{0}, length);
  return (x - pose.tip - s * pose.edge).norm();
}

TEST(BladeContact, DefaultRadiusIsHalfTheCellDiagonal) {
  EXPECT_DOUBLE_EQ(default_contact_radius(2.0), std::sqrt(3.0));
}

TEST(BodyProximity, TouchesWhenTheEdgePassesNearAParticle) {
  const std::vector<Vec3> x = lattice(3);  // particles 0..2 on each axis
  const BodyProximity body(x, all(x.size()), kRadius);
  EXPECT_EQ(body.counted_count(), 27u);
  const Blade blade{1};
  // Edge along z from z = -0.5 to 0.5 through particle (1, 1, 0).
  EXPECT_TRUE(body.touches(BladePose{Vec3(1, 1, -0.5), Vec3::UnitZ()}, blade));
  // From z = -2 to -1: the nearest particle is 1 > 0.866 away.
  EXPECT_FALSE(body.touches(BladePose{Vec3(1, 1, -2), Vec3::UnitZ()}, blade));
  // Only the middle of a long blade comes near: the edge along x at y = 1, z = 2.8 passes
  // 0.8 < 0.866 above the top layer's row y = 1 (0.9 at z = 2.9); both ends are far out.
  const Blade long_blade{20};
  EXPECT_TRUE(body.touches(BladePose{Vec3(-9, 1, 2.8), Vec3::UnitX()}, long_blade));
  EXPECT_FALSE(body.touches(BladePose{Vec3(-9, 1, 2.9), Vec3::UnitX()}, long_blade));
  // Far away: the bounding-box test alone answers.
  EXPECT_FALSE(body.touches(BladePose{Vec3(100, 100, 100), Vec3::UnitX()}, long_blade));
}

TEST(BodyProximity, RadiusIsInclusiveUpToRoundOff) {
  // The tip right below particle (0, 0, 0), the edge pointing away from it. 1e-9 relative
  // is far above round-off (1e-16) and far below every length in the test.
  const std::vector<Vec3> x = lattice(2);
  const BodyProximity body(x, all(x.size()), kRadius);
  const Vec3 down = -Vec3::UnitZ();
  EXPECT_TRUE(body.touches(BladePose{kRadius * (1 - 1e-9) * down, down}, Blade{1}));
  EXPECT_FALSE(body.touches(BladePose{kRadius * (1 + 1e-9) * down, down}, Blade{1}));
  EXPECT_TRUE(body.near(kRadius * (1 - 1e-9) * down));
  EXPECT_FALSE(body.near(kRadius * (1 + 1e-9) * down));
}

TEST(BodyProximity, OnlyCountedParticlesCount) {
  const std::vector<Vec3> x = lattice(3);
  std::vector<std::uint8_t> counted = all(x.size());
  // 0.78 from particle (0, 0, 0), at least 1.58 from every other one.
  const BladePose near_corner{Vec3(-0.45, -0.45, -0.45), Vec3(-1, -1, -1).normalized()};
  EXPECT_TRUE(BodyProximity(x, counted, kRadius).touches(near_corner, Blade{1}));
  counted[0] = 0;  // particle (0, 0, 0), e.g. a ghost
  EXPECT_FALSE(BodyProximity(x, counted, kRadius).touches(near_corner, Blade{1}));
  // Uncounted particles may sit anywhere, even at NaN (ghosts are never moved).
  std::vector<Vec3> y = x;
  y[0] = Vec3::Constant(std::numeric_limits<Real>::quiet_NaN());
  EXPECT_NO_THROW(BodyProximity(y, counted, kRadius));
  const BodyProximity empty(x, std::vector<std::uint8_t>(x.size(), 0), kRadius);
  EXPECT_EQ(empty.counted_count(), 0u);
  EXPECT_FALSE(empty.touches(near_corner, Blade{100}));
}

TEST(BodyProximity, FollowsTheCurrentGeometry) {
  // The same reference lattice, displaced: the answer follows the current positions.
  const std::vector<Vec3> rest = lattice(3);
  std::vector<Vec3> moved = rest;
  for (Vec3& p : moved) p += Vec3(0, 0, 5);  // lifted by 5 (e.g. sagging the other way)
  const BladePose at_rest{Vec3(1, 1, -0.5), Vec3::UnitZ()}, above{Vec3(1, 1, 4.5), Vec3::UnitZ()};
  const BodyProximity before(rest, all(rest.size()), kRadius);
  const BodyProximity after(moved, all(moved.size()), kRadius);
  EXPECT_TRUE(before.touches(at_rest, Blade{1}));
  EXPECT_FALSE(before.touches(above, Blade{1}));
  EXPECT_FALSE(after.touches(at_rest, Blade{1}));
  EXPECT_TRUE(after.touches(above, Blade{1}));
  // Stretching along x by 10 %: a blade just past the old x face, parallel to it,
  // touches only the stretched body.
  std::vector<Vec3> stretched = rest;
  for (Vec3& p : stretched) p.x() *= 1.1;                     // the x = 2 face moves to 2.2
  const BladePose past_face{Vec3(2.9, 1, 0), Vec3::UnitZ()};  // 0.9 from x = 2, 0.7 from 2.2
  EXPECT_FALSE(before.touches(past_face, Blade{2}));
  EXPECT_TRUE(BodyProximity(stretched, all(rest.size()), kRadius).touches(past_face, Blade{2}));
}

TEST(BodyProximity, AgreesWithBruteForceOnADeformedLattice) {
  // A 10^3 lattice jittered by up to 0.3 (a deformed body), random blades of several
  // lengths and radii smaller and larger than the blade: the grid answer must equal the
  // exhaustive one. Cases within 1e-9 of the radius are skipped: there the two sums of
  // squares may round differently, which is not what is tested.
  std::mt19937 rng(12345);
  std::uniform_real_distribution<Real> jitter(-0.3, 0.3), where(-3, 12), unit(-1, 1);
  std::vector<Vec3> x = lattice(10);
  for (Vec3& p : x) p += Vec3(jitter(rng), jitter(rng), jitter(rng));
  std::vector<std::uint8_t> counted = all(x.size());
  for (std::size_t i = 0; i < counted.size(); i += 7) counted[i] = 0;
  int touching = 0, tested = 0;
  for (Real radius : {0.3, kRadius, 2.5}) {
    const BodyProximity body(x, counted, radius);
    for (int trial = 0; trial < 400; ++trial) {
      Vec3 e(unit(rng), unit(rng), unit(rng));
      if (e.norm() < 0.1) continue;
      const BladePose pose{Vec3(where(rng), where(rng), where(rng)), e.normalized()};
      const Blade blade{0.2 + 6 * (unit(rng) + 1)};
      Real nearest = std::numeric_limits<Real>::infinity();
      for (std::size_t i = 0; i < x.size(); ++i)
        if (counted[i]) nearest = std::min(nearest, segment_distance(x[i], pose, blade.length));
      if (std::abs(nearest - radius) < 1e-9) continue;
      ++tested;
      touching += nearest <= radius;
      EXPECT_EQ(body.touches(pose, blade), nearest <= radius)
          << "radius " << radius << ", trial " << trial << ", nearest " << nearest;
      EXPECT_EQ(body.near(pose.tip), [&] {
        for (std::size_t i = 0; i < x.size(); ++i)
          if (counted[i] && (x[i] - pose.tip).norm() <= radius) return true;
        return false;
      }());
    }
  }
  // Both answers must have been exercised for the comparison to mean anything.
  EXPECT_GT(touching, tested / 10);
  EXPECT_LT(touching, tested - tested / 10);
}

TEST(BodyProximity, RefusesBadInput) {
  const std::vector<Vec3> x = lattice(2);
  EXPECT_THROW(BodyProximity(x, all(x.size()), 0.0), std::invalid_argument);
  EXPECT_THROW(BodyProximity(x, all(x.size()), std::numeric_limits<Real>::infinity()),
               std::invalid_argument);
  EXPECT_THROW(BodyProximity(x, all(x.size() - 1), kRadius), std::invalid_argument);
  std::vector<Vec3> y = x;
  y[3].x() = std::numeric_limits<Real>::quiet_NaN();
  try {
    BodyProximity(y, all(y.size()), kRadius);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()), "positions[3]: counted particle at a non-finite position");
  }
  const BodyProximity body(x, all(x.size()), kRadius);
  EXPECT_THROW(body.touches(BladePose{Vec3::Zero(), Vec3::UnitX()},
                            Blade{std::numeric_limits<Real>::infinity()}),
               std::invalid_argument);
}

}  // namespace
}  // namespace sphcut
