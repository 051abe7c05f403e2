#include "sphcut/shape/winding_number.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>

namespace sphcut {
namespace {

// Omega = 2 atan2(a . (b x c), |a||b||c| + (a.b)|c| + (b.c)|a| + (c.a)|b|), a, b, c the
// corners relative to the point.
Real solid_angle(const Vec3& a, const Vec3& b, const Vec3& c) {
  const Real la = a.norm(), lb = b.norm(), lc = c.norm();
  const Real numerator = a.dot(b.cross(c));
  const Real denominator = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
  return 2 * std::atan2(numerator, denominator);
}

}  // namespace

Real winding_number(const TriangleMesh& mesh, const Vec3& p) {
  Real sum = 0;
  for (const auto& t : mesh.triangles)
    sum += solid_angle(mesh.vertices[static_cast<std::size_t>(t[0])] - p,
                       mesh.vertices[static_cast<std::size_t>(t[1])] - p,
                       mesh.vertices[static_cast<std::size_t>(t[2])] - p);
  return sum / (4 * std::numbers::pi);
}

std::vector<Real> winding_numbers(const TriangleMesh& mesh, const std::vector<Vec3>& points) {
  std::vector<Real> w(points.size());
  const auto n = static_cast<std::ptrdiff_t>(points.size());
#pragma omp parallel for schedule(dynamic, 64)
  for (std::ptrdiff_t i = 0; i < n; ++i)
    w[static_cast<std::size_t>(i)] = winding_number(mesh, points[static_cast<std::size_t>(i)]);
  return w;
}

std::vector<Real> lattice_winding_numbers(const TriangleMesh& mesh, const Vec3& origin,
                                          Real spacing, const std::array<Index, 3>& counts) {
  const std::size_t nx = static_cast<std::size_t>(counts[0]);
  const std::size_t ny = static_cast<std::size_t>(counts[1]);
  const std::size_t nz = static_cast<std::size_t>(counts[2]);
  const std::size_t total = nx * ny * nz;
  const auto point = [&](std::size_t i, std::size_t j, std::size_t k) {
    return Vec3(origin + spacing * Vec3(static_cast<Real>(i) + 0.5, static_cast<Real>(j) + 0.5,
                                        static_cast<Real>(k) + 0.5));
  };
  const auto point_of = [&](std::size_t p) { return point(p % nx, (p / nx) % ny, p / (nx * ny)); };
  // Near: inside a triangle's bounding box grown by half a spacing (a superset of the points
  // within half a spacing of the mesh). A lattice edge between two far points cannot meet a
  // triangle: each of its points is within half a spacing of one of its ends.
  std::vector<std::uint8_t> near(total, 0);
  const auto clamp_index = [&](Real x, std::size_t n) {
    return static_cast<std::size_t>(std::clamp<Real>(x, 0, static_cast<Real>(n) - 1));
  };
  for (const auto& t : mesh.triangles) {
    Vec3 lo = mesh.vertices[static_cast<std::size_t>(t[0])], hi = lo;
    for (int c = 1; c < 3; ++c) {
      lo = lo.cwiseMin(mesh.vertices[static_cast<std::size_t>(t[static_cast<std::size_t>(c)])]);
      hi = hi.cwiseMax(mesh.vertices[static_cast<std::size_t>(t[static_cast<std::size_t>(c)])]);
    }
    // Lattice indices i whose point origin + (i + 1/2) spacing lies within half a spacing of
    // [lo, hi]: i >= (lo - origin) / spacing - 1 and i <= (hi - origin) / spacing; 1e-6 of a
    // spacing more each way absorbs the round-off of the divisions (about 1e-12).
    const Vec3 a = (lo - origin) / spacing - Vec3::Constant(1 + 1e-6);
    const Vec3 b = (hi - origin) / spacing + Vec3::Constant(1e-6);
    const std::array<std::size_t, 3> first{clamp_index(std::floor(a.x()), nx),
                                           clamp_index(std::floor(a.y()), ny),
                                           clamp_index(std::floor(a.z()), nz)};
    const std::array<std::size_t, 3> last{clamp_index(std::ceil(b.x()), nx),
                                          clamp_index(std::ceil(b.y()), ny),
                                          clamp_index(std::ceil(b.z()), nz)};
    for (std::size_t k = first[2]; k <= last[2]; ++k)
      for (std::size_t j = first[1]; j <= last[1]; ++j)
        for (std::size_t i = first[0]; i <= last[0]; ++i) near[(k * ny + j) * nx + i] = 1;
  }
  std::vector<Real> w(total, 0);
  std::vector<std::size_t> exact;
  for (std::size_t p = 0; p < total; ++p)
    if (near[p]) exact.push_back(p);
  // The far points' components (6-connected), each led by its lowest index.
  std::vector<std::int64_t> component(total, -1);
  std::vector<std::vector<std::size_t>> members;
  std::vector<std::size_t> queue;
  for (std::size_t p = 0; p < total; ++p) {
    if (near[p] || component[p] >= 0) continue;
    const auto id = static_cast<std::int64_t>(members.size());
    members.emplace_back();
    queue.assign(1, p);
    component[p] = id;
    while (!queue.empty()) {
      const std::size_t q = queue.back();
      queue.pop_back();
      members.back().push_back(q);
      const std::size_t i = q % nx, j = (q / nx) % ny, k = q / (nx * ny);
      const std::size_t next[6] = {i > 0 ? q - 1 : q,       i + 1 < nx ? q + 1 : q,
                                   j > 0 ? q - nx : q,      j + 1 < ny ? q + nx : q,
                                   k > 0 ? q - nx * ny : q, k + 1 < nz ? q + nx * ny : q};
      for (std::size_t r : next)
        if (!near[r] && component[r] < 0) {
          component[r] = id;
          queue.push_back(r);
        }
    }
    std::sort(members.back().begin(), members.back().end());
  }
  std::vector<Real> leader(members.size());
  {
    const auto n = static_cast<std::ptrdiff_t>(members.size());
#pragma omp parallel for schedule(dynamic, 1)
    for (std::ptrdiff_t c = 0; c < n; ++c)
      leader[static_cast<std::size_t>(c)] =
          winding_number(mesh, point_of(members[static_cast<std::size_t>(c)].front()));
  }
  for (std::size_t c = 0; c < members.size(); ++c) {
    // 1e-6: a closed mesh's w is an integer to round-off (about 1e-12 per 1e4 triangles).
    if (std::abs(leader[c] - std::round(leader[c])) < 1e-6) {
      for (std::size_t p : members[c]) w[p] = leader[c];
    } else {
      exact.insert(exact.end(), members[c].begin(), members[c].end());
    }
  }
  const auto n = static_cast<std::ptrdiff_t>(exact.size());
#pragma omp parallel for schedule(dynamic, 64)
  for (std::ptrdiff_t e = 0; e < n; ++e) {
    const std::size_t p = exact[static_cast<std::size_t>(e)];
    w[p] = winding_number(mesh, point_of(p));
  }
  return w;
}

}  // namespace sphcut
