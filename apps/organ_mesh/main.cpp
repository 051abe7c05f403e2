// sphcut-organ-mesh: writes the shipped liver-like organ mesh (scenes/meshes/liver.obj), the
// iso-surface f = iso of a sum of anisotropic Gaussian blobs
//   f(x) = sum_i w_i exp(-sum_a ((x_a - c_ia) / r_ia)^2),
// extracted by sphcut's marching cubes. The OBJ starts with comment lines that give every
// parameter and the command, so the file says how to make it again. SI units (metres).
//
// Usage: sphcut-organ-mesh [OUT.obj] [GRID_SPACING]   (defaults: liver.obj, 0.004)
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <vector>

#include "sphcut/io/atomic_file.hpp"
#include "sphcut/io/mesh_files.hpp"
#include "sphcut/surface/marching_cubes.hpp"
#include "sphcut/surface/mesh_analysis.hpp"

namespace {

using sphcut::Real;
using sphcut::Vec3;

struct Blob {
  const char* part;
  Vec3 centre, radii;
  Real weight;
};

// A liver-like organ about 17 x 11 x 7 cm: a thick right lobe, a thinner left lobe tapering
// to a flat tip, and a caudate bulge at the back.
const std::vector<Blob> liver = {
    {"right lobe", Vec3(0.030, 0.000, 0.000), Vec3(0.055, 0.050, 0.035), 1.0},
    {"left lobe", Vec3(-0.035, 0.012, 0.004), Vec3(0.045, 0.035, 0.022), 1.0},
    {"left tip", Vec3(-0.070, 0.018, 0.006), Vec3(0.022, 0.020, 0.011), 0.8},
    {"caudate lobe", Vec3(0.008, -0.028, 0.008), Vec3(0.025, 0.020, 0.020), 0.7},
};
constexpr Real iso = 0.5;

Real field(const Vec3& x) {
  Real f = 0;
  for (const Blob& b : liver)
    f += b.weight * std::exp(-((x - b.centre).cwiseQuotient(b.radii)).squaredNorm());
  return f;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const std::string out = argc > 1 ? argv[1] : "liver.obj";
    const Real h = argc > 2 ? std::strtod(argv[2], nullptr) : 0.004;
    if (!(h > 0)) throw std::invalid_argument("GRID_SPACING must be > 0");
    sphcut::ScalarGrid grid;
    const Vec3 lo(-0.11, -0.08, -0.06), hi(0.11, 0.08, 0.06);  // f < 1e-3 iso on the border
    grid.geometry.origin = lo;
    grid.geometry.spacing = h;
    for (int a = 0; a < 3; ++a)
      grid.geometry.points[static_cast<std::size_t>(a)] =
          static_cast<sphcut::Index>(std::ceil((hi[a] - lo[a]) / h)) + 1;
    grid.values.resize(static_cast<std::size_t>(grid.geometry.point_count()));
    for (sphcut::Index k = 0; k < grid.geometry.points[2]; ++k)
      for (sphcut::Index j = 0; j < grid.geometry.points[1]; ++j)
        for (sphcut::Index i = 0; i < grid.geometry.points[0]; ++i)
          grid.values[static_cast<std::size_t>(grid.geometry.index(i, j, k))] =
              field(grid.geometry.point(i, j, k));
    const sphcut::TriangleMesh mesh = sphcut::marching_cubes(grid, iso);
    const sphcut::MeshAnalysis analysis = sphcut::analyse_mesh(mesh);
    Vec3 mlo = mesh.vertices.front(), mhi = mlo;
    for (const Vec3& v : mesh.vertices) {
      mlo = mlo.cwiseMin(v);
      mhi = mhi.cwiseMax(v);
    }
    char line[256];
    std::string header =
        "# liver-like organ mesh, made by sphcut-organ-mesh (apps/organ_mesh/main.cpp)\n"
        "# f(x) = sum_i w_i exp(-sum_a ((x_a - c_ia) / r_ia)^2), surface f = iso, metres\n";
    for (const Blob& b : liver) {
      std::snprintf(line, sizeof line,
                    "# blob %s: centre %.4f %.4f %.4f, radii %.4f %.4f %.4f, weight %.2f\n", b.part,
                    b.centre.x(), b.centre.y(), b.centre.z(), b.radii.x(), b.radii.y(), b.radii.z(),
                    b.weight);
      header += line;
    }
    std::snprintf(line, sizeof line,
                  "# iso %.2f, marching cubes on a grid of spacing %.4f over [%.2f, %.2f] x "
                  "[%.2f, %.2f] x [%.2f, %.2f]\n",
                  iso, h, lo.x(), hi.x(), lo.y(), hi.y(), lo.z(), hi.z());
    header += line;
    std::snprintf(line, sizeof line,
                  "# result: %zu vertices, %d triangles, closed %s, volume %.4g m^3, extent "
                  "%.4f x %.4f x %.4f m\n",
                  mesh.vertices.size(), analysis.triangles,
                  analysis.closed_manifold && analysis.consistently_oriented ? "yes" : "no",
                  analysis.volume, mhi.x() - mlo.x(), mhi.y() - mlo.y(), mhi.z() - mlo.z());
    header += line;
    std::snprintf(line, sizeof line, "# command: sphcut-organ-mesh %s %g\n", out.c_str(), h);
    header += line;
    sphcut::write_file_atomically(
        out, header + sphcut::mesh_file_contents(mesh, sphcut::MeshFormat::Obj));
    std::fputs(header.c_str(), stdout);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sphcut-organ-mesh: %s\n", e.what());
    return 1;
  }
}
