#pragma once
// The organ surface as a file for other tools: Wavefront OBJ (text, exact), PLY (binary,
// compact; MeshLab, Blender) or VTK XML polydata (.vtp, ParaView).
#include <filesystem>
#include <string>
#include <string_view>

#include "sphcut/surface/triangle_mesh.hpp"

namespace sphcut {

enum class MeshFormat { Obj, Ply, Vtp };

// "obj", "ply" or "vtp" (exactly, lower case); anything else throws std::invalid_argument
// naming the value and the choices.
MeshFormat parse_mesh_format(std::string_view name);

// The file name extension with its dot, as std::filesystem::path::extension() gives it:
// ".obj", ".ply", ".vtp".
std::string_view extension(MeshFormat format);

// The complete file contents (binary for PLY).
//  - OBJ: a "#" header line, "v x y z" per vertex, "vn nx ny nz" per vertex, then
//    "f a//a b//b c//c" per triangle (1-based). Doubles in the shortest form that parses
//    back to the identical value; locale-independent.
//  - PLY: binary_little_endian 1.0 (on any host); element vertex with float x y z nx ny nz
//    (the values rounded to float), element face with "property list uchar int
//    vertex_indices".
//  - VTP: Points (Float64 x3), point data "Normals" (Float64 x3, the active normals), one
//    triangle per polygon in Polys (Int32 connectivity and offsets); ASCII.
// An empty mesh gives a valid file with no vertices and no triangles.
// Throws std::invalid_argument naming the triangle or vertex and the value if a triangle
// index is outside [0, vertices), normals.size() != vertices.size(), a vertex or normal is
// not finite, or (PLY only) a value does not fit a float.
std::string mesh_file_contents(const TriangleMesh& mesh, MeshFormat format);

// mesh_file_contents written atomically (write_file_atomically): the file is complete or
// not there (nor changed). An invalid mesh throws std::invalid_argument naming the file
// before anything is written; a file that cannot be written throws std::runtime_error
// naming it (the directory must exist).
void write_mesh_file(const std::filesystem::path& file, const TriangleMesh& mesh,
                     MeshFormat format);

}  // namespace sphcut
