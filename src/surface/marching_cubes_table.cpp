#include "marching_cubes_table.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <limits>
#include <stdexcept>
#include <vector>

namespace sphcut::detail {
namespace {

using Point = Eigen::Vector3d;

Point corner_position(int c) { return Point(c & 1, (c >> 1) & 1, (c >> 2) & 1); }

Point edge_midpoint(int e) {
  const CubeEdge edge = cube_edge(e);
  return 0.5 * (corner_position(edge.start) + corner_position(edge.end));
}

int edge_between(int a, int b) {
  for (int e = 0; e < cube_edge_count; ++e) {
    const CubeEdge edge = cube_edge(e);
    if ((edge.start == a && edge.end == b) || (edge.start == b && edge.end == a)) return e;
  }
  throw std::logic_error("marching cubes table: corners are not adjacent");
}

// The corner two edges share, or -1.
int shared_corner(int a, int b) {
  const CubeEdge ea = cube_edge(a), eb = cube_edge(b);
  for (int c : {ea.start, ea.end})
    if (c == eb.start || c == eb.end) return c;
  return -1;
}

struct Face {
  Point outward_normal;
  std::array<int, 4> corners;  // cyclic order around the face
};

std::array<Face, 6> cube_faces() {
  std::array<Face, 6> faces{};
  for (int axis = 0; axis < 3; ++axis) {
    const int u = (axis + 1) % 3, v = (axis + 2) % 3;
    for (int side = 0; side < 2; ++side) {
      Face& face = faces[static_cast<std::size_t>(2 * axis + side)];
      face.outward_normal = Point::Zero();
      face.outward_normal[axis] = side == 0 ? -1 : 1;
      const int uv[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
      for (int m = 0; m < 4; ++m)
        face.corners[static_cast<std::size_t>(m)] =
            (side << axis) | (uv[m][0] << u) | (uv[m][1] << v);
    }
  }
  return faces;
}

// Whether two cell edges lie on a common face of the cell.
bool cofacial(int a, int b, const std::array<Face, 6>& faces) {
  for (const Face& face : faces) {
    bool has_a = false, has_b = false;
    for (int m = 0; m < 4; ++m) {
      const int e = edge_between(face.corners[static_cast<std::size_t>(m)],
                                 face.corners[static_cast<std::size_t>((m + 1) % 4)]);
      has_a = has_a || e == a;
      has_b = has_b || e == b;
    }
    if (has_a && has_b) return true;
  }
  return false;
}

// Triangulates the closed loop of edges `loop` (in its orientation) without any diagonal
// between two edges of a common face: such a diagonal could also be made by the cell on
// the other side of that face, and the edge would then have four triangles. Among the
// allowed triangulations the one with the shortest diagonals (at edge midpoints).
void triangulate_loop(const std::vector<int>& loop, const std::array<Face, 6>& faces,
                      MarchingCubesCase& out) {
  const int n = static_cast<int>(loop.size());
  const double forbidden = std::numeric_limits<double>::infinity();
  auto diagonal_cost = [&](int a, int b) {
    if (b == a + 1 || (a == 0 && b == n - 1)) return 0.0;  // a side of the loop
    const int ea = loop[static_cast<std::size_t>(a)], eb = loop[static_cast<std::size_t>(b)];
    if (cofacial(ea, eb, faces)) return forbidden;
    return (edge_midpoint(ea) - edge_midpoint(eb)).norm();
  };
  // cost[a][b], split[a][b]: best triangulation of the sub-polygon a..b (a < b).
  std::vector<std::vector<double>> cost(static_cast<std::size_t>(n),
                                        std::vector<double>(static_cast<std::size_t>(n), 0.0));
  std::vector<std::vector<int>> split(static_cast<std::size_t>(n),
                                      std::vector<int>(static_cast<std::size_t>(n), -1));
  for (int length = 2; length < n; ++length) {
    for (int a = 0; a + length < n; ++a) {
      const int b = a + length;
      double best = forbidden;
      for (int k = a + 1; k < b; ++k) {
        const double c = cost[static_cast<std::size_t>(a)][static_cast<std::size_t>(k)] +
                         cost[static_cast<std::size_t>(k)][static_cast<std::size_t>(b)] +
                         diagonal_cost(a, k) + diagonal_cost(k, b);
        if (c < best) {
          best = c;
          split[static_cast<std::size_t>(a)][static_cast<std::size_t>(b)] = k;
        }
      }
      cost[static_cast<std::size_t>(a)][static_cast<std::size_t>(b)] = best;
    }
  }
  if (!(cost[0][static_cast<std::size_t>(n - 1)] < forbidden))
    throw std::logic_error("marching cubes table: a loop has no admissible triangulation");
  std::vector<std::pair<int, int>> pending{{0, n - 1}};
  while (!pending.empty()) {
    const auto [a, b] = pending.back();
    pending.pop_back();
    if (b - a < 2) continue;
    const int k = split[static_cast<std::size_t>(a)][static_cast<std::size_t>(b)];
    if (out.triangle_count >= max_case_triangles)
      throw std::logic_error("marching cubes table: too many triangles");
    // a < k < b keeps the loop's orientation.
    out.triangles[out.triangle_count++] = {
        static_cast<std::uint8_t>(loop[static_cast<std::size_t>(a)]),
        static_cast<std::uint8_t>(loop[static_cast<std::size_t>(k)]),
        static_cast<std::uint8_t>(loop[static_cast<std::size_t>(b)])};
    pending.push_back({k, b});
    pending.push_back({a, k});
  }
}

MarchingCubesCase build_case(int case_index, const std::array<Face, 6>& faces) {
  auto inside = [case_index](int c) { return ((case_index >> c) & 1) != 0; };
  std::array<int, cube_edge_count> next;  // the segment leaving each crossing edge, or -1
  next.fill(-1);
  auto add_segment = [&](const Face& face, int a, int b) {
    // Orient the segment a -> b so that, seen from outside the cell, the inside region of
    // the face is on its left: then N x (b - a) points to the outside region and the
    // loops come out counter-clockwise seen from outside the surface.
    const Point pa = edge_midpoint(a), pb = edge_midpoint(b);
    const int shared = shared_corner(a, b);
    const int reference = shared >= 0 ? shared : cube_edge(a).start;
    const double side =
        face.outward_normal.cross(pb - pa).dot(corner_position(reference) - 0.5 * (pa + pb));
    const bool a_first = inside(reference) ? side < 0 : side > 0;
    const int from = a_first ? a : b, to = a_first ? b : a;
    if (next[static_cast<std::size_t>(from)] != -1)
      throw std::logic_error("marching cubes table: an edge starts two segments");
    next[static_cast<std::size_t>(from)] = to;
  };
  for (const Face& face : faces) {
    std::array<int, 4> crossing{};  // edge from corner m to m + 1, or -1
    int crossings = 0;
    for (int m = 0; m < 4; ++m) {
      const int a = face.corners[static_cast<std::size_t>(m)];
      const int b = face.corners[static_cast<std::size_t>((m + 1) % 4)];
      crossing[static_cast<std::size_t>(m)] = inside(a) != inside(b) ? edge_between(a, b) : -1;
      crossings += inside(a) != inside(b) ? 1 : 0;
    }
    if (crossings == 2) {
      int first = -1, second = -1;
      for (int e : crossing)
        if (e >= 0) (first < 0 ? first : second) = e;
      add_segment(face, first, second);
    } else if (crossings == 4) {
      // Ambiguous face: the rule separates the inside corners, cutting each off with its
      // own segment. It reads only this face's corners, so both cells sharing the face
      // draw the same segments.
      for (int m = 0; m < 4; ++m) {
        if (!inside(face.corners[static_cast<std::size_t>(m)])) continue;
        add_segment(face, crossing[static_cast<std::size_t>((m + 3) % 4)],
                    crossing[static_cast<std::size_t>(m)]);
      }
    }
  }
  MarchingCubesCase out;
  std::array<bool, cube_edge_count> visited{};
  for (int start = 0; start < cube_edge_count; ++start) {
    if (next[static_cast<std::size_t>(start)] < 0 || visited[static_cast<std::size_t>(start)])
      continue;
    std::vector<int> loop;
    for (int e = start; !visited[static_cast<std::size_t>(e)];
         e = next[static_cast<std::size_t>(e)]) {
      visited[static_cast<std::size_t>(e)] = true;
      loop.push_back(e);
      if (next[static_cast<std::size_t>(e)] < 0)
        throw std::logic_error("marching cubes table: an open loop");
    }
    if (loop.front() != next[static_cast<std::size_t>(loop.back())])
      throw std::logic_error("marching cubes table: a loop does not close");
    triangulate_loop(loop, faces, out);
  }
  return out;
}

}  // namespace

const std::array<MarchingCubesCase, 256>& marching_cubes_cases() {
  static const std::array<MarchingCubesCase, 256> cases = [] {
    const std::array<Face, 6> faces = cube_faces();
    std::array<MarchingCubesCase, 256> table{};
    for (int c = 0; c < 256; ++c) table[static_cast<std::size_t>(c)] = build_case(c, faces);
    return table;
  }();
  return cases;
}

}  // namespace sphcut::detail
