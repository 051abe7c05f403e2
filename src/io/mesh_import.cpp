#include "sphcut/io/mesh_import.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include "mesh_reading.hpp"

namespace sphcut {

namespace mesh_reading {
void check_finite(const TriangleMesh& mesh, const std::string& name) {
  for (std::size_t v = 0; v < mesh.vertices.size(); ++v)
    if (!mesh.vertices[v].allFinite())
      fail(name, "vertex " + std::to_string(v) + " has a coordinate that is not finite");
}
}  // namespace mesh_reading

MeshFileFormat mesh_file_format(const std::filesystem::path& file) {
  std::string ext = file.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (ext == ".stl") return MeshFileFormat::Stl;
  if (ext == ".obj") return MeshFileFormat::Obj;
  if (ext == ".ply") return MeshFileFormat::Ply;
  throw std::invalid_argument(file.string() + ": unknown mesh extension \"" +
                              file.extension().string() + "\" (expected .stl, .obj or .ply)");
}

TriangleMesh parse_mesh(std::string_view bytes, MeshFileFormat format, const std::string& name) {
  switch (format) {
    case MeshFileFormat::Stl:
      return parse_stl(bytes, name);
    case MeshFileFormat::Obj:
      return parse_obj(bytes, name);
    case MeshFileFormat::Ply:
      return parse_ply(bytes, name);
  }
  throw std::invalid_argument(name + ": unknown mesh format");
}

TriangleMesh read_mesh_file(const std::filesystem::path& file) {
  const MeshFileFormat format = mesh_file_format(file);
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error(file.string() + ": cannot open the mesh file");
  std::ostringstream bytes;
  bytes << in.rdbuf();
  if (in.bad()) throw std::runtime_error(file.string() + ": cannot read the mesh file");
  return parse_mesh(bytes.str(), format, file.string());
}

TriangleMesh place_mesh(const TriangleMesh& mesh, const MeshPlacement& p) {
  if (!std::isfinite(p.scale) || p.scale <= 0)
    throw std::invalid_argument("scale = " + std::to_string(p.scale) + ": must be finite and > 0");
  if (!p.rotate_degrees.allFinite()) throw std::invalid_argument("rotate_degrees: must be finite");
  if (!p.translate.allFinite()) throw std::invalid_argument("translate: must be finite");
  const Vec3 r = p.rotate_degrees * (std::numbers::pi / 180.0);
  const Mat3 rotation =
      (Eigen::AngleAxis<Real>(r.z(), Vec3::UnitZ()) * Eigen::AngleAxis<Real>(r.y(), Vec3::UnitY()) *
       Eigen::AngleAxis<Real>(r.x(), Vec3::UnitX()))
          .toRotationMatrix();
  TriangleMesh out = mesh;
  for (Vec3& v : out.vertices) v = rotation * (p.scale * v) + p.translate;
  for (Vec3& n : out.normals) n = rotation * n;
  return out;
}

void compute_vertex_normals(TriangleMesh& mesh) {
  mesh.normals.assign(mesh.vertices.size(), Vec3::Zero());
  for (const auto& t : mesh.triangles) {
    const Vec3& a = mesh.vertices[static_cast<std::size_t>(t[0])];
    const Vec3 n = (mesh.vertices[static_cast<std::size_t>(t[1])] - a)
                       .cross(mesh.vertices[static_cast<std::size_t>(t[2])] - a);
    for (Index v : t) mesh.normals[static_cast<std::size_t>(v)] += n;  // |n| = 2 area
  }
  for (Vec3& n : mesh.normals) {
    const Real length = n.norm();
    n = length > 0 && std::isfinite(length) ? Vec3(n / length) : Vec3::Zero();
  }
}

}  // namespace sphcut
