#include "blade_mesh.hpp"

#include <array>

namespace sphcut::viewer {

BladeMesh blade_mesh(const Vec3f& tip, const Vec3f& edge_in, const Vec3f& side_in, float length,
                     const BladeShape& shape) {
  const Vec3f edge = edge_in.normalized();
  Vec3f side = side_in - edge.dot(side_in) * edge;
  side = side.norm() > 1e-6f ? side.normalized() : edge.unitOrthogonal();
  const Vec3f across = edge.cross(side);  // the blade's thickness direction
  const float width = shape.width * length, thickness = shape.thickness * length;

  // Cross-sections along the edge: the edge point E, the back's two corners P (+across)
  // and M (-across); the back narrows (and thins) towards the tip.
  struct Section {
    Vec3f e, p, m;
  };
  const std::array<float, 3> at = {0.0f, shape.point, 1.0f};
  const std::array<float, 3> w = {shape.tip_width, 1.0f, 1.0f};
  std::array<Section, 3> s;
  for (std::size_t i = 0; i < 3; ++i) {
    const Vec3f e = tip + at[i] * length * edge;
    const Vec3f back = e + w[i] * width * side;
    s[i] = {e, back + 0.5f * w[i] * thickness * across, back - 0.5f * w[i] * thickness * across};
  }
  BladeMesh mesh;
  LitMesh& b = mesh.blade;
  for (std::size_t i = 0; i + 1 < s.size(); ++i) {
    const Section& a = s[i];
    const Section& c = s[i + 1];
    const Vec3f inside = (a.e + a.p + a.m + c.e + c.p + c.m) / 6.0f;
    b.quad(a.e, c.e, c.p, a.p, inside);  // the flank on the +across side
    b.quad(a.e, a.m, c.m, c.e, inside);  // the flank on the -across side
    b.quad(a.p, c.p, c.m, a.m, inside);  // the back
  }
  const Vec3f centre = (s[1].e + s[1].p + s[1].m + s[2].e + s[2].p + s[2].m) / 6.0f;
  b.triangle(s[0].e, s[0].p, s[0].m, centre);  // the point's face
  b.triangle(s[2].e, s[2].p, s[2].m, centre);  // under the handle

  // The handle: a box along the edge beyond its end, over the middle of the blade's width,
  // thicker than the blade.
  const Vec3f base = tip + length * edge;
  const Vec3f u = shape.handle * length * edge, v = 0.8f * width * side,
              t = 2.5f * thickness * across;
  const Vec3f o = base + 0.1f * width * side - 0.5f * t;
  const Vec3f inside = o + 0.5f * (u + v + t);
  LitMesh& h = mesh.handle;
  h.quad(o, o + u, o + u + v, o + v, inside);
  h.quad(o + t, o + t + v, o + t + u + v, o + t + u, inside);
  h.quad(o, o + t, o + t + u, o + u, inside);
  h.quad(o + v, o + v + u, o + v + u + t, o + v + t, inside);
  h.quad(o, o + v, o + v + t, o + t, inside);
  h.quad(o + u, o + u + t, o + u + t + v, o + u + v, inside);
  return mesh;
}

}  // namespace sphcut::viewer
