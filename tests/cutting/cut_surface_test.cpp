#include "sphcut/cutting/cut_surface.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>
#include <stdexcept>
#include <utility>
#include <vector>

namespace sphcut {
namespace {

// Coordinates in these tests are of order 1 to 10; one geometric operation leaves a few
// ulps of that (~1e-15), a chain of them (path sampling, slerp, overlap recursion) a few
// hundred at most. 1e-12 separates that round-off from any real geometric error, all of
// which are of order 1e-3 (the sample step) or more.
constexpr Real kRoundOff = 1e-12;

// Edge along z (length 2), sweep along x (length 3), from (1, 2, 3): normal z x x = y.
CutSurface box_surface() { return CutSurface{Vec3(1, 2, 3), Vec3::UnitZ(), Vec3::UnitX(), 2, 3}; }

// Distance from x to the closed rectangle s.
Real distance_to(const CutSurface& s, const Vec3& x) {
  const Vec3 r = x - s.origin;
  const Real u = r.dot(s.edge), v = r.dot(s.sweep);
  const Real du = std::max({-u, u - s.edge_length, Real{0}});
  const Real dv = std::max({-v, v - s.sweep_length, Real{0}});
  return std::sqrt(du * du + dv * dv + signed_distance(s, x) * signed_distance(s, x));
}

Real distance_to(const std::vector<CutSurface>& surfaces, const Vec3& x) {
  Real d = std::numeric_limits<Real>::infinity();
  for (const CutSurface& s : surfaces) d = std::min(d, distance_to(s, x));
  return d;
}

bool covered(const std::vector<CutSurface>& surfaces, const Vec3& x, Real tolerance) {
  return distance_to(surfaces, x) <= tolerance;
}

void expect_orthonormal(const CutSurface& s) {
  EXPECT_NEAR(s.edge.norm(), 1.0, kRoundOff);
  EXPECT_NEAR(s.sweep.norm(), 1.0, kRoundOff);
  EXPECT_NEAR(s.edge.dot(s.sweep), 0.0, kRoundOff);
  EXPECT_GT(s.sweep_length, 0.0);
}

ScalpelPath straight_path(const Vec3& from, const Vec3& to, Real duration, const Vec3& edge) {
  return ScalpelPath{{{0.0, from, edge}, {duration, to, edge}}};
}

const BladeInside always_inside = [](const BladePose&) { return true; };

// ---- CutSurface geometry ----

TEST(CutSurface, NormalIsUnitAndRightHanded) {
  const CutSurface s = box_surface();
  EXPECT_EQ(normal(s), Vec3::UnitY());
  const CutSurface flipped{Vec3::Zero(), Vec3::UnitX(), Vec3::UnitZ(), 2, 3};
  EXPECT_EQ(normal(flipped), -Vec3::UnitY());
}

TEST(CutSurface, SignedDistanceIsPositiveOnTheNormalSide) {
  const CutSurface s = box_surface();
  EXPECT_EQ(signed_distance(s, Vec3(1, 2, 3)), 0.0);
  EXPECT_EQ(signed_distance(s, Vec3(2, 4.5, 4)), 2.5);
  EXPECT_EQ(signed_distance(s, Vec3(-7, 1, 100)), -1.0);  // the plane is unbounded
}

TEST(CutSurface, ProjectsInsideChecksBothExtentsOnly) {
  const CutSurface s = box_surface();
  // (x - x1).a = z - 3 in [0, 2], (x - x1).b = x - 1 in [0, 3]; y is ignored.
  EXPECT_TRUE(projects_inside(s, Vec3(2, 2, 4), 0));
  EXPECT_TRUE(projects_inside(s, Vec3(2, 50, 4), 0)) << "distance from the plane is ignored";
  EXPECT_TRUE(projects_inside(s, Vec3(1, 2, 3), 0)) << "closed: corners belong";
  EXPECT_TRUE(projects_inside(s, Vec3(4, 2, 5), 0));
  EXPECT_FALSE(projects_inside(s, Vec3(0.9, 2, 4), 0));
  EXPECT_FALSE(projects_inside(s, Vec3(4.1, 2, 4), 0));
  EXPECT_FALSE(projects_inside(s, Vec3(2, 2, 2.9), 0));
  EXPECT_FALSE(projects_inside(s, Vec3(2, 2, 5.1), 0));
  EXPECT_TRUE(projects_inside(s, Vec3(0.9, 2, 5.1), 0.1 + kRoundOff));
  EXPECT_FALSE(projects_inside(s, Vec3(2, 2, 4.9), -0.2)) << "negative tolerance shrinks";
}

TEST(CutSurface, SegmentCrossesOnlyThroughTheRectangleWhileChangingSide) {
  const CutSurface s = box_surface();  // plane y = 2, rectangle x in [1, 4], z in [3, 5]
  EXPECT_TRUE(segment_crosses(s, Vec3(2, 1, 4), Vec3(2, 3, 4)));
  EXPECT_TRUE(segment_crosses(s, Vec3(2, 3, 4), Vec3(2, 1, 4))) << "either direction";
  EXPECT_TRUE(segment_crosses(s, Vec3(0, 1, 3), Vec3(4, 3, 5))) << "oblique through inside";
  EXPECT_FALSE(segment_crosses(s, Vec3(2, 1, 4), Vec3(2, 1.9, 4))) << "same side";
  EXPECT_FALSE(segment_crosses(s, Vec3(0, 1, 4), Vec3(0, 3, 4))) << "plane met outside";
  EXPECT_FALSE(segment_crosses(s, Vec3(2, 1, 6), Vec3(2, 3, 6))) << "beyond the edge extent";
  EXPECT_TRUE(segment_crosses(s, Vec3(4, 1, 5), Vec3(4, 3, 5))) << "closed: through a corner";
  // Edge cases of the side test.
  EXPECT_FALSE(segment_crosses(s, Vec3(2, 2, 4), Vec3(2, 3, 4))) << "endpoint on the plane";
  EXPECT_FALSE(segment_crosses(s, Vec3(2, 1, 4), Vec3(2, 2, 4))) << "endpoint on the plane";
  EXPECT_FALSE(segment_crosses(s, Vec3(1.5, 1, 3.5), Vec3(3.5, 1, 4.5))) << "parallel, off";
  EXPECT_FALSE(segment_crosses(s, Vec3(1.5, 2, 3.5), Vec3(3.5, 2, 4.5))) << "in the plane";
  EXPECT_FALSE(segment_crosses(s, Vec3(2, 1, 4), Vec3(2, 1, 4))) << "degenerate segment";
}

TEST(CutSurface, CornersRunCounterClockwiseAroundTheNormal) {
  const CutSurface s = box_surface();
  const auto c = corners(s);
  EXPECT_EQ(c[0], Vec3(1, 2, 3));
  EXPECT_EQ(c[1], Vec3(1, 2, 5));
  EXPECT_EQ(c[2], Vec3(4, 2, 5));
  EXPECT_EQ(c[3], Vec3(4, 2, 3));
  for (int i = 0; i < 4; ++i) {
    const Vec3 turn = (c[(i + 1) % 4] - c[i]).cross(c[(i + 2) % 4] - c[(i + 1) % 4]);
    EXPECT_GT(turn.dot(normal(s)), 0.0) << "corner " << i;
  }
}

// ---- Eq. 3.4 and the sweep rectangle ----

TEST(CutSurface, SweepRectangleRemovesTheEdgeComponentOfTheMotion) {
  // Blade of length 2 along z, tip moving from the origin to x2 = (1, 0, 0.5): Eq. 3.4
  // gives x2a = x2 - (a.(x2 - x1)) a = (1, 0, 0).
  const Blade blade{2};
  const BladePose from{Vec3::Zero(), Vec3::UnitZ()}, to{Vec3(1, 0, 0.5), Vec3::UnitZ()};
  const auto s = sweep_rectangle(from, to, blade, 1e-9);
  ASSERT_TRUE(s);
  EXPECT_LT((s->origin - from.tip).norm(), kRoundOff) << "x1 is the start tip";
  EXPECT_EQ(s->edge, Vec3::UnitZ());
  EXPECT_LT((s->sweep - Vec3::UnitX()).norm(), kRoundOff);
  EXPECT_NEAR(s->sweep_length, 1.0, kRoundOff);
  EXPECT_EQ(s->edge_length, 2.0);
  const Vec3 x2a = to.tip - s->edge.dot(to.tip - from.tip) * s->edge;
  EXPECT_LT((s->origin + s->sweep_length * s->sweep - x2a).norm(), kRoundOff);
  // Motion along the edge only sweeps nothing.
  EXPECT_FALSE(sweep_rectangle(from, BladePose{Vec3(0, 0, 3), Vec3::UnitZ()}, blade, 1e-9));
}

TEST(CutSurface, EdgeDisplacementIsTheLargestOverTheEdge) {
  const Blade blade{4};
  const BladePose a{Vec3::Zero(), Vec3::UnitZ()};
  EXPECT_EQ(edge_displacement(a, BladePose{Vec3(0, 3, 0), Vec3::UnitZ()}, blade), 3.0);
  // Rotation about the tip by 90 degrees: the far end moves by 4 sqrt 2, the tip not at all.
  EXPECT_NEAR(edge_displacement(a, BladePose{Vec3::Zero(), Vec3::UnitX()}, blade),
              4 * std::sqrt(2.0), kRoundOff);
  EXPECT_EQ(edge_displacement(a, a, blade), 0.0);
}

// ---- The generator ----

// Straight cut of length L at speed v, sampled every dt, blade always inside: one issue
// per ceil(dx sqrt 3 / (v dt)) samples, plus the rest at the end.
struct StraightCase {
  Real dx, v, dt, length;
  Vec3 start, direction, edge;
};

void check_straight_cut(const StraightCase& c) {
  const Blade blade{2.0};
  const Vec3 dir = c.direction.normalized(), edge = c.edge.normalized();
  const ScalpelPath path = straight_path(c.start, c.start + c.length * dir, c.length / c.v, edge);
  const std::vector<CutSurface> surfaces =
      surfaces_along(path, blade, c.dx, 0.0, c.length / c.v, c.dt, always_inside);

  const Real per_issue = std::ceil(c.dx * std::sqrt(3.0) / (c.v * c.dt)) * c.v * c.dt;
  ASSERT_EQ(surfaces.size(), static_cast<std::size_t>(std::ceil(c.length / per_issue)));
  for (std::size_t i = 0; i < surfaces.size(); ++i) {
    SCOPED_TRACE("surface " + std::to_string(i));
    const CutSurface& s = surfaces[i];
    expect_orthonormal(s);
    EXPECT_LT((s.edge - edge).norm(), kRoundOff);
    EXPECT_LT((s.sweep - dir).norm(), kRoundOff) << "motion orthogonal to the edge";
    EXPECT_EQ(s.edge_length, blade.length);
    if (i == 0) {
      EXPECT_LT((s.origin - c.start).norm(), kRoundOff) << "starts at the entry pose";
      EXPECT_NEAR(s.sweep_length, per_issue, kRoundOff);
    } else {
      // Overlap: the previous rectangle ends half of its sweep after this one starts.
      const CutSurface& p = surfaces[i - 1];
      const Real overlap = (p.origin + p.sweep_length * p.sweep - s.origin).dot(p.sweep);
      EXPECT_NEAR(overlap, p.sweep_length / 2, kRoundOff);
      EXPECT_LT((s.origin - p.origin).cross(dir).norm(), kRoundOff) << "in line";
    }
  }
  const CutSurface& last = surfaces.back();
  EXPECT_LT((last.origin + last.sweep_length * last.sweep - (c.start + c.length * dir)).norm(),
            kRoundOff)
      << "the final surface reaches the end of the path";

  // The union covers the swept rectangle: 201 x 21 samples of it.
  for (int i = 0; i <= 200; ++i)
    for (int j = 0; j <= 20; ++j) {
      const Vec3 x = c.start + (c.length * i / 200) * dir + (blade.length * j / 20) * edge;
      EXPECT_TRUE(covered(surfaces, x, kRoundOff)) << "i = " << i << ", j = " << j;
    }
}

TEST(CutSurfaceGenerator, StraightCutIssuesOneSurfacePerThresholdWithHalfOverlap) {
  // dx sqrt 3 = 1.732 at steps of 0.1: an issue every 1.8; 10 / 1.8 -> 5 issues + the rest.
  check_straight_cut({1.0, 1.0, 0.1, 10.0, Vec3::Zero(), Vec3::UnitX(), Vec3::UnitZ()});
}

TEST(CutSurfaceGenerator, ObliqueStraightCutInGeneralPosition) {
  // dx sqrt 3 = 0.866 at steps of 0.035: an issue every 0.875; 7.3 / 0.875 -> 9 surfaces.
  check_straight_cut({0.5, 0.5, 0.07, 7.3, Vec3(0.1, 0.2, 0.3), Vec3(1, 2, 2), Vec3(2, -1, 0)});
}

TEST(CutSurfaceGenerator, SweepLengthsFollowTheOverlapRecursion) {
  // b1 = m, b(n+1) = m + b(n)/2 with m = 1.8 on the first straight case.
  const ScalpelPath path = straight_path(Vec3::Zero(), Vec3(10, 0, 0), 10, Vec3::UnitZ());
  const auto surfaces = surfaces_along(path, Blade{2}, 1.0, 0, 10, 0.1, always_inside);
  ASSERT_EQ(surfaces.size(), 6u);
  Real b = 1.8;
  for (std::size_t i = 0; i + 1 < surfaces.size(); ++i) {
    EXPECT_NEAR(surfaces[i].sweep_length, b, kRoundOff) << "surface " << i;
    b = 1.8 + b / 2;
  }
  // The final surface covers from half the previous sweep back to x = 10.
  EXPECT_NEAR(surfaces.back().sweep_length, 10 - (9.0 - surfaces[4].sweep_length / 2), kRoundOff);
}

TEST(CutSurfaceGenerator, DiagonalMotionKeepsTheEdgeAndDropsItsComponent) {
  // Moving along (1, 0, 1) with the edge along z: every surface sweeps along x (Eq. 3.4),
  // its sweep being the x part of the motion, and follows the blade up in z.
  const ScalpelPath path = straight_path(Vec3::Zero(), Vec3(6, 0, 6), 6, Vec3::UnitZ());
  const auto surfaces = surfaces_along(path, Blade{2}, 1.0, 0, 6, 0.01, always_inside);
  ASSERT_FALSE(surfaces.empty());
  for (std::size_t i = 0; i < surfaces.size(); ++i) {
    expect_orthonormal(surfaces[i]);
    EXPECT_EQ(surfaces[i].edge, Vec3::UnitZ());
    EXPECT_LT((surfaces[i].sweep - Vec3::UnitX()).norm(), kRoundOff);
    if (i > 0) {
      EXPECT_GT(surfaces[i].origin.z(), surfaces[i - 1].origin.z());
    }
  }
  // Each issue: edge displacement sqrt 2 * x-motion > sqrt 3, i.e. x-motion 1.23 (at 0.01).
  EXPECT_NEAR(surfaces.front().sweep_length, 1.23, kRoundOff);
}

TEST(CutSurfaceGenerator, AReversalReachesItsTurningPointWhateverTheSampleStep) {
  // In along x to 5.3 and back to 0 at speed 1 (dx sqrt 3 = 1.73 between issues). The
  // turning point at t = 5.3 falls between samples for these steps; reported as a corner
  // (surfaces_along, like the run loop, reports every keyframe), the cut still reaches
  // x = 5.3 and covers [0, 5.3] whatever the step. Without the corner, a reversal between
  // two issues lost up to one issue distance of depth.
  const ScalpelPath path{{{0.0, Vec3::Zero(), Vec3::UnitZ()},
                          {5.3, Vec3(5.3, 0, 0), Vec3::UnitZ()},
                          {10.6, Vec3::Zero(), Vec3::UnitZ()}}};
  for (const Real dt : {0.1, 0.3, 0.7, 1.9}) {
    SCOPED_TRACE("dt = " + std::to_string(dt));
    const auto surfaces = surfaces_along(path, Blade{2}, 1.0, 0, 10.6, dt, always_inside);
    Real deepest = 0;
    for (const CutSurface& c : surfaces)
      deepest = std::max({deepest, c.origin.x(), (c.origin + c.sweep_length * c.sweep).x()});
    EXPECT_NEAR(deepest, 5.3, kRoundOff);
    for (int i = 0; i <= 53; ++i)
      for (int j = 0; j <= 20; ++j)
        EXPECT_TRUE(covered(surfaces, Vec3(0.1 * i, 0, 0.1 * j), kRoundOff))
            << "x = " << 0.1 * i << ", z = " << 0.1 * j;
  }
}

TEST(CutSurfaceGenerator, NothingIsIssuedOutsideTheBody) {
  const ScalpelPath path = straight_path(Vec3::Zero(), Vec3(10, 0, 0), 10, Vec3::UnitZ());
  EXPECT_TRUE(surfaces_along(path, Blade{2}, 1.0, 0, 10, 0.1, [](const BladePose&) {
                return false;
              }).empty());
  CutSurfaceGenerator g(1.0, Blade{2});
  for (Real x = 0; x < 10; x += 0.5) {
    EXPECT_FALSE(g.update(BladePose{Vec3(x, 0, 0), Vec3::UnitZ()}, false));
    EXPECT_FALSE(g.cutting());
  }
  EXPECT_FALSE(g.finish());
}

TEST(CutSurfaceGenerator, CutThroughASlabStartsAtEntryAndEndsPastTheExit) {
  // Body: the slab 2.05 <= x <= 5.95, judged by the tip; the bounds lie between samples
  // (every 0.1) so that round-off cannot move an entry or exit. Entry at the first sample
  // inside (x = 2.1), issues at 3.9 and 5.7, the final surface to the first sample
  // outside (x = 6.0), beyond the exit face.
  const ScalpelPath path = straight_path(Vec3::Zero(), Vec3(10, 0, 0), 10, Vec3::UnitZ());
  const auto inside = [](const BladePose& p) { return p.tip.x() >= 2.05 && p.tip.x() <= 5.95; };
  const auto surfaces = surfaces_along(path, Blade{2}, 1.0, 0, 10, 0.1, inside);
  ASSERT_EQ(surfaces.size(), 3u);
  EXPECT_NEAR(surfaces.front().origin.x(), 2.1, kRoundOff);
  EXPECT_NEAR(surfaces[1].origin.x(), 3.9 - 0.9, kRoundOff) << "half of 1.8 back";
  const CutSurface& last = surfaces.back();
  EXPECT_NEAR((last.origin + last.sweep_length * last.sweep).x(), 6.0, kRoundOff);
  for (int i = 0; i <= 100; ++i) {
    const Vec3 x(2.1 + (6.0 - 2.1) * i / 100, 0, 1);
    EXPECT_TRUE(covered(surfaces, x, kRoundOff)) << "x = " << x.x();
  }
}

TEST(CutSurfaceGenerator, LeavingRightAfterAnIssueAddsNothing) {
  CutSurfaceGenerator g(1.0, Blade{2});
  const BladePose a{Vec3::Zero(), Vec3::UnitZ()}, b{Vec3(2, 0, 0), Vec3::UnitZ()};
  EXPECT_FALSE(g.update(a, true)) << "entry issues nothing";
  EXPECT_TRUE(g.cutting());
  EXPECT_TRUE(g.update(b, true)) << "moved 2 > sqrt 3";
  EXPECT_FALSE(g.update(b, false)) << "no movement since that issue";
  EXPECT_FALSE(g.cutting());
}

TEST(CutSurfaceGenerator, FinishCoversTheMovementSinceTheLastIssue) {
  CutSurfaceGenerator g(1.0, Blade{2});
  EXPECT_FALSE(g.update(BladePose{Vec3::Zero(), Vec3::UnitZ()}, true));
  EXPECT_FALSE(g.update(BladePose{Vec3(0.5, 0, 0), Vec3::UnitZ()}, true)) << "below sqrt 3";
  const auto s = g.finish();
  ASSERT_TRUE(s);
  EXPECT_NEAR(s->sweep_length, 0.5, kRoundOff);
  EXPECT_FALSE(g.cutting());
  EXPECT_FALSE(g.finish()) << "nothing left";
  // Reusable: a new entry starts a new cut from its own pose.
  EXPECT_FALSE(g.update(BladePose{Vec3(5, 0, 0), Vec3::UnitZ()}, true));
  const auto t = g.update(BladePose{Vec3(7, 0, 0), Vec3::UnitZ()}, true);
  ASSERT_TRUE(t);
  EXPECT_LT((t->origin - Vec3(5, 0, 0)).norm(), kRoundOff);
}

// A generator restored from another's progress (a checkpoint) issues the same surfaces,
// bit for bit, as the one it was taken from.
TEST(CutSurfaceGenerator, RestoredProgressIssuesTheSameSurfaces) {
  CutSurfaceGenerator original(1.0, Blade{2});
  auto pose = [](int k) {  // a turning, curving path through the body
    const Real t = 0.3 * k;
    return BladePose{Vec3(t, 0.1 * t * t, 0), Vec3(std::sin(0.1 * t), 0, std::cos(0.1 * t))};
  };
  for (int k = 0; k < 7; ++k) original.update(pose(k), true);
  CutSurfaceGenerator restored(1.0, Blade{2});
  restored.restore(original.progress());
  EXPECT_TRUE(restored.cutting());
  int issued = 0;
  for (int k = 7; k < 30; ++k) {
    const auto a = original.update(pose(k), k < 25), b = restored.update(pose(k), k < 25);
    ASSERT_EQ(a.has_value(), b.has_value()) << k;
    if (!a) continue;
    ++issued;
    for (const auto& [x, y] :
         {std::pair{a->origin, b->origin}, {a->edge, b->edge}, {a->sweep, b->sweep}})
      EXPECT_EQ(x, y) << k;
    EXPECT_EQ(a->sweep_length, b->sweep_length) << k;
  }
  EXPECT_GT(issued, 2);
}

TEST(CutSurfaceGenerator, RotationAboutTheTipSweepsTheFan) {
  // Tip fixed, edge of length 4 turning 90 degrees from z to x, dx = 1: the far end moves
  // sqrt 3 in 2 asin(sqrt 3 / 8) = 0.4365 rad, so 3 issues in 90 degrees and the rest.
  const Blade blade{4};
  const ScalpelPath path{{{0, Vec3::Zero(), Vec3::UnitZ()}, {1, Vec3::Zero(), Vec3::UnitX()}}};
  const auto surfaces = surfaces_along(path, blade, 1.0, 0, 1, 1e-3, always_inside);
  ASSERT_EQ(surfaces.size(), 4u);
  for (const CutSurface& s : surfaces) {
    expect_orthonormal(s);
    EXPECT_LT(normal(s).cross(Vec3::UnitY()).norm(), kRoundOff) << "in the fan's plane";
  }
  // The last surface ends at the final pose: the final edge's mid-point is the middle of
  // its far side (pure rotation: the mid-point's chord is orthogonal to the bisector).
  const CutSurface& last = surfaces.back();
  const Vec3 m_final = edge_midpoint(BladePose{Vec3::Zero(), Vec3::UnitX()}, blade);
  EXPECT_LT(
      (last.origin + (blade.length / 2) * last.edge + last.sweep_length * last.sweep - m_final)
          .norm(),
      kRoundOff);
  // A rectangle of width w stands for a fan: it errs by up to w/2, missing the fan's far
  // end and reaching beyond the fan next to the pivot. Measure both errors and hold them
  // to half the widest sweep, which is itself below dx sqrt 3 (a sub-spacing error).
  Real widest = 0;
  for (const CutSurface& s : surfaces) widest = std::max(widest, s.sweep_length);
  EXPECT_LT(widest, std::sqrt(3.0));
  // Under-cut: distance of points of the fan {r (cos phi z + sin phi x)} from the surfaces;
  // none for the inner half of the blade.
  Real miss_inner = 0, miss_outer = 0;
  for (int i = 0; i <= 180; ++i)
    for (int j = 0; j <= 80; ++j) {
      const Real phi = std::numbers::pi / 2 * i / 180, r = blade.length * j / 80;
      const Vec3 x = r * (std::cos(phi) * Vec3::UnitZ() + std::sin(phi) * Vec3::UnitX());
      Real& miss = r <= blade.length / 2 ? miss_inner : miss_outer;
      miss = std::max(miss, distance_to(surfaces, x));
    }
  EXPECT_LT(miss_inner, kRoundOff);
  EXPECT_LE(miss_outer, widest / 2);
  // Over-cut: distance of points of the surfaces from the fan.
  const auto distance_to_fan = [&](const Vec3& x) {
    const Real phi = std::atan2(x.x(), x.z()), r = std::hypot(x.x(), x.z());
    if (phi >= 0 && phi <= std::numbers::pi / 2) return std::max(r - blade.length, Real{0});
    const Vec3 e = phi < 0 ? Vec3::UnitZ() : Vec3::UnitX();  // nearest bounding ray
    const Real s = std::clamp(x.dot(e), Real{0}, blade.length);
    return (x - s * e).norm();
  };
  Real over = 0;
  for (const CutSurface& s : surfaces)
    for (int i = 0; i <= 40; ++i)
      for (int j = 0; j <= 40; ++j) {
        const Vec3 x =
            s.origin + (s.edge_length * i / 40) * s.edge + (s.sweep_length * j / 40) * s.sweep;
        over = std::max(over, distance_to_fan(x));
      }
  EXPECT_LE(over, widest / 2);
}

TEST(CutSurfaceGenerator, SmallRotationIssuesNothingUntilTheFarEndMovesEnough) {
  // Far end of a length-4 blade turning 20 degrees moves 2 * 4 sin(10 deg) = 1.39 < sqrt 3.
  CutSurfaceGenerator g(1.0, Blade{4});
  const Real deg = std::numbers::pi / 180;
  for (int i = 0; i <= 20; ++i) {
    const Vec3 e(std::sin(i * deg), 0, std::cos(i * deg));
    EXPECT_FALSE(g.update(BladePose{Vec3::Zero(), e}, true)) << i << " degrees";
  }
  // At 26 degrees it moves 1.80 > sqrt 3.
  EXPECT_TRUE(
      g.update(BladePose{Vec3::Zero(), Vec3(std::sin(26 * deg), 0, std::cos(26 * deg))}, true));
}

TEST(CutSurfaceGenerator, RefusesBadParameters) {
  EXPECT_THROW(CutSurfaceGenerator(0.0, Blade{1}), std::invalid_argument);
  EXPECT_THROW(CutSurfaceGenerator(1.0, Blade{-1}), std::invalid_argument);
  const ScalpelPath path = straight_path(Vec3::Zero(), Vec3::UnitX(), 1, Vec3::UnitZ());
  EXPECT_THROW(surfaces_along(path, Blade{1}, 1, 0, 1, 0, always_inside), std::invalid_argument);
  EXPECT_THROW(surfaces_along(path, Blade{1}, 1, 1, 0, 0.1, always_inside), std::invalid_argument);
  EXPECT_THROW(surfaces_along(path, Blade{1}, 1, 0, 1, 1e-12, always_inside), std::invalid_argument)
      << "1e12 samples";
  EXPECT_THROW(surfaces_along(ScalpelPath{}, Blade{1}, 1, 0, 1, 0.1, always_inside),
               std::invalid_argument);
  try {
    CutSurfaceGenerator(std::numeric_limits<Real>::quiet_NaN(), Blade{1});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()), "dx = nan: must be > 0");
  }
}

}  // namespace
}  // namespace sphcut
