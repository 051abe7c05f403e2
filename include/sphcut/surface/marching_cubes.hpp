#pragma once
// Marching cubes: the iso-surface of a sampled density field as an indexed triangle mesh
// (the organ surface of issue 4, thesis 2.1.3).
#include "sphcut/core/types.hpp"
#include "sphcut/surface/scalar_grid.hpp"
#include "sphcut/surface/triangle_mesh.hpp"

namespace sphcut {

// Extracts the surface {x : f(x) = iso} of `field`, where the inside is f > iso (the field
// is a density, high inside); values equal to iso count as outside.
//
// Output (see triangle_mesh.hpp):
//   vertices  (V) exactly one per grid edge whose end points lie on different sides, placed
//             by linear interpolation along the edge; ordered by the row of points the
//             edge starts in (k, then j), and within a row the x edges by i, then the y
//             edges, then the z edges.
//   normals   (V) unit, outward: minus the field gradient (central differences at grid
//             points, one-sided on the grid border) interpolated along the edge like the
//             position; where that gradient vanishes, the area-weighted normal of the
//             vertex's triangles; failing that, the edge direction towards its outside end.
//   triangles (T) counter-clockwise seen from outside (right-hand normal towards lower
//             values), ordered by cell (k, then j, then i).
//
// A face of a cell whose inside corners are diagonal opposites is resolved by separating
// the inside corners, a rule that depends on the face alone, so neighbouring cells agree:
// the mesh is a closed, consistently oriented 2-manifold whenever every point on the
// grid's outer layer is <= iso. The output is bit-identical for every thread count.
//
// A grid with fewer than 2 points on an axis gives an empty mesh. Throws
// std::invalid_argument when iso or a field value is not finite, when values.size() does
// not match the geometry, when the spacing is not positive (or not finite), or when the
// origin is not finite.
TriangleMesh marching_cubes(const ScalarGrid& field, Real iso);

}  // namespace sphcut
