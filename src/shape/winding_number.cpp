#include "sphcut/shape/winding_number.hpp"

#include <Eigen/Geometry>
#include <cmath>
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

}  // namespace sphcut
