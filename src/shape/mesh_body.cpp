#include "sphcut/shape/mesh_body.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>
#include <stdexcept>

#include "sphcut/shape/winding_number.hpp"

namespace sphcut {
namespace {

[[noreturn]] void refuse(const std::string& name, const std::string& what) {
  throw std::invalid_argument(name + ": " + what);
}

void check_mesh(const TriangleMesh& mesh, const std::string& name) {
  if (mesh.triangles.empty()) refuse(name, "the mesh is empty (no triangles)");
  for (std::size_t v = 0; v < mesh.vertices.size(); ++v)
    if (!mesh.vertices[v].allFinite())
      refuse(name, "vertex " + std::to_string(v) + " is not finite");
  const auto n = static_cast<Index>(mesh.vertices.size());
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
    for (Index v : mesh.triangles[t])
      if (v < 0 || v >= n)
        refuse(name, "triangle " + std::to_string(t) + " has vertex index " + std::to_string(v) +
                         ", not one of the " + std::to_string(n) + " vertices");
}

std::string describe(const MeshDiagnosis& d) {
  std::ostringstream m;
  m << d.triangles << " triangles, " << d.boundary_edges << " boundary edges, "
    << d.nonmanifold_edges << " edges shared by more than two triangles";
  return m.str();
}

}  // namespace

MeshDiagnosis diagnose_mesh(const TriangleMesh& mesh) {
  MeshDiagnosis d;
  d.triangles = static_cast<Index>(mesh.triangles.size());
  std::map<std::pair<Index, Index>, Index> uses;
  for (const auto& t : mesh.triangles) {
    const Vec3& a = mesh.vertices[static_cast<std::size_t>(t[0])];
    const Vec3& b = mesh.vertices[static_cast<std::size_t>(t[1])];
    const Vec3& c = mesh.vertices[static_cast<std::size_t>(t[2])];
    d.signed_volume += a.dot(b.cross(c)) / 6;
    for (int k = 0; k < 3; ++k) {
      const Index u = t[static_cast<std::size_t>(k)], v = t[static_cast<std::size_t>((k + 1) % 3)];
      ++uses[{std::min(u, v), std::max(u, v)}];
    }
  }
  for (const auto& [edge, count] : uses) {
    if (count % 2 == 1) ++d.boundary_edges;
    if (count > 2) ++d.nonmanifold_edges;
  }
  return d;
}

namespace {

// The inside flags from the winding numbers `winding(mesh)` of the points.
template <typename Winding>
std::vector<std::uint8_t> flags_from(const TriangleMesh& mesh, const std::string& name,
                                     const Winding& winding) {
  check_mesh(mesh, name);
  const MeshDiagnosis d = diagnose_mesh(mesh);
  Vec3 lo = mesh.vertices.front(), hi = lo;
  for (const Vec3& v : mesh.vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  const Real box_volume = (hi - lo).prod();
  // Relative round-off of the volume sum is far below 1e-9 for any mesh we can sample.
  if (!(std::abs(d.signed_volume) > 1e-9 * box_volume))
    refuse(name, "the mesh encloses no volume (" + describe(d) +
                     "): it is flat, open or folded onto itself");
  const Real orientation = d.signed_volume > 0 ? 1.0 : -1.0;
  const std::vector<Real> w = winding();
  std::vector<std::uint8_t> inside(w.size());
  std::size_t undefined = 0;
  for (std::size_t i = 0; i < w.size(); ++i) {
    const Real v = orientation * w[i];
    inside[i] = v >= 0.5 ? 1 : 0;
    if (std::abs(v) > winding_number_tolerance && std::abs(v - 1) > winding_number_tolerance)
      ++undefined;
  }
  if (static_cast<Real>(undefined) > max_undefined_inside_fraction * static_cast<Real>(w.size())) {
    std::ostringstream m;
    m << "inside is undefined at " << undefined << " of " << w.size()
      << " lattice points (winding number farther than " << winding_number_tolerance
      << " from 0 and 1; at most " << 100 * max_undefined_inside_fraction
      << " % is tolerated): the mesh is open or self-intersecting (" << describe(d) << ")";
    refuse(name, m.str());
  }
  return inside;
}

}  // namespace

std::vector<std::uint8_t> inside_flags(const TriangleMesh& mesh, const std::vector<Vec3>& points,
                                       const std::string& name) {
  return flags_from(mesh, name, [&] { return winding_numbers(mesh, points); });
}

BoxBody sample_mesh_body(const TriangleMesh& mesh, Real spacing, const std::string& name) {
  if (!std::isfinite(spacing) || spacing <= 0) {
    std::ostringstream m;
    m << "spacing = " << spacing << ": must be finite and > 0";
    refuse(name, m.str());
  }
  check_mesh(mesh, name);
  Vec3 lo = mesh.vertices.front(), hi = lo;
  for (const auto& t : mesh.triangles)
    for (Index v : t) {
      lo = lo.cwiseMin(mesh.vertices[static_cast<std::size_t>(v)]);
      hi = hi.cwiseMax(mesh.vertices[static_cast<std::size_t>(v)]);
    }
  BoxBody body;
  body.spacing = spacing;
  for (int a = 0; a < 3; ++a) {
    // The slack keeps an extent of exactly n spacings (up to round-off) at n cells.
    const Real cells = std::ceil((hi[a] - lo[a]) / spacing * (1 - 1e-12));
    if (!(cells < 4096)) {
      std::ostringstream m;
      m << "the mesh spans " << (hi[a] - lo[a]) << " along axis " << a << ", " << cells
        << " spacings: more than 4096 lattice points per axis";
      refuse(name, m.str());
    }
    body.counts[static_cast<std::size_t>(a)] = std::max<Index>(1, static_cast<Index>(cells));
  }
  const Vec3 extent = body.extent();
  body.origin = 0.5 * (lo + hi) - 0.5 * extent;
  // The lattice's points (x fastest), culled: the same flags as inside_flags of the points.
  body.inside = flags_from(mesh, name, [&] {
    return lattice_winding_numbers(mesh, body.origin, spacing,
                                   {body.counts[0], body.counts[1], body.counts[2]});
  });
  // The triangles wound outward, for the ghosts' surface normals (BoxBody::surface).
  const bool inward = diagnose_mesh(mesh).signed_volume < 0;
  body.surface.reserve(mesh.triangles.size());
  for (const auto& t : mesh.triangles) {
    const auto v = [&](int k) {
      return mesh.vertices[static_cast<std::size_t>(t[static_cast<std::size_t>(k)])];
    };
    body.surface.push_back(inward ? std::array<Vec3, 3>{v(0), v(2), v(1)}
                                  : std::array<Vec3, 3>{v(0), v(1), v(2)});
  }
  if (std::none_of(body.inside.begin(), body.inside.end(), [](std::uint8_t f) { return f; })) {
    std::ostringstream m;
    m << "no lattice point at spacing " << spacing
      << " lies inside the mesh: it is thinner than the spacing";
    refuse(name, m.str());
  }
  return body;
}

}  // namespace sphcut
