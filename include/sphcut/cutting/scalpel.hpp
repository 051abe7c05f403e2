#pragma once
// The scalpel: its cutting edge and a scripted path of keyframes (thesis 3.3.1).
//
// The thesis's framework moved the scalpel by translation only; here a path both
// translates the edge (tip interpolated linearly) and rotates it (edge direction
// interpolated by slerp, i.e. a rotation about the axis edge_i x edge_{i+1} at a constant
// angular rate), so the cut-surface generator has to cope with both.
#include <vector>

#include "sphcut/core/types.hpp"

namespace sphcut {

// The blade's geometry that does not change along a path.
struct Blade {
  Real length = 0;  // length of the cutting edge, > 0 (same length unit as the body)
};

// Where the blade is at one instant. The cutting edge is the closed segment
//   { tip + s * edge : 0 <= s <= Blade::length },
// with `edge` a unit vector pointing from the tip (the scalpel's point) along the edge
// towards the handle. pose_at always returns a unit `edge`; code that builds a pose by
// hand must normalise it.
struct BladePose {
  Vec3 tip = Vec3::Zero();
  Vec3 edge = Vec3::UnitX();
};

// The point of the edge at arc length s from the tip (s in [0, blade.length]).
inline Vec3 edge_point(const BladePose& pose, Real s) { return pose.tip + s * pose.edge; }
// The far end of the edge, tip + length * edge.
inline Vec3 edge_end(const BladePose& pose, const Blade& blade) {
  return edge_point(pose, blade.length);
}

// One keyframe: at `time` the tip is at `tip` and the edge points along `edge`. `edge`
// need not be unit (it is normalised when interpolated) but must be non-zero.
struct ScalpelKeyframe {
  Real time = 0;
  Vec3 tip = Vec3::Zero();
  Vec3 edge = Vec3::UnitX();
};

// Keyframes with strictly increasing times. Before the first keyframe the scalpel rests at
// the first one, after the last at the last one.
struct ScalpelPath {
  std::vector<ScalpelKeyframe> keyframes;
};

// Throws std::invalid_argument naming the field and its value, e.g.
// "scalpel.path[2].time = 0.1: keyframe times must increase" or
// "scalpel.blade.length = 0: must be > 0". Checks: blade length finite and > 0; at least
// one keyframe; every time, tip and edge finite; edges non-zero; times strictly
// increasing; successive edges not (nearly) opposite, because the rotation between two
// opposite directions has no defined axis (insert a keyframe in between).
void validate(const ScalpelPath& path, const Blade& blade);

// The pose at `time`: tip linearly interpolated and edge slerped between the keyframes
// around `time`, clamped to the first/last keyframe outside their time range. At a
// keyframe's time it returns that keyframe exactly (edge normalised). Expects a path
// that passed validate(); throws std::invalid_argument if it is empty or `time` is NaN.
BladePose pose_at(const ScalpelPath& path, Real time);

// Spherical linear interpolation of the unit vectors a and b at u in [0, 1]: a rotation of
// a towards b about a x b by u times their angle. a and b must not be opposite.
Vec3 slerp(const Vec3& a, const Vec3& b, Real u);

}  // namespace sphcut
