#pragma once
// The generalised winding number of a triangle mesh (Jacobson, Kavan, Sorkine-Hornung 2013):
// w(p) = 1/(4 pi) sum_t Omega_t(p), Omega_t the signed solid angle of triangle t seen from p
// (Van Oosterom and Strackee 1983). For a closed, outward-oriented mesh w is 1 inside and 0
// outside; a small hole only blurs w near the hole, so "w >= 1/2" is a robust inside test
// for meshes that are not quite watertight.
#include <vector>

#include "sphcut/core/types.hpp"
#include "sphcut/surface/triangle_mesh.hpp"

namespace sphcut {

Real winding_number(const TriangleMesh& mesh, const Vec3& point);

// w at every point (OpenMP over the points; each point's sum runs in triangle order, so the
// result does not depend on the thread count). Cost: points x triangles solid angles.
std::vector<Real> winding_numbers(const TriangleMesh& mesh, const std::vector<Vec3>& points);

}  // namespace sphcut
