#pragma once
// The kernels of the organ's density field (thesis Eq. 2.8): the cone of thesis Eq. 2.9
// and the quartic spline M5 of the simulation (core/kernel.hpp). Both are normalised in
// 3D (integral 1) and vanish for r >= R, R = support_ratio * dx. With particle masses
// m_b = dx^3 (rho_init = 1) the density inside an undeformed lattice is 1 up to a small
// ripple, so the iso-value is a fraction of 1.
//
// Measured (display_kernel_test.cpp recomputes both tables): the lattice-sum density
// inside an infinite cubic lattice (min / max over the unit cell, sampled on 17^3 points of
// its symmetric eighth), and the bumps of a flat face at iso 0.8 (spread of the iso height
// over the face, 5 x 5 samples of the lateral quarter-cell, in dx):
//
//   support_ratio   Cone min / max   bumps     M5 min / max     bumps
//   1.00            0.892 / 1.119    0.191     0.025 / 3.575    0.301
//   1.25            0.925 / 1.202    0.126     0.354 / 1.878    0.316
//   1.50            0.938 / 1.043    0.082     0.735 / 1.273    0.189
//   2.00            0.989 / 1.031    0.046     0.991 / 1.009    0.011
//   2.50            0.991 / 1.008    0.075     0.9998 / 1.0005  0.001
//
// Default: the cone at support_ratio 1.5. Its interior stays well above iso 0.8 (min
// 0.938: no interior holes even stretched by 15 %), and it is the smallest cone support
// whose ripple stays within -6 / +4 % and whose face bumps stay under a tenth of a spacing
// (1 and 1.25 ripple by up to 20 % with bumps of 0.13 to 0.19 dx); it sums about 14
// particles per grid point. M5 below 2 has interior holes at iso 0.8 (min 0.735 at 1.5).
// M5 at 2 gives an almost flat face (bumps 0.011 dx) at about 2.4 times the particles per
// point and a costlier kernel (density_field_benchmark: 2.5 to 4 times the time of the
// default); choose it when smoothness matters more than time. For mode NearIso: the cone's
// interior dips to 0.938, so a band reaching above it (the thesis's 0.8 + 0.19) would
// recompute much of the interior every update.
#include <cmath>
#include <cstdint>

#include "sphcut/core/kernel.hpp"
#include "sphcut/core/types.hpp"

namespace sphcut {

enum class DisplayKernelKind : std::uint8_t {
  Cone,  // thesis Eq. 2.9, W(r) = (3/pi) (1 - r/R) / R^3: one square root, no polynomial
  M5,    // core/kernel.hpp with h = R / 2.5: C2-smooth, costlier
};

const char* to_string(DisplayKernelKind kind);

class DisplayKernel {
 public:
  // Throws std::invalid_argument unless support_radius is positive and finite.
  DisplayKernel(DisplayKernelKind kind, Real support_radius);

  DisplayKernelKind kind() const { return kind_; }
  Real support_radius() const { return radius_; }
  Real support_radius_squared() const { return radius_squared_; }

  // W at distance r (0 for r >= R).
  Real value(Real r) const { return r < radius_ ? value_inside(r) : 0.0; }
  // W at squared distance r2: compares r2 first and takes the square root only inside the
  // support, where most candidate pairs of a cell search are not.
  Real value_squared(Real r2) const {
    return r2 < radius_squared_ ? value_inside(std::sqrt(r2)) : 0.0;
  }
  // W for 0 <= r < R (no support test).
  Real value_inside(Real r) const {
    return kind_ == DisplayKernelKind::Cone ? cone_scale_ * (1.0 - r * inverse_radius_)
                                            : m5_.value(r);
  }
  // max |dW/dr| over r (a Lipschitz constant, for error bounds of incremental updates).
  Real max_slope() const { return max_slope_; }

 private:
  DisplayKernelKind kind_;
  Real radius_;
  Real radius_squared_;
  Real inverse_radius_;
  Real cone_scale_;  // 3 / (pi R^3)
  Real max_slope_;
  M5Kernel m5_;
};

// For a semi-infinite undeformed lattice (layers at z = 0, -dx, -2dx, ...; material face
// at z = +dx/2, masses dx^3), the distance from the material face inward to the outermost
// height where the laterally averaged density equals iso (negative if that lies outside
// the face). Averaging the kernel over a layer gives a 1D profile
// P(zeta) = 2 pi int_{|zeta|}^R W(r) r dr (Gauss-Legendre, exact for both kernels), the
// layers are summed and the crossing found by bisection. Moving the extracted surface out
// by this distance puts it on the material face. Throws std::invalid_argument for a bad
// kernel or dx, or an iso that is not positive or is never reached.
Real planar_face_offset(DisplayKernelKind kind, Real support_ratio, Real dx, Real iso);

}  // namespace sphcut
