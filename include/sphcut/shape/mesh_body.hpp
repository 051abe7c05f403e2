#pragma once
// A body from a closed triangle mesh: the lattice points inside it (docs/shapes.md). The
// lattice covers the mesh's bounding box, centred on it; a point is inside where the
// generalised winding number is >= 1/2 (meshes wound inward are accepted: their winding
// numbers are negated). A mesh whose inside is undefined is refused.
#include <string>
#include <vector>

#include "sphcut/core/body.hpp"
#include "sphcut/surface/triangle_mesh.hpp"

namespace sphcut {

// Share of the sampled lattice points at which the winding number may be far from 0 and 1
// (a hole blurs it near the hole); above it the mesh is refused as open or self-intersecting.
constexpr Real max_undefined_inside_fraction = 0.01;
// |w - 0| or |w - 1| below this counts as defined.
constexpr Real winding_number_tolerance = 0.2;

// What a mesh looks like to the sampler, for messages and reports.
struct MeshDiagnosis {
  Index triangles = 0;
  Index boundary_edges = 0;     // edges that one triangle uses (an odd count)
  Index nonmanifold_edges = 0;  // edges that more than two triangles use
  Real signed_volume = 0;       // sum of a . (b x c) / 6; negative: wound inward
};

MeshDiagnosis diagnose_mesh(const TriangleMesh& mesh);

// Inside flags of points (1 inside), with the checks above; `name` starts every message.
// Throws std::invalid_argument when the mesh has no triangles, an index outside the vertices,
// a vertex that is not finite, encloses no volume, or leaves inside undefined at more than
// max_undefined_inside_fraction of the points.
std::vector<std::uint8_t> inside_flags(const TriangleMesh& mesh, const std::vector<Vec3>& points,
                                       const std::string& name);

// The body: origin and counts of the lattice over the bounding box (counts = ceil(extent /
// spacing) along each axis), and its inside flags. Throws as inside_flags does, and when no
// lattice point lies inside (the mesh is thinner than the spacing) or the spacing is not
// finite and > 0.
BoxBody sample_mesh_body(const TriangleMesh& mesh, Real spacing, const std::string& name);

}  // namespace sphcut
