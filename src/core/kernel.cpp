#include "sphcut/core/kernel.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace sphcut {
namespace {

// (c - s)_+ raised to the powers the kernel and its derivatives need.
struct TruncatedPowers {
  Real p2, p3, p4;
};
TruncatedPowers truncated(Real c, Real s) {
  const Real t = c > s ? c - s : 0.0;
  const Real t2 = t * t;
  return {t2, t2 * t, t2 * t2};
}

}  // namespace

M5Kernel::M5Kernel(Real smoothing_length) : h_(smoothing_length) {
  if (!(smoothing_length > 0) || !std::isfinite(smoothing_length)) {
    throw std::invalid_argument("kernel smoothing length must be positive and finite");
  }
  // The integral of (1/24)[...] over R^3 in units of h is 5 pi / 6.
  sigma_ = 6.0 / (5.0 * std::numbers::pi * h_ * h_ * h_);
}

KernelValue M5Kernel::radial(Real q) const {
  const Real s = q / h_;
  if (s >= 2.5) return {0, 0, 0};
  const TruncatedPowers a = truncated(2.5, s), b = truncated(1.5, s), c = truncated(0.5, s);
  const Real w = (a.p4 - 5 * b.p4 + 10 * c.p4) / 24.0;
  const Real dw = (-4 * a.p3 + 20 * b.p3 - 40 * c.p3) / 24.0;
  const Real d2w = (12 * a.p2 - 60 * b.p2 + 120 * c.p2) / 24.0;
  return {sigma_ * w, sigma_ * dw / h_, sigma_ * d2w / (h_ * h_)};
}

Vec3 M5Kernel::gradient(const Vec3& r) const {
  const Real q = r.norm();
  if (q == 0) return Vec3::Zero();
  return radial(q).dw / q * r;
}

Mat3 M5Kernel::hessian(const Vec3& r) const {
  const Real q = r.norm();
  const KernelValue k = radial(q);
  if (q == 0) return k.d2w * Mat3::Identity();  // W'/q -> W''(0) as q -> 0
  const Vec3 e = r / q;
  const Mat3 radial_part = e * e.transpose();
  return k.d2w * radial_part + (k.dw / q) * (Mat3::Identity() - radial_part);
}

}  // namespace sphcut
