#pragma once
// Meshes the shape and io tests share: a closed UV sphere and the STL forms of a mesh.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <numbers>
#include <string>

#include "sphcut/surface/triangle_mesh.hpp"

namespace sphcut::test_meshes {

// A closed, outward-wound UV sphere: `rings` latitude bands, `segments` longitudes.
inline TriangleMesh uv_sphere(Real radius, const Vec3& centre, int segments = 48, int rings = 24) {
  TriangleMesh m;
  m.vertices.push_back(centre + Vec3(0, 0, -radius));  // south pole: 0
  for (int r = 1; r < rings; ++r) {
    const Real theta = std::numbers::pi * (1.0 - static_cast<Real>(r) / rings);  // from south
    for (int s = 0; s < segments; ++s) {
      const Real phi = 2 * std::numbers::pi * s / segments;
      m.vertices.push_back(centre + radius * Vec3(std::sin(theta) * std::cos(phi),
                                                  std::sin(theta) * std::sin(phi),
                                                  std::cos(theta)));
    }
  }
  m.vertices.push_back(centre + Vec3(0, 0, radius));  // north pole
  const auto ring = [&](int r, int s) { return 1 + (r - 1) * segments + (s % segments); };
  const Index north = static_cast<Index>(m.vertices.size()) - 1;
  for (int s = 0; s < segments; ++s) m.triangles.push_back({0, ring(1, s + 1), ring(1, s)});
  for (int r = 1; r + 1 < rings; ++r)
    for (int s = 0; s < segments; ++s) {
      m.triangles.push_back({ring(r, s), ring(r, s + 1), ring(r + 1, s + 1)});
      m.triangles.push_back({ring(r, s), ring(r + 1, s + 1), ring(r + 1, s)});
    }
  for (int s = 0; s < segments; ++s)
    m.triangles.push_back({ring(rings - 1, s), ring(rings - 1, s + 1), north});
  m.normals.assign(m.vertices.size(), Vec3::Zero());
  for (std::size_t v = 0; v < m.vertices.size(); ++v)
    m.normals[v] = (m.vertices[v] - centre).normalized();
  return m;
}

inline std::string ascii_stl(const TriangleMesh& m) {
  std::string s = "solid test\n";
  char line[160];
  for (const auto& t : m.triangles) {
    s += "  facet normal 0 0 0\n    outer loop\n";
    for (Index v : t) {
      const Vec3& p = m.vertices[static_cast<std::size_t>(v)];
      std::snprintf(line, sizeof line, "      vertex %.17g %.17g %.17g\n", p.x(), p.y(), p.z());
      s += line;
    }
    s += "    endloop\n  endfacet\n";
  }
  return s + "endsolid test\n";
}

// Little-endian host assumed (the test machines are x86-64).
inline std::string binary_stl(const TriangleMesh& m) {
  std::string s(80, ' ');
  s.replace(0, 5, "solid");  // a binary file that starts like an ASCII one
  const auto count = static_cast<std::uint32_t>(m.triangles.size());
  s.append(reinterpret_cast<const char*>(&count), 4);
  for (const auto& t : m.triangles) {
    float f[12] = {};
    for (int c = 0; c < 3; ++c)
      for (int a = 0; a < 3; ++a)
        f[3 + 3 * c + a] = static_cast<float>(m.vertices[static_cast<std::size_t>(t[c])][a]);
    s.append(reinterpret_cast<const char*>(f), sizeof f);
    s.append(2, '\0');
  }
  return s;
}

}  // namespace sphcut::test_meshes
