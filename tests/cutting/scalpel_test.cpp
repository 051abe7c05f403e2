#include "sphcut/cutting/scalpel.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <functional>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

namespace sphcut {
namespace {

constexpr Real kDegree = std::numbers::pi / 180;

Real angle_between(const Vec3& a, const Vec3& b) { return std::atan2(a.cross(b).norm(), a.dot(b)); }

// The message of the std::invalid_argument that `f` throws ("" if it throws nothing).
std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

ScalpelPath three_keyframes() {
  // Non-unit, axis-aligned edges: their normalisation is exact, so the poses at the
  // keyframe times can be compared bit for bit.
  return ScalpelPath{{{0.0, Vec3(0, 0, 0), Vec3(0, 0, 2)},
                      {1.0, Vec3(1, 2, 3), Vec3(3, 0, 0)},
                      {2.5, Vec3(-1, 0.5, 4), Vec3(0, -0.5, 0)}}};
}

TEST(Scalpel, PoseAtReproducesKeyframesExactly) {
  const ScalpelPath path = three_keyframes();
  for (const ScalpelKeyframe& k : path.keyframes) {
    const BladePose pose = pose_at(path, k.time);
    EXPECT_EQ(pose.tip, k.tip);
    EXPECT_EQ(pose.edge, k.edge.normalized());
  }
}

TEST(Scalpel, PoseAtClampsOutsideTheKeyframes) {
  const ScalpelPath path = three_keyframes();
  EXPECT_EQ(pose_at(path, -5.0).tip, path.keyframes.front().tip);
  EXPECT_EQ(pose_at(path, -5.0).edge, Vec3(0, 0, 1));
  EXPECT_EQ(pose_at(path, 1e9).tip, path.keyframes.back().tip);
  EXPECT_EQ(pose_at(path, 1e9).edge, Vec3(0, -1, 0));
  const ScalpelPath single{{{3.0, Vec3(1, 1, 1), Vec3(0, 1, 0)}}};
  EXPECT_EQ(pose_at(single, 0.0).tip, Vec3(1, 1, 1));
  EXPECT_EQ(pose_at(single, 7.0).edge, Vec3(0, 1, 0));
}

TEST(Scalpel, PoseAtInterpolatesTheTipLinearly) {
  const ScalpelPath path = three_keyframes();
  // Midpoints of both segments, and a quarter of the second; coordinates of order 1, so
  // a few ulps (1e-15) is all the round-off of one lerp.
  EXPECT_LT((pose_at(path, 0.5).tip - Vec3(0.5, 1, 1.5)).norm(), 1e-15);
  EXPECT_LT((pose_at(path, 1.75).tip - Vec3(0, 1.25, 3.5)).norm(), 1e-15);
  EXPECT_LT((pose_at(path, 1.375).tip - Vec3(0.5, 1.625, 3.25)).norm(), 1e-15);
}

TEST(Scalpel, EdgeRotatesAtConstantAngularRate) {
  // 90 degrees from z to x in one time unit: the edge must turn 90 t degrees about y.
  const ScalpelPath path{{{0.0, Vec3::Zero(), Vec3::UnitZ()}, {1.0, Vec3::Zero(), Vec3::UnitX()}}};
  // atan2-based angles and sin-based slerp carry ~1e-16 rad of round-off; 1e-12 is the
  // brief's bound and leaves four orders of magnitude of room.
  EXPECT_NEAR(angle_between(pose_at(path, 0.25).edge, Vec3::UnitZ()), 22.5 * kDegree, 1e-12);
  for (Real t : {0.1, 0.3, 0.5, 0.7, 0.9}) {
    const Vec3 e = pose_at(path, t).edge;
    EXPECT_NEAR(angle_between(e, Vec3::UnitZ()), 90 * t * kDegree, 1e-12) << "t = " << t;
    EXPECT_NEAR(e.norm(), 1.0, 1e-15) << "unit to round-off";
    EXPECT_NEAR(e.y(), 0.0, 1e-15) << "stays in the plane of the two keyframe edges";
  }
}

TEST(Scalpel, TranslatesAndRotatesAtOnce) {
  const ScalpelPath path{
      {{2.0, Vec3(0, 0, 0), Vec3(1, 0, 0)}, {4.0, Vec3(4, 0, 0), Vec3(0, 1, 0)}}};
  const BladePose pose = pose_at(path, 3.0);
  EXPECT_LT((pose.tip - Vec3(2, 0, 0)).norm(), 1e-15);
  EXPECT_LT((pose.edge - Vec3(1, 1, 0).normalized()).norm(), 1e-15);
}

TEST(Scalpel, SlerpIsSymmetricAndAccurateForTinyAngles) {
  const Vec3 a = Vec3(1, 2, 3).normalized(), b = Vec3(-2, 1, 0.5).normalized();
  for (Real u : {0.0, 0.2, 0.5, 0.9, 1.0})
    EXPECT_LT((slerp(a, b, u) - slerp(b, a, 1 - u)).norm(), 1e-15) << "u = " << u;
  EXPECT_LT((slerp(a, b, 1.0) - b).norm(), 1e-15);
  // A 1e-9 rad rotation: the fraction of the angle must survive (no catastrophic
  // cancellation); relative accuracy 1e-6 is what the ~1e-16 absolute round-off of
  // the angle allows here, with margin.
  const Vec3 c = Vec3(std::cos(1e-9), std::sin(1e-9), 0), x = Vec3::UnitX();
  EXPECT_NEAR(angle_between(x, slerp(x, c, 0.3)), 0.3e-9, 0.3e-15);
}

TEST(Scalpel, ValidationNamesFieldAndValue) {
  const Blade blade{2.0};
  const auto check = [&](ScalpelPath path, Blade b) { validate(path, b); };
  EXPECT_EQ(error_of([&] { check(three_keyframes(), blade); }), "");

  ScalpelPath path = three_keyframes();
  path.keyframes.push_back({0.1, Vec3::Zero(), Vec3::UnitX()});
  EXPECT_EQ(error_of([&] { check(path, blade); }),
            "scalpel.path[3].time = 0.1: keyframe times must increase");

  path = three_keyframes();
  path.keyframes[1].time = 0.0;  // equal times are not increasing either
  EXPECT_EQ(error_of([&] { check(path, blade); }),
            "scalpel.path[1].time = 0: keyframe times must increase");

  path = three_keyframes();
  path.keyframes[2].edge = Vec3::Zero();
  EXPECT_EQ(error_of([&] { check(path, blade); }),
            "scalpel.path[2].edge = (0, 0, 0): edge direction must be non-zero");

  path = three_keyframes();
  path.keyframes[0].tip.y() = std::numeric_limits<Real>::quiet_NaN();
  EXPECT_EQ(error_of([&] { check(path, blade); }),
            "scalpel.path[0].tip = (0, nan, 0): must be finite");

  path = three_keyframes();
  path.keyframes[1].time = std::numeric_limits<Real>::infinity();
  EXPECT_EQ(error_of([&] { check(path, blade); }), "scalpel.path[1].time = inf: must be finite");

  path = three_keyframes();
  path.keyframes[1].edge.x() = -std::numeric_limits<Real>::infinity();
  EXPECT_EQ(error_of([&] { check(path, blade); }),
            "scalpel.path[1].edge = (-inf, 0, 0): must be finite");

  EXPECT_EQ(error_of([&] { check(three_keyframes(), Blade{0.0}); }),
            "scalpel.blade.length = 0: must be > 0");
  EXPECT_EQ(error_of([&] { check(three_keyframes(), Blade{-1.5}); }),
            "scalpel.blade.length = -1.5: must be > 0");
  EXPECT_EQ(error_of([&] { check(ScalpelPath{}, blade); }),
            "scalpel.path: needs at least 1 keyframe, has 0");
}

TEST(Scalpel, ValidationRefusesOppositeSuccessiveEdges) {
  ScalpelPath path{{{0.0, Vec3::Zero(), Vec3::UnitX()}, {1.0, Vec3::Zero(), Vec3(-2, 0, 0)}}};
  const std::string message = error_of([&] { validate(path, Blade{1.0}); });
  EXPECT_EQ(message.rfind("scalpel.path[1].edge = (-2, 0, 0): edge is opposite", 0), 0u) << message;
  // 179 degrees is a legitimate (if fast) turn.
  path.keyframes[1].edge = Vec3(std::cos(179 * kDegree), std::sin(179 * kDegree), 0);
  EXPECT_EQ(error_of([&] { validate(path, Blade{1.0}); }), "");
  EXPECT_NEAR(angle_between(pose_at(path, 0.5).edge, Vec3::UnitX()), 89.5 * kDegree, 1e-12);
}

TEST(Scalpel, PoseAtRefusesEmptyPathAndNanTime) {
  EXPECT_THROW(pose_at(ScalpelPath{}, 0.0), std::invalid_argument);
  EXPECT_THROW(pose_at(three_keyframes(), std::numeric_limits<Real>::quiet_NaN()),
               std::invalid_argument);
}

TEST(Scalpel, EdgePointsLieOnTheSegment) {
  const BladePose pose{Vec3(1, 2, 3), Vec3::UnitY()};
  EXPECT_EQ(edge_point(pose, 0.0), pose.tip);
  EXPECT_EQ(edge_end(pose, Blade{2.5}), Vec3(1, 4.5, 3));
}

}  // namespace
}  // namespace sphcut
