#include "sphcut/surface/mesh_analysis.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cstdint>
#include <numeric>
#include <stdexcept>
#include <string>
#include <vector>

namespace sphcut {
namespace {

// Union-find with path halving; the smaller index becomes the root, so that a
// component's root is its first element.
struct DisjointSets {
  std::vector<Index> parent;
  explicit DisjointSets(Index n) : parent(static_cast<std::size_t>(n)) {
    std::iota(parent.begin(), parent.end(), Index{0});
  }
  Index find(Index a) {
    while (parent[static_cast<std::size_t>(a)] != a) {
      parent[static_cast<std::size_t>(a)] =
          parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(a)])];
      a = parent[static_cast<std::size_t>(a)];
    }
    return a;
  }
  void join(Index a, Index b) {
    a = find(a);
    b = find(b);
    if (a == b) return;
    if (b < a) std::swap(a, b);
    parent[static_cast<std::size_t>(b)] = a;
  }
};

// One side of a triangle, as the undirected edge (low, high) and whether the triangle
// runs low -> high.
struct EdgeUse {
  Index low, high;
  Index triangle;
  bool forward;
};

}  // namespace

MeshAnalysis analyse_mesh(const TriangleMesh& mesh) {
  MeshAnalysis result;
  const Index vertex_count = static_cast<Index>(mesh.vertices.size());
  const Index triangle_count = static_cast<Index>(mesh.triangles.size());
  result.triangles = triangle_count;

  std::vector<std::uint8_t> referenced(static_cast<std::size_t>(vertex_count), 0);
  std::vector<EdgeUse> uses;
  uses.reserve(3 * mesh.triangles.size());
  for (Index t = 0; t < triangle_count; ++t) {
    const auto& tri = mesh.triangles[static_cast<std::size_t>(t)];
    for (const Index v : tri) {
      if (v < 0 || v >= vertex_count)
        throw std::invalid_argument("analyse_mesh: triangle " + std::to_string(t) +
                                    " names vertex " + std::to_string(v) + " of " +
                                    std::to_string(vertex_count));
      referenced[static_cast<std::size_t>(v)] = 1;
    }
    if (tri[0] == tri[1] || tri[1] == tri[2] || tri[2] == tri[0]) ++result.degenerate_triangles;
    for (int s = 0; s < 3; ++s) {
      const Index a = tri[static_cast<std::size_t>(s)],
                  b = tri[static_cast<std::size_t>((s + 1) % 3)];
      if (a == b) continue;
      uses.push_back({std::min(a, b), std::max(a, b), t, a < b});
    }
  }
  for (const std::uint8_t r : referenced) result.vertices += r;
  result.unreferenced_vertices = vertex_count - result.vertices;

  std::sort(uses.begin(), uses.end(), [](const EdgeUse& p, const EdgeUse& q) {
    if (p.low != q.low) return p.low < q.low;
    if (p.high != q.high) return p.high < q.high;
    return p.triangle < q.triangle;
  });
  DisjointSets triangle_sets(triangle_count);
  // Whether each vertex touches a non-manifold edge (its ring is then not examined).
  std::vector<std::uint8_t> on_bad_edge(static_cast<std::size_t>(vertex_count), 0);
  for (std::size_t begin = 0; begin < uses.size();) {
    std::size_t end = begin;
    while (end < uses.size() && uses[end].low == uses[begin].low &&
           uses[end].high == uses[begin].high)
      ++end;
    const std::size_t count = end - begin;
    ++result.edges;
    if (count == 1) ++result.boundary_edges;
    if (count > 2) {
      ++result.non_manifold_edges;
      on_bad_edge[static_cast<std::size_t>(uses[begin].low)] = 1;
      on_bad_edge[static_cast<std::size_t>(uses[begin].high)] = 1;
    }
    std::size_t forward = 0;
    for (std::size_t u = begin; u < end; ++u) {
      forward += uses[u].forward ? 1 : 0;
      triangle_sets.join(uses[begin].triangle, uses[u].triangle);
    }
    if (forward > 1 || count - forward > 1) ++result.misoriented_edges;
    begin = end;
  }

  // A vertex is a manifold point when its link (the opposite sides of its triangles) is
  // connected: one ring for an interior vertex, one fan at a boundary.
  std::vector<Index> first_corner(static_cast<std::size_t>(vertex_count) + 1, 0);
  for (const auto& tri : mesh.triangles)
    for (const Index v : tri) ++first_corner[static_cast<std::size_t>(v) + 1];
  std::partial_sum(first_corner.begin(), first_corner.end(), first_corner.begin());
  std::vector<Index> corner_triangle(3 * mesh.triangles.size());
  {
    std::vector<Index> fill(first_corner.begin(), first_corner.end() - 1);
    for (Index t = 0; t < triangle_count; ++t)
      for (const Index v : mesh.triangles[static_cast<std::size_t>(t)])
        corner_triangle[static_cast<std::size_t>(fill[static_cast<std::size_t>(v)]++)] = t;
  }
  std::vector<Index> link;  // neighbour vertices of one vertex, sorted
  std::vector<Index> link_parent;
  for (Index v = 0; v < vertex_count; ++v) {
    const Index begin = first_corner[static_cast<std::size_t>(v)];
    const Index end = first_corner[static_cast<std::size_t>(v) + 1];
    if (begin == end || on_bad_edge[static_cast<std::size_t>(v)]) continue;
    link.clear();
    for (Index c = begin; c < end; ++c)
      for (const Index w :
           mesh.triangles[static_cast<std::size_t>(corner_triangle[static_cast<std::size_t>(c)])])
        if (w != v) link.push_back(w);
    std::sort(link.begin(), link.end());
    link.erase(std::unique(link.begin(), link.end()), link.end());
    link_parent.resize(link.size());
    std::iota(link_parent.begin(), link_parent.end(), Index{0});
    auto root = [&](Index a) {
      while (link_parent[static_cast<std::size_t>(a)] != a)
        a = link_parent[static_cast<std::size_t>(a)];
      return a;
    };
    auto slot = [&](Index w) {
      return static_cast<Index>(std::lower_bound(link.begin(), link.end(), w) - link.begin());
    };
    for (Index c = begin; c < end; ++c) {
      const auto& tri =
          mesh.triangles[static_cast<std::size_t>(corner_triangle[static_cast<std::size_t>(c)])];
      Index others[2];
      int n = 0;
      for (const Index w : tri)
        if (w != v && n < 2) others[n++] = w;
      if (n < 2) continue;  // degenerate triangle
      const Index a = root(slot(others[0])), b = root(slot(others[1]));
      if (a != b) link_parent[static_cast<std::size_t>(std::max(a, b))] = std::min(a, b);
    }
    Index rings = 0;
    for (Index s = 0; s < static_cast<Index>(link.size()); ++s) rings += root(s) == s ? 1 : 0;
    if (rings > 1) ++result.non_manifold_vertices;
  }

  result.closed_manifold = result.boundary_edges == 0 && result.non_manifold_edges == 0 &&
                           result.non_manifold_vertices == 0 && result.degenerate_triangles == 0;
  result.consistently_oriented = result.misoriented_edges == 0;
  result.euler_characteristic = result.vertices - result.edges + triangle_count;

  // Components in order of their first triangle (the root is the smallest index). Each
  // component's volume is taken about its first vertex rather than the origin: the same
  // value for a closed component, without the cancellation of a mesh far from the origin.
  std::vector<Index> component_of_root(static_cast<std::size_t>(triangle_count), -1);
  std::vector<Vec3> reference;  // (components)
  for (Index t = 0; t < triangle_count; ++t) {
    const auto& tri = mesh.triangles[static_cast<std::size_t>(t)];
    const Index root = triangle_sets.find(t);
    Index& component = component_of_root[static_cast<std::size_t>(root)];
    if (component < 0) {
      component = static_cast<Index>(result.components.size());
      result.components.emplace_back();
      reference.push_back(mesh.vertices[static_cast<std::size_t>(tri[0])]);
    }
    const Vec3& origin = reference[static_cast<std::size_t>(component)];
    const Vec3 a = mesh.vertices[static_cast<std::size_t>(tri[0])] - origin;
    const Vec3 b = mesh.vertices[static_cast<std::size_t>(tri[1])] - origin;
    const Vec3 c = mesh.vertices[static_cast<std::size_t>(tri[2])] - origin;
    MeshComponent& part = result.components[static_cast<std::size_t>(component)];
    ++part.triangles;
    part.area += 0.5 * (b - a).cross(c - a).norm();
    part.volume += a.dot(b.cross(c)) / 6;
  }
  for (const MeshComponent& part : result.components) {
    result.area += part.area;
    result.volume += part.volume;
  }
  return result;
}

}  // namespace sphcut
