// Wavefront OBJ through Debian's tinyobjloader (double precision build). Materials are not
// read; polygons are triangulated by tinyobjloader (fans), points and lines are ignored.
#include <tiny_obj_loader.h>

#include <string>

#include "mesh_reading.hpp"
#include "sphcut/io/mesh_import.hpp"

namespace sphcut {

TriangleMesh parse_obj(std::string_view text, const std::string& name) {
  tinyobj::ObjReaderConfig config;
  config.triangulate = true;
  config.vertex_color = false;
  config.mtl_search_path = "";
  tinyobj::ObjReader reader;
  // An empty material text: "mtllib" lines find nothing, which is only a warning.
  if (!reader.ParseFromString(std::string(text), std::string(), config)) {
    std::string error = reader.Error();
    while (!error.empty() && (error.back() == '\n' || error.back() == '\r')) error.pop_back();
    mesh_reading::fail(name, error.empty() ? std::string("not a readable OBJ file") : error);
  }
  const tinyobj::attrib_t& attrib = reader.GetAttrib();
  TriangleMesh mesh;
  const std::size_t vertex_count = attrib.vertices.size() / 3;
  mesh.vertices.reserve(vertex_count);
  for (std::size_t v = 0; v < vertex_count; ++v)
    mesh.vertices.emplace_back(attrib.vertices[3 * v], attrib.vertices[3 * v + 1],
                               attrib.vertices[3 * v + 2]);
  for (const tinyobj::shape_t& shape : reader.GetShapes()) {
    const std::vector<tinyobj::index_t>& indices = shape.mesh.indices;
    std::size_t offset = 0;
    for (std::size_t f = 0; f < shape.mesh.num_face_vertices.size(); ++f) {
      const std::size_t corners = shape.mesh.num_face_vertices[f];
      if (offset + corners > indices.size())
        mesh_reading::fail(name, "shape \"" + shape.name + "\" face " + std::to_string(f) +
                                     " has more corners than indices");
      std::array<Index, 3> tri{};
      for (std::size_t c = 0; c < corners; ++c) {
        const int v = indices[offset + c].vertex_index;
        if (v < 0 || static_cast<std::size_t>(v) >= vertex_count)
          mesh_reading::fail(name, "shape \"" + shape.name + "\" face " + std::to_string(f) +
                                       ": vertex index " + std::to_string(v + 1) +
                                       " is not one of the " + std::to_string(vertex_count) +
                                       " vertices (1-based)");
        if (c < 3) tri[c] = v;
      }
      if (corners == 3) mesh.triangles.push_back(tri);
      offset += corners;
    }
  }
  mesh_reading::check_finite(mesh, name);
  compute_vertex_normals(mesh);
  return mesh;
}

}  // namespace sphcut
