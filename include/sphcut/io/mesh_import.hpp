#pragma once
// Closed triangle meshes read from files, for bodies and clamp regions made from meshes
// (docs/shapes.md): STL (ASCII and binary; a small reader, Debian packages none), Wavefront
// OBJ (through Debian's tinyobjloader) and PLY (ASCII and binary, either byte order; a small
// reader). Polygons with more than three corners are split into fans. Vertices that STL
// repeats per triangle are merged when they are bit-identical, so that the edges of
// neighbouring triangles match. Unit outward-looking vertex normals (area-weighted) are
// computed, so the result can be written back with write_mesh_file.
#include <filesystem>
#include <string>
#include <string_view>

#include "sphcut/core/types.hpp"
#include "sphcut/surface/triangle_mesh.hpp"

namespace sphcut {

enum class MeshFileFormat { Stl, Obj, Ply };

// The format named by a file's extension (".stl", ".obj", ".ply", any letter case);
// anything else throws std::invalid_argument naming the file and the choices.
MeshFileFormat mesh_file_format(const std::filesystem::path& file);

// Each throws std::invalid_argument with a message that starts with `name` and says what is
// wrong and where (the line, the byte or the element): a truncated or malformed file, a
// vertex that is not finite, a face index outside the vertices, or a count too large for
// the file. A file with no triangles is not an error here (the body sampler refuses it).
TriangleMesh parse_stl(std::string_view bytes, const std::string& name = "STL");
TriangleMesh parse_obj(std::string_view text, const std::string& name = "OBJ");
TriangleMesh parse_ply(std::string_view bytes, const std::string& name = "PLY");
TriangleMesh parse_mesh(std::string_view bytes, MeshFileFormat format, const std::string& name);

// Reads the file (its format from the extension). A file that cannot be read throws
// std::runtime_error naming it; bad contents throw std::invalid_argument as above.
TriangleMesh read_mesh_file(const std::filesystem::path& file);

// Placement of an imported mesh in the scene: x' = R (scale * x) + translate, with
// R = Rz Ry Rx from rotate_degrees (rotation about x first, then y, then z).
struct MeshPlacement {
  Real scale = 1;
  Vec3 rotate_degrees = Vec3::Zero();
  Vec3 translate = Vec3::Zero();
};

// The placed mesh; normals rotated with it. Throws std::invalid_argument for a scale that
// is not finite and > 0 or a rotation or translation that is not finite.
TriangleMesh place_mesh(const TriangleMesh& mesh, const MeshPlacement& placement);

// Area-weighted unit vertex normals (zero for a vertex of degenerate triangles only).
void compute_vertex_normals(TriangleMesh& mesh);

}  // namespace sphcut
