#include "sphcut/cutting/cut_surface.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace sphcut {
namespace {

[[noreturn]] void reject(const char* field, Real value, const char* requirement) {
  std::ostringstream message;
  message << field << " = " << value << ": " << requirement;
  throw std::invalid_argument(message.str());
}

// More samples than this is a unit mistake (e.g. dt in ms against t in s), not a run.
constexpr Real kMaxSamples = 1e9;

}  // namespace

Vec3 normal(const CutSurface& s) { return s.edge.cross(s.sweep).normalized(); }

Real signed_distance(const CutSurface& s, const Vec3& x) { return (x - s.origin).dot(normal(s)); }

bool projects_inside(const CutSurface& s, const Vec3& x, Real tolerance) {
  const Vec3 r = x - s.origin;
  const Real along_edge = r.dot(s.edge), along_sweep = r.dot(s.sweep);
  return along_edge >= -tolerance && along_edge <= s.edge_length + tolerance &&
         along_sweep >= -tolerance && along_sweep <= s.sweep_length + tolerance;
}

bool segment_crosses(const CutSurface& s, const Vec3& p, const Vec3& q) {
  const Real dp = signed_distance(s, p), dq = signed_distance(s, q);
  // Strict opposite signs also exclude the parallel case (dp == dq), so the division
  // below is by a non-zero number and the fraction lies in (0, 1).
  if (!((dp > 0 && dq < 0) || (dp < 0 && dq > 0))) return false;
  const Vec3 hit = p + (dp / (dp - dq)) * (q - p);
  return projects_inside(s, hit, 0);
}

std::array<Vec3, 4> corners(const CutSurface& s) {
  const Vec3 a = s.edge_length * s.edge, b = s.sweep_length * s.sweep;
  return {s.origin, s.origin + a, s.origin + a + b, s.origin + b};
}

Real edge_displacement(const BladePose& from, const BladePose& to, const Blade& blade) {
  const Real at_tip = (to.tip - from.tip).norm();
  const Real at_end = (edge_end(to, blade) - edge_end(from, blade)).norm();
  return std::max(at_tip, at_end);
}

Vec3 edge_midpoint(const BladePose& pose, const Blade& blade) {
  return edge_point(pose, blade.length / 2);
}

namespace {

// The unit bisector of two unit vectors, or `fallback` when they are (nearly) opposite:
// |a + b| = 2 cos(theta / 2) below 1e-6 means within 1e-6 rad of opposite, where the
// bisector's direction would be round-off.
Vec3 bisector(const Vec3& a, const Vec3& b, const Vec3& fallback) {
  const Vec3 sum = a + b;
  const Real norm = sum.norm();
  return norm < 1e-6 ? fallback : Vec3(sum / norm);
}

}  // namespace

std::optional<CutSurface> sweep_rectangle(const BladePose& from, const BladePose& to,
                                          const Blade& blade, Real min_sweep) {
  const Vec3 a = bisector(from.edge, to.edge, to.edge);
  const Vec3 start = edge_midpoint(from, blade);
  const Vec3 motion = edge_midpoint(to, blade) - start;
  const Vec3 b = motion - a.dot(motion) * a;  // Eq. 3.4: x2a - x1
  const Real sweep_length = b.norm();
  if (!(sweep_length > min_sweep)) return std::nullopt;
  return CutSurface{start - (blade.length / 2) * a, a, b / sweep_length, blade.length,
                    sweep_length};
}

BladePose halfway(const BladePose& a, const BladePose& b) {
  return BladePose{(a.tip + b.tip) / 2, bisector(a.edge, b.edge, b.edge)};
}

CutSurfaceGenerator::CutSurfaceGenerator(Real spacing, const Blade& blade)
    : blade_(blade), issue_distance_(spacing * std::sqrt(Real{3})), min_sweep_(1e-9 * spacing) {
  // min_sweep_: a sweep a billionth of the spacing long separates no pair of lattice
  // particles, and its direction (hence the plane's normal) would be mostly round-off.
  if (!std::isfinite(spacing) || spacing <= 0) reject("dx", spacing, "must be > 0");
  if (!std::isfinite(blade.length) || blade.length <= 0)
    reject("scalpel.blade.length", blade.length, "must be > 0");
}

std::optional<CutSurface> CutSurfaceGenerator::issue(const BladePose& pose) {
  std::optional<CutSurface> surface = sweep_rectangle(start_, pose, blade_, min_sweep_);
  if (!surface) return std::nullopt;  // motion along the edge only: keep the last issue
  // The next surface starts half of this one's sweep back (thesis 3.3.1 overlap).
  start_ = halfway(start_, pose);
  last_issue_ = pose;
  return surface;
}

std::optional<CutSurface> CutSurfaceGenerator::update(const BladePose& pose, bool blade_in_body) {
  if (!cutting_) {
    if (!blade_in_body) return std::nullopt;
    cutting_ = true;  // entry: this pose is x1
    last_issue_ = last_pose_ = start_ = pose;
    return std::nullopt;
  }
  if (!blade_in_body) {
    // Left the body: cover the rest of the motion up to this first pose outside.
    cutting_ = false;
    if (edge_displacement(last_issue_, pose, blade_) > 0) return issue(pose);
    return std::nullopt;
  }
  last_pose_ = pose;
  if (edge_displacement(last_issue_, pose, blade_) > issue_distance_) return issue(pose);
  return std::nullopt;
}

std::optional<CutSurface> CutSurfaceGenerator::corner(const BladePose& pose, bool blade_in_body) {
  if (!cutting_ || !blade_in_body) return update(pose, blade_in_body);
  last_pose_ = pose;
  if (edge_displacement(last_issue_, pose, blade_) > 0) return issue(pose);
  return std::nullopt;
}

void CutSurfaceGenerator::restore(const Progress& progress) {
  cutting_ = progress.cutting;
  last_issue_ = progress.last_issue;
  last_pose_ = progress.last_pose;
  start_ = progress.start;
}

std::optional<CutSurface> CutSurfaceGenerator::finish() {
  if (!cutting_) return std::nullopt;
  cutting_ = false;
  if (edge_displacement(last_issue_, last_pose_, blade_) > 0) return issue(last_pose_);
  return std::nullopt;
}

std::vector<CutSurface> surfaces_along(const ScalpelPath& path, const Blade& blade, Real dx,
                                       Real t0, Real t1, Real sample_dt,
                                       const BladeInside& inside) {
  validate(path, blade);
  if (!std::isfinite(dx) || dx <= 0) reject("dx", dx, "must be > 0");
  if (!std::isfinite(t0)) reject("t0", t0, "must be finite");
  if (!std::isfinite(t1) || t1 < t0) reject("t1", t1, "must be finite and >= t0");
  if (!std::isfinite(sample_dt) || sample_dt <= 0) reject("sample_dt", sample_dt, "must be > 0");
  // The 1e-9 slack keeps a duration that is a whole number of steps up to round-off from
  // getting an extra sample a few ulps after the last full step.
  const Real steps = std::ceil((t1 - t0) / sample_dt - 1e-9);
  if (!(steps <= kMaxSamples)) reject("sample_dt", sample_dt, "gives more than 1e9 samples");
  const auto n = static_cast<std::int64_t>(std::max(steps, Real{0}));

  CutSurfaceGenerator generator(dx, blade);
  std::vector<CutSurface> surfaces;
  // The keyframes strictly between samples are reported too, as corners, as the run loop
  // reports them (a turning point is reached whatever sample_dt).
  std::size_t key = 0;
  const auto& keys = path.keyframes;
  Real previous = -std::numeric_limits<Real>::infinity();
  for (std::int64_t k = 0; k <= n; ++k) {
    // Times from the step count, not accumulated, so that round-off does not drift.
    const Real t = k == n ? t1 : t0 + static_cast<Real>(k) * sample_dt;
    for (; key < keys.size() && keys[key].time < t; ++key) {
      if (keys[key].time <= previous || keys[key].time < t0) continue;
      const BladePose corner{keys[key].tip, keys[key].edge.normalized()};
      if (auto s = generator.corner(corner, inside(corner))) surfaces.push_back(*s);
    }
    const bool at_key = key < keys.size() && keys[key].time == t;
    const BladePose pose = pose_at(path, t);
    if (auto s =
            at_key ? generator.corner(pose, inside(pose)) : generator.update(pose, inside(pose)))
      surfaces.push_back(*s);
    previous = t;
  }
  if (auto s = generator.finish()) surfaces.push_back(*s);
  return surfaces;
}

}  // namespace sphcut
