#pragma once
// Topology and geometry of a triangle mesh: what the surface tests check and the run
// summary reports (closedness, orientation, components, enclosed volume, Euler number).
#include <vector>

#include "sphcut/core/types.hpp"
#include "sphcut/surface/triangle_mesh.hpp"

namespace sphcut {

// A set of triangles connected through shared edges.
struct MeshComponent {
  Index triangles = 0;
  Real area = 0;
  // Signed volume by the divergence theorem, sum over triangles of a . (b x c) / 6 with
  // positions relative to the component's first vertex: positive when the triangles are
  // counter-clockwise seen from outside. Meaningful for a closed component (an open one's
  // depends on that reference point).
  Real volume = 0;
};

struct MeshAnalysis {
  Index vertices = 0;               // vertices used by at least one triangle
  Index unreferenced_vertices = 0;  // vertices no triangle uses (not counted in V)
  Index edges = 0;                  // undirected edges
  Index triangles = 0;
  Index degenerate_triangles = 0;  // a vertex index repeated; their repeated edges are skipped
  Index boundary_edges = 0;        // in exactly one triangle
  Index non_manifold_edges = 0;    // in more than two triangles
  // Vertices whose triangles do not form a single fan or ring through shared edges (two
  // cones touching at a point), among vertices whose edges are all manifold.
  Index non_manifold_vertices = 0;
  // Edges that two triangles traverse in the same direction (a flipped neighbour).
  Index misoriented_edges = 0;
  // Every edge in exactly two triangles, every vertex a single ring, no degenerate
  // triangle. True for an empty mesh.
  bool closed_manifold = false;
  // No directed edge is used by two triangles: each edge shared by two triangles is
  // traversed once in each direction. Together with closed_manifold: every directed edge
  // once, with its reverse once.
  bool consistently_oriented = false;
  Index euler_characteristic = 0;  // vertices - edges + triangles
  // (components) ordered by their first triangle
  std::vector<MeshComponent> components;
  Real area = 0;    // sum over components
  Real volume = 0;  // sum over components
};

// Analyses the connectivity and geometry of `mesh` (normals are not read). Throws
// std::invalid_argument when a triangle names a vertex that does not exist.
MeshAnalysis analyse_mesh(const TriangleMesh& mesh);

}  // namespace sphcut
