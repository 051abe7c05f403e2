#include "sphcut/io/mesh_files.hpp"

#include <bit>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <string_view>

#include "number_text.hpp"
#include "sphcut/io/atomic_file.hpp"

namespace sphcut {
namespace {

using number_text::append;
using number_text::append_tuple;

std::string number(double value) {
  std::string out;
  append(out, value);
  return out;
}

// Only reachable through a cast of an integer that names no enumerator.
[[noreturn]] void unknown(MeshFormat format) {
  throw std::invalid_argument("unknown MeshFormat " + std::to_string(static_cast<int>(format)));
}

std::string_view name(MeshFormat format) {
  switch (format) {
    case MeshFormat::Obj:
      return "obj";
    case MeshFormat::Ply:
      return "ply";
    case MeshFormat::Vtp:
      return "vtp";
  }
  unknown(format);
}

[[noreturn]] void invalid(const std::string& what) {
  throw std::invalid_argument("invalid triangle mesh: " + what);
}

void check_vector(const Vec3& v, Index vertex, const char* what, bool must_fit_float) {
  constexpr const char* axes[] = {"x", "y", "z"};
  for (int axis = 0; axis < 3; ++axis) {
    const double value = v[axis];
    if (!std::isfinite(value))
      invalid(std::string(what) + " of vertex " + std::to_string(vertex) + " has " + axes[axis] +
              " = " + number(value) + ", not finite");
    // Casting a double beyond the float range is undefined behaviour, and would be inf.
    if (must_fit_float && std::fabs(value) > static_cast<double>(std::numeric_limits<float>::max()))
      invalid(std::string(what) + " of vertex " + std::to_string(vertex) + " has " + axes[axis] +
              " = " + number(value) + ", beyond the range of a PLY float");
  }
}

// Everything is checked before any text is made, so a refused mesh writes nothing.
void validate(const TriangleMesh& mesh, MeshFormat format) {
  const std::size_t n = mesh.vertices.size();
  if (mesh.normals.size() != n)
    invalid(std::to_string(n) + " vertices but " + std::to_string(mesh.normals.size()) +
            " normals (one per vertex expected)");
  // Index is int32, so a larger mesh could not be indexed (nor fit OBJ/PLY/VTP's int32).
  if (n > static_cast<std::size_t>(std::numeric_limits<Index>::max()))
    invalid(std::to_string(n) + " vertices, more than Index can address");
  // VTP offsets are Int32, so 3 * triangles must fit; checked for every format so that
  // all three accept the same meshes.
  if (mesh.triangles.size() >
      static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max() / 3))
    invalid(std::to_string(mesh.triangles.size()) + " triangles, too many for Int32 offsets");
  const bool ply = format == MeshFormat::Ply;
  for (std::size_t v = 0; v < n; ++v) {
    check_vector(mesh.vertices[v], static_cast<Index>(v), "position", ply);
    check_vector(mesh.normals[v], static_cast<Index>(v), "normal", ply);
  }
  const auto count = static_cast<Index>(n);
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
    for (const Index i : mesh.triangles[t])
      if (i < 0 || i >= count)
        invalid("triangle " + std::to_string(t) + " has vertex index " + std::to_string(i) +
                ", outside [0, " + std::to_string(n) + ")");
}

std::string obj_contents(const TriangleMesh& mesh) {
  const std::size_t n = mesh.vertices.size();
  std::string out;
  // Two lines of three doubles (<= 24 characters each) per vertex, three indices per face.
  out.reserve(n * 160 + mesh.triangles.size() * 72 + 128);
  out += "# sphcut triangle mesh: ";
  append(out, static_cast<long long>(n));
  out += " vertices, ";
  append(out, static_cast<long long>(mesh.triangles.size()));
  out += " triangles, counter-clockwise seen from outside\n";
  for (const Vec3& v : mesh.vertices) {
    out += "v ";
    append_tuple(out, v);
  }
  for (const Vec3& normal : mesh.normals) {
    out += "vn ";
    append_tuple(out, normal);
  }
  for (const auto& triangle : mesh.triangles) {
    out += 'f';
    for (const Index i : triangle) {
      // OBJ indices are 1-based; normal k belongs to vertex k.
      const long long one_based = static_cast<long long>(i) + 1;
      out += ' ';
      append(out, one_based);
      out += "//";
      append(out, one_based);
    }
    out += '\n';
  }
  return out;
}

// Little-endian by construction (shifts, not memcpy), so the bytes are the same on any host.
char* put_le32(char* out, std::uint32_t bits) {
  for (int byte = 0; byte < 4; ++byte)
    *out++ = static_cast<char>(static_cast<unsigned char>((bits >> (8 * byte)) & 0xffu));
  return out;
}

char* put_float(char* out, double value) {
  return put_le32(out, std::bit_cast<std::uint32_t>(static_cast<float>(value)));
}

std::string ply_contents(const TriangleMesh& mesh) {
  const std::size_t n = mesh.vertices.size();
  const std::size_t m = mesh.triangles.size();
  std::string out =
      "ply\n"
      "format binary_little_endian 1.0\n"
      "comment sphcut triangle mesh, counter-clockwise seen from outside\n"
      "element vertex ";
  append(out, static_cast<long long>(n));
  // Normals as nx ny nz beside the position: the names MeshLab and Blender read.
  out +=
      "\nproperty float x\nproperty float y\nproperty float z\n"
      "property float nx\nproperty float ny\nproperty float nz\n"
      "element face ";
  append(out, static_cast<long long>(m));
  out += "\nproperty list uchar int vertex_indices\nend_header\n";

  constexpr std::size_t vertex_bytes = 6 * 4;
  constexpr std::size_t face_bytes = 1 + 3 * 4;
  const std::size_t header_bytes = out.size();
  out.resize(header_bytes + n * vertex_bytes + m * face_bytes);
  char* p = out.data() + header_bytes;
  for (std::size_t v = 0; v < n; ++v) {
    for (int axis = 0; axis < 3; ++axis) p = put_float(p, mesh.vertices[v][axis]);
    for (int axis = 0; axis < 3; ++axis) p = put_float(p, mesh.normals[v][axis]);
  }
  for (const auto& triangle : mesh.triangles) {
    *p++ = static_cast<char>(3);
    // int32 -> uint32 is modular, so this is the two's complement bit pattern.
    for (const Index i : triangle) p = put_le32(p, static_cast<std::uint32_t>(i));
  }
  return out;
}

void open_array(std::string& out, std::string_view type, std::string_view array_name,
                int components) {
  out += "        <DataArray type=\"";
  out += type;
  out += "\" Name=\"";
  out += array_name;
  out += "\" NumberOfComponents=\"";
  append(out, static_cast<long long>(components));
  out += "\" format=\"ascii\">\n";
}

void close_array(std::string& out) { out += "        </DataArray>\n"; }

std::string vtp_contents(const TriangleMesh& mesh) {
  const std::size_t n = mesh.vertices.size();
  const std::size_t m = mesh.triangles.size();
  std::string out;
  out.reserve(n * 160 + m * 48 + 1024);
  out +=
      "<?xml version=\"1.0\"?>\n"
      "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\">\n"
      "  <PolyData>\n    <Piece NumberOfPoints=\"";
  append(out, static_cast<long long>(n));
  out += "\" NumberOfVerts=\"0\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"";
  append(out, static_cast<long long>(m));
  out += "\">\n";

  // Normals="Normals" makes them the active normals, which ParaView's shading uses.
  out += "      <PointData Normals=\"Normals\">\n";
  open_array(out, "Float64", "Normals", 3);
  for (const Vec3& normal : mesh.normals) append_tuple(out, normal);
  close_array(out);
  out += "      </PointData>\n";

  out += "      <Points>\n";
  open_array(out, "Float64", "Points", 3);
  for (const Vec3& v : mesh.vertices) append_tuple(out, v);
  close_array(out);
  out += "      </Points>\n";

  out += "      <Polys>\n";
  out += "        <DataArray type=\"Int32\" Name=\"connectivity\" format=\"ascii\">\n";
  for (const auto& triangle : mesh.triangles) {
    append(out, static_cast<long long>(triangle[0]));
    out += ' ';
    append(out, static_cast<long long>(triangle[1]));
    out += ' ';
    append(out, static_cast<long long>(triangle[2]));
    out += '\n';
  }
  close_array(out);
  out += "        <DataArray type=\"Int32\" Name=\"offsets\" format=\"ascii\">\n";
  for (std::size_t t = 1; t <= m; ++t) {
    append(out, static_cast<long long>(3 * t));
    out += '\n';
  }
  close_array(out);
  out += "      </Polys>\n    </Piece>\n  </PolyData>\n</VTKFile>\n";
  return out;
}

}  // namespace

MeshFormat parse_mesh_format(std::string_view text) {
  for (const MeshFormat format : {MeshFormat::Obj, MeshFormat::Ply, MeshFormat::Vtp})
    if (text == name(format)) return format;
  throw std::invalid_argument("unknown mesh format '" + std::string(text) +
                              "' (choices: obj, ply, vtp)");
}

std::string_view extension(MeshFormat format) {
  switch (format) {
    case MeshFormat::Obj:
      return ".obj";
    case MeshFormat::Ply:
      return ".ply";
    case MeshFormat::Vtp:
      return ".vtp";
  }
  unknown(format);
}

std::string mesh_file_contents(const TriangleMesh& mesh, MeshFormat format) {
  validate(mesh, format);
  switch (format) {
    case MeshFormat::Obj:
      return obj_contents(mesh);
    case MeshFormat::Ply:
      return ply_contents(mesh);
    case MeshFormat::Vtp:
      return vtp_contents(mesh);
  }
  unknown(format);
}

void write_mesh_file(const std::filesystem::path& file, const TriangleMesh& mesh,
                     MeshFormat format) {
  std::string contents;
  try {
    contents = mesh_file_contents(mesh, format);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument("cannot write '" + file.string() + "': " + e.what());
  }
  write_file_atomically(file, contents);
}

}  // namespace sphcut
