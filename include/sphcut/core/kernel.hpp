#pragma once
// The quartic spline M5 (thesis Eq. 2.3), normalised in 3D so that its integral is 1.
// Written as truncated powers, (1/24)[(5/2-s)^4 - 5(3/2-s)^4 + 10(1/2-s)^4], which is
// the same polynomial piece by piece and makes the derivatives exact and short.
#include "sphcut/core/types.hpp"

namespace sphcut {

struct KernelValue {
  Real w;    // W(q)
  Real dw;   // dW/dq
  Real d2w;  // d^2W/dq^2
};

class M5Kernel {
 public:
  explicit M5Kernel(Real smoothing_length);

  Real smoothing_length() const { return h_; }
  // W vanishes for q >= support_radius().
  Real support_radius() const { return 2.5 * h_; }

  KernelValue radial(Real q) const;
  Real value(Real q) const { return radial(q).w; }
  // Gradient with respect to xi_a of W(xi_a - xi_b); r = xi_a - xi_b.
  Vec3 gradient(const Vec3& r) const;
  // Hessian of W(r): W'' r^ r^T + W'/q (I - r^ r^T); at q = 0 the limit W''(0) I.
  Mat3 hessian(const Vec3& r) const;

 private:
  Real h_;
  Real sigma_;  // 6 / (5 pi h^3)
};

}  // namespace sphcut
