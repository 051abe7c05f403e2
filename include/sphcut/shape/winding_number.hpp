#pragma once
// The generalised winding number of a triangle mesh (Jacobson, Kavan, Sorkine-Hornung 2013):
// w(p) = 1/(4 pi) sum_t Omega_t(p), Omega_t the signed solid angle of triangle t seen from p
// (Van Oosterom and Strackee 1983). For a closed, outward-oriented mesh w is 1 inside and 0
// outside; a small hole only blurs w near the hole, so "w >= 1/2" is a robust inside test
// for meshes that are not quite watertight.
#include <array>
#include <vector>

#include "sphcut/core/types.hpp"
#include "sphcut/surface/triangle_mesh.hpp"

namespace sphcut {

Real winding_number(const TriangleMesh& mesh, const Vec3& point);

// w at every point (OpenMP over the points; each point's sum runs in triangle order, so the
// result does not depend on the thread count). Cost: points x triangles solid angles.
std::vector<Real> winding_numbers(const TriangleMesh& mesh, const std::vector<Vec3>& points);

// w at the points origin + spacing (i + 1/2, j + 1/2, k + 1/2) of a lattice of `counts`
// (x fastest), faster than winding_numbers for the same points: w is computed exactly at
// the points near the mesh (inside some triangle's bounding box grown by half a spacing), and
// for each 6-connected component of the other points once, at its first point; where that
// value is within 1e-6 of an integer (a closed mesh: w is constant between its sheets, and
// no lattice edge between two far points crosses a triangle) the whole component takes it,
// otherwise (a hole's blur) every point of the component is computed exactly. So a point is
// on the same side of 1/2, and as far from 0 and 1 within tolerances of 1e-6, as with
// winding_numbers; the values themselves differ by round-off.
std::vector<Real> lattice_winding_numbers(const TriangleMesh& mesh, const Vec3& origin,
                                          Real spacing, const std::array<Index, 3>& counts);

}  // namespace sphcut
