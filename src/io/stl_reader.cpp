// STL, ASCII and binary (no Debian package reads it; the format is small).
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>

#include "mesh_reading.hpp"
#include "number_text.hpp"
#include "sphcut/io/mesh_import.hpp"

namespace sphcut {
namespace {

using mesh_reading::fail;

float read_float(const char* p) {
  // Little-endian on the file; std::memcpy then byte order fix-up on big-endian hosts.
  unsigned char b[4];
  std::memcpy(b, p, 4);
  const std::uint32_t bits =
      static_cast<std::uint32_t>(b[0]) | (static_cast<std::uint32_t>(b[1]) << 8) |
      (static_cast<std::uint32_t>(b[2]) << 16) | (static_cast<std::uint32_t>(b[3]) << 24);
  float f;
  std::memcpy(&f, &bits, 4);
  return f;
}

std::uint32_t read_u32(const char* p) {
  unsigned char b[4];
  std::memcpy(b, p, 4);
  return static_cast<std::uint32_t>(b[0]) | (static_cast<std::uint32_t>(b[1]) << 8) |
         (static_cast<std::uint32_t>(b[2]) << 16) | (static_cast<std::uint32_t>(b[3]) << 24);
}

// 80-byte header, uint32 triangle count, then per triangle 12 floats (normal, three
// corners) and a uint16 attribute.
TriangleMesh parse_binary(std::string_view bytes, const std::string& name) {
  const std::uint64_t count = read_u32(bytes.data() + 80);
  TriangleMesh mesh;
  mesh_reading::VertexMerger merger(mesh);
  mesh.triangles.reserve(static_cast<std::size_t>(count));
  for (std::uint64_t t = 0; t < count; ++t) {
    const char* p = bytes.data() + 84 + 50 * t + 12;  // corners after the normal
    std::array<Index, 3> tri{};
    for (int c = 0; c < 3; ++c) {
      Vec3 v;
      for (int a = 0; a < 3; ++a) v[a] = static_cast<Real>(read_float(p + 12 * c + 4 * a));
      if (!v.allFinite())
        fail(name, "binary triangle " + std::to_string(t) + " has a corner that is not finite");
      tri[static_cast<std::size_t>(c)] = merger.add(v);
    }
    mesh.triangles.push_back(tri);
  }
  return mesh;
}

TriangleMesh parse_ascii(std::string_view text, const std::string& name) {
  mesh_reading::Tokens tokens(text);
  TriangleMesh mesh;
  mesh_reading::VertexMerger merger(mesh);
  auto where = [&] { return "line " + std::to_string(tokens.line()); };
  auto expect = [&](std::string_view word) {
    const std::string_view t = tokens.next();
    if (t != word)
      fail(name, where() + ": expected \"" + std::string(word) + "\", found \"" +
                     std::string(t.substr(0, 40)) + "\"");
  };
  expect("solid");
  tokens.skip_line();  // the solid's name
  for (;;) {
    const std::string_view t = tokens.next();
    if (t == "endsolid") break;
    if (t.empty()) fail(name, where() + ": the file ends before \"endsolid\"");
    if (t != "facet")
      fail(name, where() + ": expected \"facet\" or \"endsolid\", found \"" +
                     std::string(t.substr(0, 40)) + "\"");
    tokens.skip_line();  // "normal nx ny nz": recomputed from the corners
    expect("outer");
    expect("loop");
    std::array<Index, 3> tri{};
    for (int c = 0; c < 3; ++c) {
      expect("vertex");
      Vec3 v;
      for (int a = 0; a < 3; ++a) {
        const std::string_view number = tokens.next(true);
        double value = 0;
        if (!number_text::parse(number, value) || !std::isfinite(value))
          fail(name, where() + ": vertex coordinate \"" + std::string(number.substr(0, 40)) +
                         "\" is not a finite number");
        v[a] = value;
      }
      tri[static_cast<std::size_t>(c)] = merger.add(v);
    }
    const std::string_view end = tokens.next();
    if (end == "vertex")
      fail(name, where() + ": a facet with more than three vertices (STL facets are triangles)");
    if (end != "endloop")
      fail(name,
           where() + ": expected \"endloop\", found \"" + std::string(end.substr(0, 40)) + "\"");
    expect("endfacet");
    mesh.triangles.push_back(tri);
  }
  return mesh;
}

}  // namespace

TriangleMesh parse_stl(std::string_view bytes, const std::string& name) {
  // Binary files may start with "solid" too; their size decides.
  if (bytes.size() >= 84) {
    const std::uint64_t count = read_u32(bytes.data() + 80);
    if (84 + 50 * count == bytes.size()) {
      TriangleMesh mesh = parse_binary(bytes, name);
      compute_vertex_normals(mesh);
      return mesh;
    }
  }
  std::size_t start = 0;
  while (start < bytes.size() && (bytes[start] == ' ' || bytes[start] == '\t' ||
                                  bytes[start] == '\r' || bytes[start] == '\n'))
    ++start;
  if (bytes.substr(start, 5) != "solid") {
    if (bytes.size() < 84)
      fail(name, std::to_string(bytes.size()) +
                     " bytes: too short for binary STL (84-byte header) and not ASCII STL (no "
                     "\"solid\" at the start)");
    const std::uint64_t count = read_u32(bytes.data() + 80);
    fail(name, "binary STL header says " + std::to_string(count) + " triangles, which need " +
                   std::to_string(84 + 50 * count) + " bytes, but the file has " +
                   std::to_string(bytes.size()) + " (truncated or not STL)");
  }
  TriangleMesh mesh = parse_ascii(bytes, name);
  compute_vertex_normals(mesh);
  return mesh;
}

}  // namespace sphcut
