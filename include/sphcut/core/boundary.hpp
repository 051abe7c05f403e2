#pragma once
// Boundary conditions on the faces of a box, applied through ghost particles (thesis 2.3).
#include <array>
#include <string>

#include "sphcut/core/types.hpp"

namespace sphcut {

// An affine displacement field d(xi) = gradient * xi + offset. A constant displacement
// has a zero gradient; the thesis prestretch d(x) = 0.1 x has gradient(0,0) = 0.1.
struct AffineField {
  Mat3 gradient = Mat3::Zero();
  Vec3 offset = Vec3::Zero();
  Vec3 at(const Vec3& xi) const { return gradient * xi + offset; }
};

enum class FaceType : std::uint8_t {
  StressFree,  // sigma . n = 0 (rule chosen by StressFreeRule)
  Fixed,       // prescribed displacement, linear extrapolation (Eq. 2.23)
};

struct FaceCondition {
  FaceType type = FaceType::StressFree;
  AffineField displacement;  // used when type == Fixed
};

// How stress-free ghosts are filled.
enum class StressFreeRule : std::uint8_t {
  // Ghost = local affine fit of the material near it, constrained so that
  // sigma . n = 0 on the face(s) it lies beyond (and the prescribed value on any fixed
  // face it also lies beyond). Exact for every traction-free affine field, any nu.
  TractionFree,
  // Thesis Eq. 2.24: copy of the nearest boundary particle (average when several are
  // equally near). Enforces only dd/dn = 0, which is traction-free for nu = 0 alone.
  Copy,
};

// Faces in the order -x, +x, -y, +y, -z, +z.
enum class Face : std::uint8_t { MinusX, PlusX, MinusY, PlusY, MinusZ, PlusZ };
constexpr int face_count = 6;
inline int face_axis(int face) { return face / 2; }
inline bool face_is_upper(int face) { return face % 2 == 1; }
const char* face_name(int face);  // "-x", "+x", ...

struct BoxBoundaries {
  std::array<FaceCondition, face_count> faces{};
  StressFreeRule stress_free_rule = StressFreeRule::TractionFree;
};

}  // namespace sphcut
