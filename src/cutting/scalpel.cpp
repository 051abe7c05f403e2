#include "sphcut/cutting/scalpel.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <string>
#include <type_traits>

namespace sphcut {
namespace {

// Two successive edges closer than this to opposite (radians) are refused: the rotation
// axis would then come from round-off of the inputs, and slerp loses about
// 1e-16 / 1e-6 = 1e-10 of its accuracy there already.
constexpr Real kOppositeMargin = 1e-6;

std::string show(const Vec3& v) {
  std::ostringstream s;
  s << "(" << v.x() << ", " << v.y() << ", " << v.z() << ")";
  return s.str();
}

std::string keyframe_field(std::size_t i, const char* field) {
  return "scalpel.path[" + std::to_string(i) + "]." + field;
}

template <typename Value>
[[noreturn]] void reject(const std::string& field, const Value& value,
                         const std::string& requirement) {
  std::ostringstream message;
  if constexpr (std::is_same_v<Value, Vec3>) {
    message << field << " = " << show(value) << ": " << requirement;
  } else {
    message << field << " = " << value << ": " << requirement;
  }
  throw std::invalid_argument(message.str());
}

constexpr Real max_path_coordinate = 1e15;

Real angle_between(const Vec3& a, const Vec3& b) {
  // atan2 of |a x b| and a.b keeps full accuracy near 0 and near pi, unlike acos.
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

}  // namespace

void validate(const ScalpelPath& path, const Blade& blade) {
  if (!std::isfinite(blade.length) || blade.length <= 0)
    reject("scalpel.blade.length", blade.length, "must be > 0");
  if (path.keyframes.empty())
    throw std::invalid_argument("scalpel.path: needs at least 1 keyframe, has 0");
  for (std::size_t i = 0; i < path.keyframes.size(); ++i) {
    const ScalpelKeyframe& k = path.keyframes[i];
    if (!std::isfinite(k.time)) reject(keyframe_field(i, "time"), k.time, "must be finite");
    if (!k.tip.allFinite()) reject(keyframe_field(i, "tip"), k.tip, "must be finite");
    // Interpolating between keyframes subtracts and scales their values: beyond 1e15
    // the difference of two finite ones can overflow (found by fuzzing: tips -1e308 and
    // 1e308), and no body is that large.
    if (k.tip.cwiseAbs().maxCoeff() > max_path_coordinate)
      reject(keyframe_field(i, "tip"), k.tip, "coordinates must lie within [-1e15, 1e15]");
    if (std::abs(k.time) > max_path_coordinate)
      reject(keyframe_field(i, "time"), k.time, "must lie within [-1e15, 1e15]");
    if (!k.edge.allFinite()) reject(keyframe_field(i, "edge"), k.edge, "must be finite");
    if (k.edge.squaredNorm() == 0)
      reject(keyframe_field(i, "edge"), k.edge, "edge direction must be non-zero");
    if (i == 0) continue;
    const ScalpelKeyframe& previous = path.keyframes[i - 1];
    if (!(k.time > previous.time))
      reject(keyframe_field(i, "time"), k.time, "keyframe times must increase");
    if (angle_between(previous.edge, k.edge) > std::numbers::pi - kOppositeMargin)
      reject(keyframe_field(i, "edge"), k.edge,
             "edge is opposite to the previous keyframe's, so the rotation axis is undefined "
             "(insert a keyframe in between)");
  }
}

Vec3 slerp(const Vec3& a, const Vec3& b, Real u) {
  const Real omega = angle_between(a, b);
  if (omega == 0) return a;
  // sin(u w)/sin(w) stays accurate for small w (both factors carry relative round-off
  // only), so no separate linear branch is needed; the normalisation removes the last
  // ulps so that the result is unit to round-off.
  const Real s = std::sin(omega);
  const Vec3 v = (std::sin((1 - u) * omega) / s) * a + (std::sin(u * omega) / s) * b;
  return v.normalized();
}

BladePose pose_at(const ScalpelPath& path, Real time) {
  if (path.keyframes.empty()) throw std::invalid_argument("pose_at: scalpel path is empty");
  if (std::isnan(time)) throw std::invalid_argument("pose_at: time = nan: must be a number");
  const auto& keys = path.keyframes;
  const auto at = [](const ScalpelKeyframe& k) { return BladePose{k.tip, k.edge.normalized()}; };
  if (time <= keys.front().time) return at(keys.front());
  if (time >= keys.back().time) return at(keys.back());
  // First keyframe strictly later than `time`; it exists and is not the first one.
  const auto next = std::upper_bound(keys.begin(), keys.end(), time,
                                     [](Real t, const ScalpelKeyframe& k) { return t < k.time; });
  const ScalpelKeyframe& k1 = *next;
  const ScalpelKeyframe& k0 = *(next - 1);
  if (time == k0.time) return at(k0);  // exact at keyframes, whatever slerp's round-off
  const Real u = (time - k0.time) / (k1.time - k0.time);
  return BladePose{k0.tip + u * (k1.tip - k0.tip),
                   slerp(k0.edge.normalized(), k1.edge.normalized(), u)};
}

}  // namespace sphcut
