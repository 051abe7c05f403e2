#pragma once
// The check the mesh reader fuzz targets apply to every input (fuzz/*_reader_fuzzer.cpp).
#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string_view>

#include "sphcut/io/mesh_import.hpp"

namespace sphcut::fuzz {

inline void check_mesh_input(std::string_view bytes, MeshFileFormat format) {
  TriangleMesh mesh;
  try {
    mesh = parse_mesh(bytes, format, "fuzz input");
  } catch (const std::invalid_argument&) {
    return;  // a refusal with a message is the expected outcome for bad input
  }
  const auto n = static_cast<Index>(mesh.vertices.size());
  bool ok = mesh.normals.size() == mesh.vertices.size();
  for (const Vec3& v : mesh.vertices) ok = ok && v.allFinite();
  for (const auto& t : mesh.triangles)
    for (Index v : t) ok = ok && v >= 0 && v < n;
  if (!ok) {
    std::fprintf(stderr, "mesh reader returned an inconsistent mesh\n");
    std::abort();
  }
}

}  // namespace sphcut::fuzz
