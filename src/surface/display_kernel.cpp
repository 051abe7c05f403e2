#include "sphcut/surface/display_kernel.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace sphcut {
namespace {

void require_positive_finite(Real value, const char* name) {
  if (!(value > 0) || !std::isfinite(value)) {
    throw std::invalid_argument(std::string(name) + " must be positive and finite, got " +
                                std::to_string(value));
  }
}

// 5-point Gauss-Legendre on [a, b]: exact for polynomials up to degree 9, so for r W(r)
// of both kernels on each polynomial piece.
template <class F>
Real gauss_legendre_5(const F& f, Real a, Real b) {
  static constexpr std::array<Real, 5> node{0.0, -0.5384693101056831, 0.5384693101056831,
                                            -0.9061798459386640, 0.9061798459386640};
  static constexpr std::array<Real, 5> weight{0.5688888888888889, 0.4786286704993665,
                                              0.4786286704993665, 0.2369268850561891,
                                              0.2369268850561891};
  const Real mid = 0.5 * (a + b), half = 0.5 * (b - a);
  Real sum = 0;
  for (int i = 0; i < 5; ++i) sum += weight[i] * f(mid + half * node[i]);
  return half * sum;
}

// The kernel averaged over a plane at distance zeta: int W(sqrt(rho^2 + zeta^2)) dA
// = 2 pi int_{|zeta|}^R W(r) r dr, integrated piece by piece between the kernel's kinks.
Real layer_profile(const DisplayKernel& kernel, Real zeta) {
  const Real radius = kernel.support_radius();
  const Real from = std::abs(zeta);
  if (from >= radius) return 0;
  // M5's pieces join at r = 0.5 h and 1.5 h (h = R / 2.5); the cone is one piece.
  std::array<Real, 4> breaks{0.0, 0.2 * radius, 0.6 * radius, radius};
  if (kernel.kind() == DisplayKernelKind::Cone) breaks = {0.0, radius, radius, radius};
  const auto integrand = [&](Real r) { return kernel.value_inside(r) * r; };
  Real sum = 0;
  for (std::size_t piece = 0; piece + 1 < breaks.size(); ++piece) {
    const Real a = std::max(from, breaks[piece]), b = breaks[piece + 1];
    if (b > a) sum += gauss_legendre_5(integrand, a, b);
  }
  return 2 * std::numbers::pi * sum;
}

}  // namespace

const char* to_string(DisplayKernelKind kind) {
  switch (kind) {
    case DisplayKernelKind::Cone:
      return "cone";
    case DisplayKernelKind::M5:
      return "m5";
  }
  return "unknown";
}

DisplayKernel::DisplayKernel(DisplayKernelKind kind, Real support_radius)
    : kind_(kind),
      radius_((require_positive_finite(support_radius, "display kernel support radius"),
               support_radius)),
      radius_squared_(radius_ * radius_),
      inverse_radius_(1.0 / radius_),
      cone_scale_(3.0 / (std::numbers::pi * radius_ * radius_ * radius_)),
      max_slope_(0),
      m5_(radius_ / 2.5) {
  if (kind != DisplayKernelKind::Cone && kind != DisplayKernelKind::M5) {
    throw std::invalid_argument("display kernel kind " + std::to_string(int(kind)) +
                                " is not Cone or M5");
  }
  if (kind == DisplayKernelKind::Cone) {
    max_slope_ = cone_scale_ * inverse_radius_;
  } else {
    // |W'| of M5 peaks between its kinks; a fine sample plus a 1 % margin bounds it.
    const int samples = 2000;
    for (int i = 0; i <= samples; ++i) {
      max_slope_ = std::max(max_slope_, std::abs(m5_.radial(radius_ * i / samples).dw));
    }
    max_slope_ *= 1.01;
  }
}

Real planar_face_offset(DisplayKernelKind kind, Real support_ratio, Real dx, Real iso) {
  require_positive_finite(support_ratio, "planar_face_offset support_ratio");
  require_positive_finite(dx, "planar_face_offset dx");
  require_positive_finite(iso, "planar_face_offset iso");
  const DisplayKernel kernel(kind, support_ratio * dx);
  const Real radius = kernel.support_radius();
  // Laterally averaged density at height z: each layer carries mass dx per unit area.
  const auto averaged = [&](Real z) {
    Real sum = 0;
    for (int layer = 0; z + layer * dx < radius; ++layer)
      sum += layer_profile(kernel, z + layer * dx);
    return dx * sum;
  };
  // Walk down from where the density is 0 (z = R) to the first height at or above iso;
  // below z = -R the profile is the periodic interior one, so one more layer suffices.
  const Real step = dx / 64;
  Real outside = radius, inside = radius;
  bool found = false;
  for (Real z = radius; z >= -radius - dx; z -= step) {
    if (averaged(z) >= iso) {
      inside = z;
      found = true;
      break;
    }
    outside = z;
  }
  if (!found) {
    throw std::invalid_argument("planar_face_offset: iso " + std::to_string(iso) +
                                " is above every laterally averaged density of the lattice");
  }
  for (int i = 0; i < 100 && outside - inside > 1e-15 * dx; ++i) {
    const Real mid = 0.5 * (inside + outside);
    (averaged(mid) >= iso ? inside : outside) = mid;
  }
  return 0.5 * dx - 0.5 * (inside + outside);
}

}  // namespace sphcut
