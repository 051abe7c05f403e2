#pragma once
// A flat-shaded triangle mesh as the renderer draws it: every triangle has its own three
// vertices, each with the triangle's unit normal. No GL in here.
#include <vector>

#include "camera.hpp"

namespace sphcut::viewer {

struct LitMesh {
  std::vector<Vec3f> positions;
  std::vector<Vec3f> normals;  // (positions) unit
  std::vector<unsigned> indices;

  // Appends the triangle (a, b, c) with its normal pointing away from `inside` (a point of
  // the solid it bounds).
  void triangle(const Vec3f& a, const Vec3f& b, const Vec3f& c, const Vec3f& inside);
  // Appends the planar quad (a, b, c, d), in order around it, as two triangles.
  void quad(const Vec3f& a, const Vec3f& b, const Vec3f& c, const Vec3f& d, const Vec3f& inside);
};

}  // namespace sphcut::viewer
