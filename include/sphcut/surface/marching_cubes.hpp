#pragma once
// Marching cubes: the iso-surface of a sampled density field as an indexed triangle mesh
// (the organ surface of issue 4, thesis 2.1.3).
#include <cstdint>
#include <memory>

#include "sphcut/core/types.hpp"
#include "sphcut/surface/grid_changes.hpp"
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

// How the extraction counts the bits of its bit planes: with the popcnt instruction where
// the CPU has it, else with a few arithmetic instructions per word (the x86-64 baseline the
// build targets has no popcnt). Both count exactly, so they give the same mesh; tests
// switch between them to check. set_bit_count returns false (and changes nothing) when the
// CPU lacks popcnt. Process-wide: not to be switched during an extraction.
enum class BitCount : std::uint8_t { Portable, Popcnt };
BitCount bit_count();
bool set_bit_count(BitCount kind);

struct MarchingCubesStatistics {
  bool full = true;             // every vertex computed
  Index vertices_computed = 0;  // the others were copied from the previous mesh
  Index rows_classified = 0;    // rows of points whose inside bits were recomputed (or all)
  // Rows of cells (a row along x per j, k) triangulated; the others' triangles were copied
  // from the previous mesh, renumbered.
  Index cell_rows_triangulated = 0;
};

// Marching cubes kept up to date with a field that changes in places between updates
// (the incremental surface of thesis 4.2 and 5.2): the mesh after each update is exactly
// marching_cubes(field, iso) with every vertex then moved by normal_offset along its
// normal (OrganSurface's face offset), but only the vertices near changed points are
// computed; the others are copied from the previous mesh. A row of cells whose four
// bounding rows of points kept their inside and crossing bits keeps its triangles, their
// ids moved as those rows' vertices moved; only the other rows are triangulated.
//
// A vertex on the edge from point p to point q depends on the values at p, q and their
// axis neighbours (its position and gradient), so it is recomputed when a point within
// one step (in each axis) of p or q changed. The first update, a change of geometry or iso
// and changes.all recompute everything. A vertex whose gradient vanished is always
// recomputed (its normal comes from the triangles around it).
class MarchingCubes {
 public:
  explicit MarchingCubes(Real normal_offset = 0);
  ~MarchingCubes();
  MarchingCubes(MarchingCubes&&) noexcept;
  MarchingCubes& operator=(MarchingCubes&&) noexcept;

  // changes: the points whose values may differ from the previous update's field; it must
  // cover every changed point (a superset is fine). Same errors as marching_cubes(); after
  // an error the next update is full.
  const TriangleMesh& update(const ScalarGrid& field, Real iso, const GridChanges& changes);
  const TriangleMesh& mesh() const;
  const MarchingCubesStatistics& last_update() const;

 private:
  struct Workspace;
  std::unique_ptr<Workspace> work_;
};

}  // namespace sphcut
