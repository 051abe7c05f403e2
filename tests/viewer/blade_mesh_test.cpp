// The scalpel as drawn: a closed solid wedge whose sharp edge is the pose's cutting
// segment, with a handle beyond it, every face lit by its outward normal.
#include "blade_mesh.hpp"

#include <gtest/gtest.h>

#include <algorithm>

namespace sphcut::viewer {
namespace {

// Single-precision geometry of size ~1: a few float epsilons (1e-7) of rounding.
constexpr float tol = 1e-5f;

const Vec3f tip(1, 2, 3), edge = Vec3f(0, 0.6f, 0.8f), side(1, 0, 0);
constexpr float length = 2.0f;

// The signed volume of a closed mesh (divergence theorem); positive when every face's
// winding agrees with its outward normal.
float volume(const LitMesh& m) {
  float v = 0;
  for (std::size_t t = 0; t < m.indices.size(); t += 3) {
    const Vec3f& a = m.positions[m.indices[t]];
    const Vec3f& b = m.positions[m.indices[t + 1]];
    const Vec3f& c = m.positions[m.indices[t + 2]];
    const Vec3f n = m.normals[m.indices[t]];
    // The face's area vector along its lit normal, times its centroid.
    const float area = 0.5f * (b - a).cross(c - a).norm();
    v += area * n.dot((a + b + c) / 3.0f) / 3.0f;
  }
  return v;
}

TEST(BladeMesh, IsASolidWedgeWithItsSharpEdgeOnTheCuttingSegment) {
  const BladeShape shape;
  const BladeMesh mesh = blade_mesh(tip, edge, side, length, shape);
  ASSERT_FALSE(mesh.blade.indices.empty());
  // Every vertex lies between the tip's and the end's planes across the edge, within the
  // blade's width towards `side` and half its thickness across.
  const Vec3f across = edge.cross(side);
  float widest = 0, thickest = 0;
  for (const Vec3f& x : mesh.blade.positions) {
    const Vec3f r = x - tip;
    EXPECT_GE(r.dot(edge), -tol);
    EXPECT_LE(r.dot(edge), length + tol);
    EXPECT_GE(r.dot(side), -tol);
    widest = std::max(widest, r.dot(side));
    thickest = std::max(thickest, std::abs(r.dot(across)));
  }
  EXPECT_NEAR(widest, shape.width * length, tol);
  EXPECT_NEAR(thickest, 0.5f * shape.thickness * length, tol);
  // Where the width is 0 (on the cutting segment) the thickness is 0: the edge is sharp.
  for (const Vec3f& x : mesh.blade.positions) {
    const Vec3f r = x - tip;
    if (std::abs(r.dot(side)) < tol) {
      EXPECT_LT(std::abs(r.dot(across)), tol) << r.transpose();
    }
  }
  // Closed and consistently oriented outwards: the divergence theorem's volume equals the
  // wedge's: a triangular prism of cross-section width * thickness / 2 over the straight
  // part, and a frustum-like point (linear taper of both) over `point`.
  const float w = shape.width * length, t = shape.thickness * length, s = shape.tip_width;
  const float straight = 0.5f * w * t * (1 - shape.point) * length;
  // The section's area scales with the square of the taper: the mean of (s + (1-s) u)^2.
  const float taper = (s * s + s * (1 - s) + (1 - s) * (1 - s) / 3.0f);
  const float pointed = 0.5f * w * t * taper * shape.point * length;
  EXPECT_NEAR(volume(mesh.blade), straight + pointed, 1e-4f * (straight + pointed) + 1e-7f);
}

TEST(BladeMesh, NormalsAreUnitAndFaceOutwards) {
  const BladeMesh mesh = blade_mesh(tip, edge, side, length);
  for (const LitMesh* m : {&mesh.blade, &mesh.handle}) {
    ASSERT_EQ(m->positions.size(), m->normals.size());
    for (const Vec3f& n : m->normals) EXPECT_NEAR(n.norm(), 1.0f, tol);
    EXPECT_GT(volume(*m), 0.0f);
  }
}

TEST(BladeMesh, TheHandleContinuesTheBladeBeyondTheEdgesEnd) {
  const BladeShape shape;
  const BladeMesh mesh = blade_mesh(tip, edge, side, length, shape);
  for (const Vec3f& x : mesh.handle.positions) {
    const float along = (x - tip).dot(edge);
    EXPECT_GE(along, length - tol);
    EXPECT_LE(along, (1 + shape.handle) * length + tol);
  }
  // A box: 12 triangles, its volume length * 0.8 width * 2.5 thickness.
  EXPECT_EQ(mesh.handle.indices.size(), 36u);
  const float v =
      shape.handle * length * 0.8f * shape.width * length * 2.5f * shape.thickness * length;
  EXPECT_NEAR(volume(mesh.handle), v, 1e-4f * v);
}

TEST(BladeMesh, ASideAlongTheEdgeStillGivesABlade) {
  // The camera looking along the edge: side = edge x forward vanishes.
  const BladeMesh mesh = blade_mesh(tip, edge, Vec3f::Zero(), length);
  EXPECT_GT(volume(mesh.blade), 0.0f);
  for (const Vec3f& n : mesh.blade.normals) EXPECT_TRUE(n.allFinite());
}

}  // namespace
}  // namespace sphcut::viewer
