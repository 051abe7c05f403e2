#include "sphcut/surface/marching_cubes.hpp"

#include <gtest/gtest.h>
#include <omp.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <bit>
#include <cmath>
#include <functional>
#include <limits>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "sphcut/surface/mesh_analysis.hpp"

namespace sphcut {
namespace {

ScalarGrid sample(Int3 points, Vec3 origin, Real spacing, const std::function<Real(Vec3)>& f) {
  ScalarGrid grid;
  grid.geometry.origin = origin;
  grid.geometry.spacing = spacing;
  grid.geometry.points = points;
  grid.values.resize(static_cast<std::size_t>(grid.geometry.point_count()));
  for (Index k = 0; k < points[2]; ++k)
    for (Index j = 0; j < points[1]; ++j)
      for (Index i = 0; i < points[0]; ++i)
        grid.values[static_cast<std::size_t>(grid.geometry.index(i, j, k))] =
            f(grid.geometry.point(i, j, k));
  return grid;
}

// A cube [-half, half]^3 with n points per axis.
ScalarGrid sample_cube(Index n, Real half, const std::function<Real(Vec3)>& f) {
  return sample({n, n, n}, Vec3::Constant(-half), 2 * half / Real(n - 1), f);
}

std::string describe(const MeshAnalysis& a) {
  return "V " + std::to_string(a.vertices) + " E " + std::to_string(a.edges) + " F " +
         std::to_string(a.triangles) + " boundary " + std::to_string(a.boundary_edges) +
         " non-manifold edges " + std::to_string(a.non_manifold_edges) + " vertices " +
         std::to_string(a.non_manifold_vertices) + " misoriented " +
         std::to_string(a.misoriented_edges) + " components " + std::to_string(a.components.size());
}

// The mesh a closed surface must be: closed 2-manifold, consistently oriented, each vertex
// used, unit normals.
void expect_closed_oriented(const TriangleMesh& mesh, const MeshAnalysis& a,
                            const std::string& label) {
  EXPECT_TRUE(a.closed_manifold) << label << ": " << describe(a);
  EXPECT_TRUE(a.consistently_oriented) << label << ": " << describe(a);
  EXPECT_EQ(a.unreferenced_vertices, 0) << label;
  ASSERT_EQ(mesh.normals.size(), mesh.vertices.size()) << label;
  for (const Vec3& n : mesh.normals) {
    // Normalised in double: 1e-12 is far above rounding, far below any real error.
    ASSERT_NEAR(n.norm(), 1.0, 1e-12) << label;
  }
}

// The isolated configurations: a 4^3 grid, all points outside except the 8 corners of the
// centre cell (1, 1, 1), set by the case bits. Unequal inside values make the vertices
// sit off the edge midpoints; `outside` is the value of the cell's outside corners
// (-1, or exactly iso = 0, which puts vertices on the grid points).
ScalarGrid isolated_case(unsigned case_index, Real outside) {
  ScalarGrid grid;
  grid.geometry.points = {4, 4, 4};
  grid.values.assign(64, -1.0);
  for (int c = 0; c < 8; ++c) {
    const Index i = 1 + (c & 1), j = 1 + ((c >> 1) & 1), k = 1 + ((c >> 2) & 1);
    grid.values[static_cast<std::size_t>(grid.geometry.index(i, j, k))] =
        ((case_index >> c) & 1) ? 0.3 + 0.1 * c : outside;
  }
  return grid;
}

TEST(MarchingCubes, EveryIsolatedCornerCaseIsAClosedOrientedSurface) {
  for (const Real outside : {-1.0, 0.0}) {
    for (unsigned case_index = 0; case_index < 256; ++case_index) {
      const std::string label =
          "case " + std::to_string(case_index) + " outside " + std::to_string(outside);
      const TriangleMesh mesh = marching_cubes(isolated_case(case_index, outside), 0.0);
      if (case_index == 0) {
        EXPECT_TRUE(mesh.triangles.empty()) << label;
        continue;
      }
      const MeshAnalysis a = analyse_mesh(mesh);
      expect_closed_oriented(mesh, a, label);
      // Every piece is a sphere around a blob of inside corners: Euler characteristic 2
      // each, and at most one blob per inside corner.
      EXPECT_EQ(a.euler_characteristic, 2 * static_cast<Index>(a.components.size())) << label;
      EXPECT_LE(a.components.size(), static_cast<std::size_t>(std::popcount(case_index))) << label;
      if (outside < 0) {
        for (const MeshComponent& part : a.components) EXPECT_GT(part.volume, 0) << label;
      } else {
        EXPECT_GT(a.volume, 0) << label;  // pieces may be flat where vertices meet
      }
    }
  }
}

// Random fields: every cell pattern, every ambiguous face and neighbouring combinations
// of them; the outer layer forced outside so that the surface must close.
TEST(MarchingCubes, RandomFieldsAreClosedAndConsistentlyOriented) {
  std::mt19937 random(20261216);
  int ambiguous_faces = 0;
  for (int trial = 0; trial < 300; ++trial) {
    std::uniform_int_distribution<Index> size(3, 8);
    Int3 points{size(random), size(random), size(random)};
    if (trial % 25 == 0) points[0] = 67;  // rows over a 64-bit word boundary
    // Values in {-1, 0, 1} with iso 0 for a third of the trials: many values exactly at
    // iso (outside) and many ambiguous faces.
    const bool quantised = trial % 3 == 0;
    std::uniform_real_distribution<Real> uniform(-1, 1);
    std::uniform_int_distribution<int> level(-1, 1);
    ScalarGrid grid;
    grid.geometry.points = points;
    grid.geometry.spacing = 0.5;
    grid.geometry.origin = Vec3(1, -2, 3);
    grid.values.resize(static_cast<std::size_t>(grid.geometry.point_count()));
    for (Index k = 0; k < points[2]; ++k)
      for (Index j = 0; j < points[1]; ++j)
        for (Index i = 0; i < points[0]; ++i) {
          const bool border = i == 0 || j == 0 || k == 0 || i == points[0] - 1 ||
                              j == points[1] - 1 || k == points[2] - 1;
          Real v = quantised ? Real(level(random)) : uniform(random);
          if (border) v = std::min(v, 0.0);
          grid.values[static_cast<std::size_t>(grid.geometry.index(i, j, k))] = v;
        }
    // Count the ambiguous z faces, to show the test meets them.
    for (Index k = 0; k < points[2]; ++k)
      for (Index j = 0; j + 1 < points[1]; ++j)
        for (Index i = 0; i + 1 < points[0]; ++i) {
          auto in = [&](Index a, Index b) {
            return grid.values[static_cast<std::size_t>(grid.geometry.index(a, b, k))] > 0;
          };
          if (in(i, j) == in(i + 1, j + 1) && in(i + 1, j) == in(i, j + 1) &&
              in(i, j) != in(i + 1, j))
            ++ambiguous_faces;
        }
    const TriangleMesh mesh = marching_cubes(grid, 0.0);
    const MeshAnalysis a = analyse_mesh(mesh);
    const std::string label = "trial " + std::to_string(trial);
    expect_closed_oriented(mesh, a, label);
    if (!mesh.triangles.empty()) {
      EXPECT_GT(a.volume, 0) << label;
    }
  }
  EXPECT_GT(ambiguous_faces, 1000);
}

// Vertices are exactly the documented ones: one per sign-changing edge, linear
// interpolation, numbered by start point (k, j, i) with x, y, z edges of a row in turn.
TEST(MarchingCubes, OneVertexPerCrossingEdgeInTheDocumentedOrder) {
  std::mt19937 random(7);
  std::uniform_real_distribution<Real> uniform(-1, 1);
  const Int3 points{70, 4, 5};  // over a word boundary in i
  ScalarGrid grid = sample(points, Vec3(0.5, 0, -1), 0.25, [&](Vec3) { return uniform(random); });
  const Real iso = 0.1;
  const TriangleMesh mesh = marching_cubes(grid, iso);
  const GridGeometry& g = grid.geometry;
  std::vector<Vec3> expected;
  for (Index k = 0; k < points[2]; ++k)
    for (Index j = 0; j < points[1]; ++j)
      for (int axis = 0; axis < 3; ++axis)
        for (Index i = 0; i < points[0]; ++i) {
          Int3 end{i, j, k};
          ++end[static_cast<std::size_t>(axis)];
          if (end[static_cast<std::size_t>(axis)] >= points[static_cast<std::size_t>(axis)])
            continue;
          const Real a = grid.values[static_cast<std::size_t>(g.index(i, j, k))];
          const Real b = grid.values[static_cast<std::size_t>(g.index(end[0], end[1], end[2]))];
          if ((a > iso) == (b > iso)) continue;
          const Real t = (iso - a) / (b - a);
          expected.push_back((1 - t) * g.point(i, j, k) + t * g.point(end[0], end[1], end[2]));
        }
  ASSERT_EQ(mesh.vertices.size(), expected.size());
  for (std::size_t v = 0; v < expected.size(); ++v) {
    // The same interpolation in another order: a few ulp of coordinates up to 18, ~1e-14.
    ASSERT_LT((mesh.vertices[v] - expected[v]).norm(), 1e-13) << "vertex " << v;
  }
}

// f = R - |x - c|, centre off the grid's symmetry so that no cell is special.
struct SphereField {
  Vec3 centre;
  Real radius;
  Real operator()(Vec3 x) const { return radius - (x - centre).norm(); }
};

TEST(MarchingCubes, SphereIsOneClosedSphereWithRadialNormals) {
  const SphereField sphere{Vec3(0.05, -0.03, 0.02), 1.0};
  const TriangleMesh mesh = marching_cubes(sample_cube(41, 1.3, sphere), 0.0);
  const MeshAnalysis a = analyse_mesh(mesh);
  expect_closed_oriented(mesh, a, "sphere");
  ASSERT_EQ(a.components.size(), 1u);
  EXPECT_EQ(a.euler_characteristic, 2);
  Real worst_cosine = 1, worst_radius_error = 0;
  for (std::size_t v = 0; v < mesh.vertices.size(); ++v) {
    const Vec3 radial = (mesh.vertices[v] - sphere.centre).normalized();
    worst_cosine = std::min(worst_cosine, mesh.normals[v].dot(radial));
    worst_radius_error =
        std::max(worst_radius_error, std::abs((mesh.vertices[v] - sphere.centre).norm() - 1));
  }
  // h = 0.065: central differences of |x| and the interpolation of the gradient along an
  // edge tilt the normal by O(h^2 / R^2), about 1e-3 rad, so 1 - cos ~ 5e-7 (measured
  // 4.3e-7); 1e-5 leaves room for other centres without hiding a wrong sign or axis.
  EXPECT_GT(worst_cosine, 1 - 1e-5);
  // Linear interpolation of R - |x| across an edge: error <= h^2 / (8 R) = 5.3e-4
  // (measured 5.2e-4).
  EXPECT_LT(worst_radius_error, 6e-4);
  // Every triangle faces outward, not just on the whole.
  int inward = 0;
  for (const auto& tri : mesh.triangles) {
    const Vec3& p = mesh.vertices[static_cast<std::size_t>(tri[0])];
    const Vec3 normal = (mesh.vertices[static_cast<std::size_t>(tri[1])] - p)
                            .cross(mesh.vertices[static_cast<std::size_t>(tri[2])] - p);
    inward += normal.dot(p - sphere.centre) < 0 ? 1 : 0;
  }
  EXPECT_EQ(inward, 0);
}

TEST(MarchingCubes, SphereVolumeConvergesAtSecondOrder) {
  const SphereField sphere{Vec3(0.05, -0.03, 0.02), 1.0};
  const Real exact = 4.0 / 3.0 * std::numbers::pi;
  std::vector<Real> errors;
  for (const Index cells : {16, 32, 64}) {
    const MeshAnalysis a = analyse_mesh(marching_cubes(sample_cube(cells + 1, 1.3, sphere), 0.0));
    ASSERT_EQ(a.components.size(), 1u);
    errors.push_back(std::abs(a.volume - exact) / exact);
  }
  // The chords of a convex surface lie inside it: the error is O(h^2) and one-signed, so
  // halving h divides it by ~4 (measured errors 1.59e-2, 3.96e-3, 9.91e-4: orders 2.00,
  // 2.00). The band [1.8, 2.2] allows for the cell pattern changing with h; a first-order
  // error (a misplaced vertex, a missing triangle) would give ~1.
  for (std::size_t r = 0; r + 1 < errors.size(); ++r) {
    const Real order = std::log2(errors[r] / errors[r + 1]);
    EXPECT_GT(order, 1.8) << "errors " << errors[r] << " -> " << errors[r + 1];
    EXPECT_LT(order, 2.2) << "errors " << errors[r] << " -> " << errors[r + 1];
  }
  // About 0.6 h^2 / R^2 at h = 2.6 / 64 (measured 9.9e-4).
  EXPECT_LT(errors.back(), 1.5e-3);
}

TEST(MarchingCubes, TorusHasEulerCharacteristicZero) {
  const Real major = 1.0, minor = 0.4;
  auto torus = [&](Vec3 x) {
    const Real ring = std::hypot(x.x(), x.y()) - major;
    return minor - std::hypot(ring, x.z());
  };
  const TriangleMesh mesh =
      marching_cubes(sample({49, 49, 21}, Vec3(-1.6, -1.6, -0.6), 0.0667, torus), 0.0);
  const MeshAnalysis a = analyse_mesh(mesh);
  expect_closed_oriented(mesh, a, "torus");
  ASSERT_EQ(a.components.size(), 1u);
  EXPECT_EQ(a.euler_characteristic, 0);
  // 2 pi^2 R r^2; h^2 / r^2 ~ 3 % is the scale of the chord error (measured 0.57 %).
  EXPECT_NEAR(a.volume, 2 * std::numbers::pi * std::numbers::pi * major * minor * minor,
              0.02 * a.volume);
}

TEST(MarchingCubes, TwoSeparateSpheresAreTwoComponentsWithTheirVolumes) {
  const SphereField small{Vec3(-0.7, 0.01, 0.02), 0.45};
  const SphereField large{Vec3(0.6, -0.02, 0.03), 0.65};
  const TriangleMesh mesh = marching_cubes(
      sample_cube(61, 1.5, [&](Vec3 x) { return std::max(small(x), large(x)); }), 0.0);
  const MeshAnalysis a = analyse_mesh(mesh);
  expect_closed_oriented(mesh, a, "two spheres");
  ASSERT_EQ(a.components.size(), 2u);
  EXPECT_EQ(a.euler_characteristic, 4);
  std::vector<Real> volumes{a.components[0].volume, a.components[1].volume};
  std::sort(volumes.begin(), volumes.end());
  // h = 0.05: the chord error ~ 0.6 h^2 / R^2 is 0.7 % for the small sphere and 0.35 % for
  // the large one (measured 0.74 %, 0.35 %); 1 % and 0.6 % bound them.
  const Real small_exact = 4.0 / 3.0 * std::numbers::pi * std::pow(0.45, 3);
  const Real large_exact = 4.0 / 3.0 * std::numbers::pi * std::pow(0.65, 3);
  EXPECT_NEAR(volumes[0], small_exact, 0.01 * small_exact);
  EXPECT_NEAR(volumes[1], large_exact, 0.006 * large_exact);
}

TEST(MarchingCubes, DegenerateGridsGiveAnEmptyMesh) {
  ScalarGrid empty;  // 0 points
  EXPECT_TRUE(marching_cubes(empty, 0.0).vertices.empty());
  ScalarGrid single;
  single.geometry.points = {1, 1, 1};
  single.values = {1.0};
  EXPECT_TRUE(marching_cubes(single, 0.0).vertices.empty());
  ScalarGrid flat;
  flat.geometry.points = {5, 1, 5};
  flat.values.assign(25, 1.0);
  EXPECT_TRUE(marching_cubes(flat, 0.0).vertices.empty());
  // All below iso, and all exactly at iso (which counts as outside).
  for (const Real value : {-1.0, 0.5}) {
    ScalarGrid outside;
    outside.geometry.points = {4, 5, 6};
    outside.values.assign(120, value);
    const TriangleMesh mesh = marching_cubes(outside, 0.5);
    EXPECT_TRUE(mesh.vertices.empty());
    EXPECT_TRUE(mesh.triangles.empty());
  }
}

// A surface that reaches the grid's outer layer is cut open there: boundary edges, but
// still consistently oriented and edge-manifold.
TEST(MarchingCubes, SurfaceThroughTheGridBorderIsOpenButOriented) {
  const TriangleMesh mesh =
      marching_cubes(sample_cube(17, 1.0, [](Vec3 x) { return 0.3 - x.z() + 0.1 * x.x(); }), 0.0);
  const MeshAnalysis a = analyse_mesh(mesh);
  EXPECT_GT(a.boundary_edges, 0);
  EXPECT_EQ(a.non_manifold_edges, 0);
  EXPECT_EQ(a.non_manifold_vertices, 0);
  EXPECT_TRUE(a.consistently_oriented);
  ASSERT_EQ(a.components.size(), 1u);
  EXPECT_EQ(a.euler_characteristic, 1);  // a disc
  // Differences of a linear field are exact, so every normal is minus its gradient
  // (-0.1, 0, 1) normalised: up, towards lower values (rounding only: 1e-12).
  const Vec3 expected = Vec3(-0.1, 0, 1).normalized();
  for (const Vec3& n : mesh.normals) EXPECT_LT((n - expected).norm(), 1e-12);
}

void expect_invalid(const ScalarGrid& grid, Real iso, const std::vector<std::string>& words) {
  try {
    marching_cubes(grid, iso);
    ADD_FAILURE() << "no exception";
  } catch (const std::invalid_argument& error) {
    const std::string message = error.what();
    for (const std::string& word : words)
      EXPECT_NE(message.find(word), std::string::npos) << message << " lacks " << word;
  }
}

TEST(MarchingCubes, InvalidInputIsRejectedWithItsName) {
  ScalarGrid grid;
  grid.geometry.points = {3, 4, 5};
  grid.values.assign(60, -1.0);
  ScalarGrid bad = grid;
  bad.values[static_cast<std::size_t>(bad.geometry.index(1, 2, 3))] =
      std::numeric_limits<Real>::quiet_NaN();
  expect_invalid(bad, 0.0, {"(1, 2, 3)", "nan"});
  bad = grid;
  bad.values.back() = std::numeric_limits<Real>::infinity();
  expect_invalid(bad, 0.0, {"(2, 3, 4)", "inf"});
  expect_invalid(grid, std::numeric_limits<Real>::quiet_NaN(), {"iso", "nan"});
  bad = grid;
  bad.values.resize(59);
  expect_invalid(bad, 0.0, {"59", "60"});
  bad = grid;
  bad.geometry.spacing = 0;
  expect_invalid(bad, 0.0, {"spacing"});
  bad.geometry.spacing = -1;
  expect_invalid(bad, 0.0, {"spacing"});
  bad = grid;
  bad.geometry.origin.y() = std::numeric_limits<Real>::infinity();
  expect_invalid(bad, 0.0, {"origin"});
  bad = grid;
  bad.geometry.points = {-3, 4, -5};
  expect_invalid(bad, 0.0, {"points"});
  bad.geometry.points = {2000, 2000, 2000};  // more vertices than an Index can number
  expect_invalid(bad, 0.0, {"too large"});
  // A degenerate grid still reports a bad value.
  ScalarGrid single;
  single.geometry.points = {1, 1, 1};
  single.values = {std::numeric_limits<Real>::quiet_NaN()};
  expect_invalid(single, 0.0, {"(0, 0, 0)"});
}

// A vertex where the interpolated gradient vanishes: the inside point (1, 1, 1) and its
// outside neighbour (2, 1, 1) both have zero central differences (values 0 1 0 1 0 along
// the row, 0 around). The vertex between them takes the area-weighted face normal, +x by
// the symmetry of the blob around (1, 1, 1).
TEST(MarchingCubes, VanishingGradientFallsBackToFaceNormals) {
  ScalarGrid grid;
  grid.geometry.points = {5, 3, 3};
  grid.values.assign(45, 0.0);
  grid.values[static_cast<std::size_t>(grid.geometry.index(1, 1, 1))] = 1;
  grid.values[static_cast<std::size_t>(grid.geometry.index(3, 1, 1))] = 1;
  const TriangleMesh mesh = marching_cubes(grid, 0.5);
  const MeshAnalysis a = analyse_mesh(mesh);
  expect_closed_oriented(mesh, a, "two points");
  ASSERT_EQ(a.components.size(), 2u);
  bool found = false;
  for (std::size_t v = 0; v < mesh.vertices.size(); ++v) {
    if ((mesh.vertices[v] - Vec3(1.5, 1, 1)).norm() > 1e-12) continue;
    found = true;
    // Symmetric sums of face normals: exact up to rounding.
    EXPECT_LT((mesh.normals[v] - Vec3::UnitX()).norm(), 1e-12);
  }
  EXPECT_TRUE(found);
}

TEST(MarchingCubes, OneAndTwoThreadsGiveBitIdenticalMeshes) {
  // A lumpy density: three overlapping bumps and a ripple, so that there are many cells,
  // several pieces and saddles.
  auto density = [](Vec3 x) {
    const Real bumps = std::exp(-(x - Vec3(0.2, 0.1, 0)).squaredNorm() / 0.3) +
                       std::exp(-(x - Vec3(-0.4, 0.3, 0.2)).squaredNorm() / 0.1) +
                       0.8 * std::exp(-(x - Vec3(0.1, -0.5, -0.3)).squaredNorm() / 0.05);
    return bumps + 0.05 * std::sin(17 * x.x()) * std::cos(13 * x.y() + 5 * x.z());
  };
  const ScalarGrid grid = sample_cube(64, 1.0, density);
  const int threads_before = omp_get_max_threads();
  omp_set_num_threads(1);
  const TriangleMesh serial = marching_cubes(grid, 0.4);
  omp_set_num_threads(2);
  const TriangleMesh parallel = marching_cubes(grid, 0.4);
  omp_set_num_threads(threads_before);
  ASSERT_GT(serial.triangles.size(), 1000u);
  EXPECT_TRUE(serial.vertices == parallel.vertices);
  EXPECT_TRUE(serial.normals == parallel.normals);
  EXPECT_TRUE(serial.triangles == parallel.triangles);
  expect_closed_oriented(serial, analyse_mesh(serial), "lumpy");
}

// The changes of a box of points [lo, hi] (inclusive) of `grid`.
GridChanges box_changes(const GridGeometry& g, Int3 lo, Int3 hi) {
  GridChanges changes;
  changes.reset(g, false);
  for (Index k = lo[2]; k <= hi[2]; ++k)
    for (Index j = lo[1]; j <= hi[1]; ++j) changes.mark(j + g.points[1] * k, lo[0], hi[0]);
  return changes;
}

void expect_same_mesh(const TriangleMesh& incremental, const TriangleMesh& full, Real offset,
                      const std::string& label) {
  ASSERT_EQ(incremental.vertices.size(), full.vertices.size()) << label;
  EXPECT_TRUE(incremental.normals == full.normals) << label;
  EXPECT_TRUE(incremental.triangles == full.triangles) << label;
  for (std::size_t v = 0; v < full.vertices.size(); ++v) {
    // The same expression as MarchingCubes applies: bit-identical.
    const Vec3 expected =
        offset == 0 ? full.vertices[v] : Vec3(full.vertices[v] + offset * full.normals[v]);
    ASSERT_TRUE(incremental.vertices[v] == expected) << label << " vertex " << v;
  }
}

TEST(MarchingCubes, IncrementalUpdatesGiveExactlyTheFullExtraction) {
  // A lumpy field changed in boxes: bumps added, a box set to a checkerboard along x
  // (there the gradient vanishes and the normals come from the faces), a box restored.
  // After every update the mesh must be bit-identical to a fresh extraction, with fewer
  // vertices computed than the mesh has.
  auto density = [](Vec3 x) {
    return std::exp(-(x - Vec3(0.1, 0.05, 0)).squaredNorm() / 0.35) +
           0.6 * std::exp(-(x - Vec3(-0.4, 0.3, 0.2)).squaredNorm() / 0.08) +
           0.04 * std::sin(11 * x.x()) * std::cos(7 * x.y() + 3 * x.z());
  };
  ScalarGrid grid = sample_cube(72, 1.0, density);
  const GridGeometry& g = grid.geometry;
  const Real iso = 0.45;
  for (const Real offset : {0.0, 0.013}) {
    ScalarGrid field = grid;
    MarchingCubes incremental(offset);
    GridChanges all;
    all.reset(g, true);
    incremental.update(field, iso, all);
    EXPECT_TRUE(incremental.last_update().full);
    const Index cell_rows = 71 * 71;
    EXPECT_EQ(incremental.last_update().cell_rows_triangulated, cell_rows);
    expect_same_mesh(incremental.mesh(), marching_cubes(field, iso), offset, "first");
    std::mt19937 rng(11);
    std::uniform_int_distribution<Index> corner(0, 71 - 14);
    for (int update = 0; update < 8; ++update) {
      const Int3 lo{corner(rng), corner(rng), corner(rng)};
      const Int3 hi{lo[0] + 13, lo[1] + 9, lo[2] + 11};
      for (Index k = lo[2]; k <= hi[2]; ++k)
        for (Index j = lo[1]; j <= hi[1]; ++j)
          for (Index i = lo[0]; i <= hi[0]; ++i) {
            Real& v = field.values[static_cast<std::size_t>(g.index(i, j, k))];
            if (update == 3) {
              v = (i % 2 == 0) ? 0.0 : 1.0;  // checkerboard along x: zero gradient
            } else if (update == 5) {
              v = grid.values[static_cast<std::size_t>(g.index(i, j, k))];
            } else {
              v += 0.3 * std::exp(-0.02 * Real((i - lo[0] - 6) * (i - lo[0] - 6) +
                                               (j - lo[1] - 4) * (j - lo[1] - 4) +
                                               (k - lo[2] - 5) * (k - lo[2] - 5)));
            }
          }
      const std::string label =
          "offset " + std::to_string(offset) + " update " + std::to_string(update);
      const TriangleMesh& mesh = incremental.update(field, iso, box_changes(g, lo, hi));
      EXPECT_FALSE(incremental.last_update().full) << label;
      EXPECT_LT(incremental.last_update().vertices_computed, Index(mesh.vertices.size()) / 2)
          << label;
      // Only rows of cells with a corner in a row of points that gained or lost an inside
      // bit are triangulated: the box spans 10 x 12 rows of points, and a row's crossings
      // along y and z also read the rows after it, so at most 12 x 14 rows of cells. The
      // rows after it whose ids moved keep their triangles, renumbered.
      EXPECT_LE(incremental.last_update().cell_rows_triangulated, 12 * 14) << label;
      expect_same_mesh(mesh, marching_cubes(field, iso), offset, label);
    }
    // A change of iso or geometry, or changes.all, is a full extraction.
    incremental.update(field, iso + 0.01, box_changes(g, {0, 0, 0}, {0, 0, 0}));
    EXPECT_TRUE(incremental.last_update().full);
    expect_same_mesh(incremental.mesh(), marching_cubes(field, iso + 0.01), offset, "new iso");
  }
}

// An update with no point changed keeps the mesh as it is and computes nothing; the next
// update with changes starts from it as from any other.
TEST(MarchingCubes, UpdateWithoutChangesKeepsTheMesh) {
  ScalarGrid field =
      sample_cube(40, 1.0, [](Vec3 x) { return 1 - x.squaredNorm() + 0.05 * std::sin(7 * x.y()); });
  const GridGeometry& g = field.geometry;
  MarchingCubes incremental(0.02);
  GridChanges all;
  all.reset(g, true);
  const TriangleMesh first = incremental.update(field, 0.3, all);
  GridChanges none;
  none.reset(g, false);
  const TriangleMesh& same = incremental.update(field, 0.3, none);
  EXPECT_FALSE(incremental.last_update().full);
  EXPECT_EQ(incremental.last_update().vertices_computed, 0);
  EXPECT_EQ(incremental.last_update().rows_classified, 0);
  EXPECT_EQ(incremental.last_update().cell_rows_triangulated, 0);
  EXPECT_TRUE(same.vertices == first.vertices);
  EXPECT_TRUE(same.normals == first.normals);
  EXPECT_TRUE(same.triangles == first.triangles);
  for (Index k = 5; k < 12; ++k)
    for (Index j = 0; j < 40; ++j)
      for (Index i = 10; i < 30; ++i) field.values[std::size_t(g.index(i, j, k))] += 0.2;
  const TriangleMesh& changed =
      incremental.update(field, 0.3, box_changes(g, {10, 0, 5}, {29, 39, 11}));
  EXPECT_GT(incremental.last_update().cell_rows_triangulated, 0);
  expect_same_mesh(changed, marching_cubes(field, 0.3), 0.02, "after no change");
}

TEST(MarchingCubes, IncrementalUpdatesAreTheSameForOneAndTwoThreads) {
  const ScalarGrid start =
      sample_cube(64, 1.0, [](Vec3 x) { return 1 - x.squaredNorm() + 0.05 * std::sin(9 * x.x()); });
  const GridGeometry& g = start.geometry;
  const int threads_before = omp_get_max_threads();
  std::vector<TriangleMesh> meshes;
  for (const int threads : {1, 2}) {
    omp_set_num_threads(threads);
    ScalarGrid field = start;
    MarchingCubes incremental(0.01);
    GridChanges all;
    all.reset(g, true);
    incremental.update(field, 0.3, all);
    for (Index k = 20; k < 44; ++k)
      for (Index j = 0; j < 64; ++j)
        for (Index i = 30; i < 40; ++i)
          field.values[static_cast<std::size_t>(g.index(i, j, k))] *= 1.1;
    meshes.push_back(incremental.update(field, 0.3, box_changes(g, {30, 0, 20}, {39, 63, 43})));
    EXPECT_FALSE(incremental.last_update().full);
  }
  omp_set_num_threads(threads_before);
  EXPECT_TRUE(meshes[0].vertices == meshes[1].vertices);
  EXPECT_TRUE(meshes[0].normals == meshes[1].normals);
  EXPECT_TRUE(meshes[0].triangles == meshes[1].triangles);
}

// The bit counts with popcnt and with the portable arithmetic give the same meshes, full
// and incremental (the copied vertices find their old ids by counting too).
TEST(MarchingCubes, PopcntAndPortableBitCountsGiveTheSameMeshes) {
  const BitCount before = bit_count();
  if (!set_bit_count(BitCount::Popcnt)) GTEST_SKIP() << "this CPU has no popcnt";
  const ScalarGrid start = sample_cube(
      80, 1.0, [](Vec3 x) { return 1 - x.squaredNorm() + 0.05 * std::sin(9 * x.x() + 4 * x.z()); });
  const GridGeometry& g = start.geometry;
  std::vector<TriangleMesh> meshes;
  for (const BitCount kind : {BitCount::Popcnt, BitCount::Portable}) {
    ASSERT_TRUE(set_bit_count(kind));
    EXPECT_EQ(bit_count(), kind);
    ScalarGrid field = start;
    MarchingCubes incremental(0.01);
    GridChanges all;
    all.reset(g, true);
    meshes.push_back(incremental.update(field, 0.3, all));
    for (Index k = 20; k < 50; ++k)
      for (Index j = 0; j < 80; ++j)
        for (Index i = 30; i < 45; ++i)
          field.values[static_cast<std::size_t>(g.index(i, j, k))] *= 1.1;
    meshes.push_back(incremental.update(field, 0.3, box_changes(g, {30, 0, 20}, {44, 79, 49})));
    EXPECT_FALSE(incremental.last_update().full);
  }
  set_bit_count(before);
  ASSERT_GT(meshes[0].triangles.size(), 1000u);
  for (std::size_t m = 0; m < 2; ++m) {
    EXPECT_TRUE(meshes[m].vertices == meshes[m + 2].vertices) << m;
    EXPECT_TRUE(meshes[m].normals == meshes[m + 2].normals) << m;
    EXPECT_TRUE(meshes[m].triangles == meshes[m + 2].triangles) << m;
  }
}

TEST(MarchingCubes, IncrementalUpdateRefusesBadInputAndThenStartsAfresh) {
  ScalarGrid field = sample_cube(20, 1.0, [](Vec3 x) { return 1 - x.squaredNorm(); });
  const GridGeometry& g = field.geometry;
  MarchingCubes incremental;
  GridChanges all;
  all.reset(g, true);
  const std::size_t vertices = incremental.update(field, 0.5, all).vertices.size();
  field.values[static_cast<std::size_t>(g.index(3, 4, 5))] = std::nan("");
  EXPECT_THROW(incremental.update(field, 0.5, box_changes(g, {3, 4, 5}, {3, 4, 5})),
               std::invalid_argument);
  EXPECT_EQ(incremental.mesh().vertices.size(), vertices);  // the last good mesh
  field.values[static_cast<std::size_t>(g.index(3, 4, 5))] = 0.0;
  incremental.update(field, 0.5, box_changes(g, {3, 4, 5}, {3, 4, 5}));
  EXPECT_TRUE(incremental.last_update().full);
  expect_same_mesh(incremental.mesh(), marching_cubes(field, 0.5), 0.0, "after the error");
  EXPECT_THROW(MarchingCubes(std::numeric_limits<Real>::infinity()), std::invalid_argument);
}

}  // namespace
}  // namespace sphcut
