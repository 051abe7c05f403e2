#include "sphcut/surface/mesh_analysis.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <stdexcept>

namespace sphcut {
namespace {

// The corner tetrahedron (0, e_x, e_y, e_z), counter-clockwise seen from outside.
TriangleMesh tetrahedron(Vec3 shift = Vec3::Zero()) {
  TriangleMesh mesh;
  mesh.vertices = {shift, shift + Vec3::UnitX(), shift + Vec3::UnitY(), shift + Vec3::UnitZ()};
  mesh.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  return mesh;
}

// Exact arithmetic on small integers up to rounding of 1/6 and sqrt 3: 1e-14.
constexpr Real exact = 1e-14;

TEST(MeshAnalysis, TetrahedronIsAClosedOrientedSphere) {
  const MeshAnalysis a = analyse_mesh(tetrahedron());
  EXPECT_EQ(a.vertices, 4);
  EXPECT_EQ(a.edges, 6);
  EXPECT_EQ(a.triangles, 4);
  EXPECT_EQ(a.euler_characteristic, 2);
  EXPECT_EQ(a.boundary_edges, 0);
  EXPECT_EQ(a.non_manifold_edges, 0);
  EXPECT_EQ(a.non_manifold_vertices, 0);
  EXPECT_TRUE(a.closed_manifold);
  EXPECT_TRUE(a.consistently_oriented);
  ASSERT_EQ(a.components.size(), 1u);
  EXPECT_NEAR(a.volume, 1.0 / 6.0, exact);
  EXPECT_NEAR(a.area, 1.5 + 0.5 * std::sqrt(3.0), exact);
}

TEST(MeshAnalysis, VolumeDoesNotDependOnTheOrigin) {
  // Far from the origin a . (b x c) about the origin would lose ~1e-8 to cancellation.
  const MeshAnalysis a = analyse_mesh(tetrahedron(Vec3(1e4, -2e4, 3e4)));
  EXPECT_NEAR(a.volume, 1.0 / 6.0, 1e-12);
}

TEST(MeshAnalysis, InsideOutTetrahedronHasNegativeVolume) {
  TriangleMesh mesh = tetrahedron();
  for (auto& tri : mesh.triangles) std::swap(tri[1], tri[2]);
  const MeshAnalysis a = analyse_mesh(mesh);
  EXPECT_TRUE(a.closed_manifold);
  EXPECT_TRUE(a.consistently_oriented);
  EXPECT_NEAR(a.volume, -1.0 / 6.0, exact);
}

TEST(MeshAnalysis, FlippedFaceIsClosedButNotOriented) {
  TriangleMesh mesh = tetrahedron();
  std::swap(mesh.triangles[3][1], mesh.triangles[3][2]);
  const MeshAnalysis a = analyse_mesh(mesh);
  EXPECT_TRUE(a.closed_manifold);
  EXPECT_FALSE(a.consistently_oriented);
  EXPECT_EQ(a.misoriented_edges, 3);  // the flipped face's three sides
}

TEST(MeshAnalysis, OpenTriangleHasThreeBoundaryEdges) {
  TriangleMesh mesh;
  mesh.vertices = {Vec3::Zero(), Vec3::UnitX(), Vec3::UnitY(), Vec3(5, 5, 5)};
  mesh.triangles = {{0, 1, 2}};
  const MeshAnalysis a = analyse_mesh(mesh);
  EXPECT_EQ(a.boundary_edges, 3);
  EXPECT_FALSE(a.closed_manifold);
  EXPECT_TRUE(a.consistently_oriented);
  EXPECT_EQ(a.vertices, 3);
  EXPECT_EQ(a.unreferenced_vertices, 1);
  EXPECT_EQ(a.euler_characteristic, 1);
  EXPECT_NEAR(a.area, 0.5, exact);
}

TEST(MeshAnalysis, ThreeTrianglesOnOneEdgeAreNonManifold) {
  TriangleMesh mesh;
  mesh.vertices = {Vec3::Zero(), Vec3::UnitZ(), Vec3::UnitX(), Vec3::UnitY(), -Vec3::UnitX()};
  mesh.triangles = {{0, 1, 2}, {1, 0, 3}, {0, 1, 4}};
  const MeshAnalysis a = analyse_mesh(mesh);
  EXPECT_EQ(a.non_manifold_edges, 1);
  EXPECT_EQ(a.boundary_edges, 6);
  EXPECT_FALSE(a.closed_manifold);
  EXPECT_FALSE(a.consistently_oriented);  // edge 0 -> 1 used twice
  EXPECT_EQ(a.components.size(), 1u);
}

TEST(MeshAnalysis, BowtieVertexIsNonManifold) {
  // Two triangles meeting only at vertex 0.
  TriangleMesh mesh;
  mesh.vertices = {Vec3::Zero(), Vec3(1, 1, 0), Vec3(1, -1, 0), Vec3(-1, 1, 0), Vec3(-1, -1, 0)};
  mesh.triangles = {{0, 2, 1}, {0, 3, 4}};
  const MeshAnalysis a = analyse_mesh(mesh);
  EXPECT_EQ(a.non_manifold_vertices, 1);
  EXPECT_EQ(a.non_manifold_edges, 0);
  EXPECT_EQ(a.components.size(), 2u);  // a shared vertex does not connect
}

TEST(MeshAnalysis, TwoTetrahedraTouchingAtAVertexAreNotAManifold) {
  // The second tetrahedron lies below z = 0 and its apex (vertex 3) is the first's
  // vertex 0, shared by index.
  TriangleMesh mesh = tetrahedron();
  const TriangleMesh second = tetrahedron(Vec3(0, 0, -1));
  const Index base = static_cast<Index>(mesh.vertices.size());
  for (int v = 0; v < 3; ++v) mesh.vertices.push_back(second.vertices[static_cast<std::size_t>(v)]);
  for (auto tri : second.triangles) {
    for (Index& v : tri) v = v == 3 ? 0 : base + v;
    mesh.triangles.push_back(tri);
  }
  const MeshAnalysis a = analyse_mesh(mesh);
  EXPECT_EQ(a.boundary_edges, 0);
  EXPECT_EQ(a.non_manifold_edges, 0);
  EXPECT_EQ(a.non_manifold_vertices, 1);
  EXPECT_FALSE(a.closed_manifold);
  EXPECT_TRUE(a.consistently_oriented);
  ASSERT_EQ(a.components.size(), 2u);
  EXPECT_NEAR(a.components[0].volume, 1.0 / 6.0, exact);
  EXPECT_NEAR(a.components[1].volume, 1.0 / 6.0, exact);
  EXPECT_NEAR(a.volume, 1.0 / 3.0, exact);
}

TEST(MeshAnalysis, EmptyMeshIsVacuouslyClosed) {
  const MeshAnalysis a = analyse_mesh(TriangleMesh{});
  EXPECT_TRUE(a.closed_manifold);
  EXPECT_TRUE(a.consistently_oriented);
  EXPECT_TRUE(a.components.empty());
  EXPECT_EQ(a.euler_characteristic, 0);
}

TEST(MeshAnalysis, DegenerateTriangleIsCountedAndOutOfRangeVertexRejected) {
  TriangleMesh mesh = tetrahedron();
  mesh.triangles.push_back({1, 1, 2});
  const MeshAnalysis a = analyse_mesh(mesh);
  EXPECT_EQ(a.degenerate_triangles, 1);
  EXPECT_FALSE(a.closed_manifold);
  mesh.triangles.back() = {0, 1, 4};
  EXPECT_THROW(analyse_mesh(mesh), std::invalid_argument);
}

}  // namespace
}  // namespace sphcut
