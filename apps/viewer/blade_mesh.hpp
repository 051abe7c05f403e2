#pragma once
// The scalpel as the viewer draws it: a solid blade and its handle. No GL in here.
#include "lit_mesh.hpp"

namespace sphcut::viewer {

// Proportions of the blade, as fractions of its length.
struct BladeShape {
  float width = 0.12f;      // from the edge to the back
  float thickness = 0.02f;  // of the back (the edge is sharp)
  float point = 0.3f;       // the back narrows towards the tip over this much of the length
  float tip_width = 0.3f;   // the width at the tip, as a fraction of `width`
  float handle = 0.4f;      // the handle's length beyond the blade
};

struct BladeMesh {
  LitMesh blade;
  LitMesh handle;
};

// The blade of a pose: its cutting edge is the segment from `tip` along the unit `edge`
// for `length` (the segment the cut surfaces are swept by, cutting/scalpel.hpp); the blade
// is a wedge from that sharp edge to a flat back `width` away towards `side` (made
// orthogonal to the edge), with a point at the tip; the handle, a box, continues the blade
// beyond the edge's end. Every face is lit by its outward normal.
BladeMesh blade_mesh(const Vec3f& tip, const Vec3f& edge, const Vec3f& side, float length,
                     const BladeShape& shape = {});

}  // namespace sphcut::viewer
