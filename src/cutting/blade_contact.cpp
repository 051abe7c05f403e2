#include "sphcut/cutting/blade_contact.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace sphcut {
namespace {

// Cell indices stay far below 2^62 so that index arithmetic cannot overflow; a body that
// spans more cells than this has exploded (or the radius is a unit mistake).
constexpr Real kMaxCellsPerAxis = 4.0e18;

[[noreturn]] void reject(const std::string& field, Real value, const char* requirement) {
  std::ostringstream message;
  message << field << " = " << value << ": " << requirement;
  throw std::invalid_argument(message.str());
}

// Squared distance from x to the segment { a + s e : s in [0, length] }, e unit.
Real squared_distance_to_segment(const Vec3& x, const Vec3& a, const Vec3& e, Real length) {
  const Real s = std::clamp((x - a).dot(e), Real{0}, length);
  return (x - a - s * e).squaredNorm();
}

}  // namespace

Real default_contact_radius(Real dx) { return dx * std::sqrt(Real{3}) / 2; }

std::size_t BodyProximity::CellHash::operator()(const Cell& c) const {
  // The large odd multipliers of Teschner et al. (2003) spread neighbouring cells over
  // the buckets; unordered_map compares whole keys, so a collision costs time only.
  const auto u = [](std::int64_t v) { return static_cast<std::uint64_t>(v); };
  return static_cast<std::size_t>((u(c[0]) * 73856093u) ^ (u(c[1]) * 19349663u) ^
                                  (u(c[2]) * 83492791u));
}

BodyProximity::BodyProximity(const std::vector<Vec3>& positions,
                             const std::vector<std::uint8_t>& counted, Real radius)
    : radius_(radius) {
  if (!std::isfinite(radius) || radius <= 0) reject("radius", radius, "must be > 0");
  if (counted.size() != positions.size()) {
    std::ostringstream m;
    m << "counted: has " << counted.size() << " entries for " << positions.size() << " positions";
    throw std::invalid_argument(m.str());
  }
  std::vector<std::size_t> members;
  for (std::size_t i = 0; i < positions.size(); ++i) {
    if (!counted[i]) continue;
    if (!positions[i].allFinite()) {
      std::ostringstream m;
      m << "positions[" << i << "]: counted particle at a non-finite position";
      throw std::invalid_argument(m.str());
    }
    members.push_back(i);
  }
  if (members.empty()) return;

  lower_ = upper_ = positions[members.front()];
  for (std::size_t i : members) {
    lower_ = lower_.cwiseMin(positions[i]);
    upper_ = upper_.cwiseMax(positions[i]);
  }
  const Real span = (upper_ - lower_).maxCoeff() / radius_;
  if (!(span < kMaxCellsPerAxis)) reject("radius", radius, "too small for the body's extent");

  std::vector<Cell> cell(positions.size());
  for (std::size_t i : members) cell[i] = cell_of(positions[i]);
  // Sorted by cell, ties by index: the layout and hence every answer are deterministic.
  std::stable_sort(members.begin(), members.end(),
                   [&](std::size_t a, std::size_t b) { return cell[a] < cell[b]; });
  points_.reserve(members.size());
  cells_.reserve(members.size());
  for (std::size_t k = 0; k < members.size(); ++k) {
    const Cell& c = cell[members[k]];
    if (k == 0 || c != cell[members[k - 1]]) cells_.emplace(c, std::make_pair(k, k));
    ++cells_[c].second;
    points_.push_back(positions[members[k]]);
  }
}

BodyProximity::Cell BodyProximity::cell_of(const Vec3& x) const {
  // Only called on points inside the bounding box, so every index is in [0, span].
  Cell c;
  for (int axis = 0; axis < 3; ++axis)
    c[axis] = static_cast<std::int64_t>(std::floor((x[axis] - lower_[axis]) / radius_));
  return c;
}

template <typename Hit>
bool BodyProximity::any_in_box(const Vec3& lo, const Vec3& hi, const Hit& hit) const {
  if (points_.empty()) return false;
  // Clip to the bounding box: cells outside it are empty, and the clipped corners keep
  // cell_of's indices in range. floor((x - lower) / r) is monotone in x under rounding,
  // so every particle inside [lo, hi] lies in a cell of the range below.
  const Vec3 a = lo.cwiseMax(lower_), b = hi.cwiseMin(upper_);
  if ((a.array() > b.array()).any()) return false;
  const Cell first = cell_of(a), last = cell_of(b);
  for (std::int64_t z = first[2]; z <= last[2]; ++z)
    for (std::int64_t y = first[1]; y <= last[1]; ++y)
      for (std::int64_t x = first[0]; x <= last[0]; ++x) {
        const auto found = cells_.find(Cell{x, y, z});
        if (found == cells_.end()) continue;
        for (std::size_t k = found->second.first; k < found->second.second; ++k)
          if (hit(points_[k])) return true;
      }
  return false;
}

bool BodyProximity::near(const Vec3& x) const {
  // Half-width 1.5 r instead of r: a particle at distance exactly r must not be lost to
  // round-off in the box corners; the distance test below decides.
  const Vec3 half = Vec3::Constant(1.5 * radius_);
  const Real r2 = radius_ * radius_;
  return any_in_box(x - half, x + half, [&](const Vec3& p) { return (p - x).squaredNorm() <= r2; });
}

bool BodyProximity::touches(const BladePose& pose, const Blade& blade) const {
  if (!std::isfinite(blade.length) || blade.length < 0)
    reject("blade.length", blade.length, "must be finite and >= 0");
  if (!pose.tip.allFinite() || !pose.edge.allFinite())
    throw std::invalid_argument("touches: blade pose is not finite");
  if (points_.empty()) return false;
  const Vec3 end = edge_end(pose, blade);
  const Vec3 reach = Vec3::Constant(radius_);
  // The capsule's bounding box against the body's: most queries far from the body stop here.
  if (((pose.tip.cwiseMin(end) - reach).array() > upper_.array()).any() ||
      ((pose.tip.cwiseMax(end) + reach).array() < lower_.array()).any())
    return false;
  // Samples at spacing <= r put every edge point within r/2 of a sample, so a particle
  // within r of the edge lies within 1.5 r of a sample (per coordinate too). The boxes
  // use 2 r: the extra half radius absorbs round-off in the sample positions. Each
  // candidate is then tested exactly by its distance to the segment.
  const auto intervals =
      static_cast<std::int64_t>(std::max(Real{1}, std::ceil(blade.length / radius_)));
  const Vec3 half = Vec3::Constant(2 * radius_);
  const Real r2 = radius_ * radius_;
  const auto hit = [&](const Vec3& p) {
    return squared_distance_to_segment(p, pose.tip, pose.edge, blade.length) <= r2;
  };
  for (std::int64_t k = 0; k <= intervals; ++k) {
    const Vec3 sample =
        edge_point(pose, blade.length * static_cast<Real>(k) / static_cast<Real>(intervals));
    if (any_in_box(sample - half, sample + half, hit)) return true;
  }
  return false;
}

}  // namespace sphcut
