#include "sphcut/core/kernel.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace sphcut {
namespace {

TEST(M5Kernel, IntegratesToOneIn3D) {
  // Radial quadrature of 4 pi q^2 W(q) with the midpoint rule; W is C2 piecewise quartic,
  // so 20000 cells leave an error far below 1e-8.
  const M5Kernel kernel(0.75);
  const int cells = 20000;
  const double rmax = kernel.support_radius(), dq = rmax / cells;
  double sum = 0;
  for (int i = 0; i < cells; ++i) {
    const double q = (i + 0.5) * dq;
    sum += 4 * std::numbers::pi * q * q * kernel.value(q) * dq;
  }
  EXPECT_NEAR(sum, 1.0, 1e-8);
}

TEST(M5Kernel, MatchesThesisPiecesAndIsSmooth) {
  // Eq. 2.3 in the middle piece: -s^4/6 + 5 s^3/6 - 5 s^2/4 + 5 s/24 + 55/96 (times sigma).
  const double h = 1.0;
  const M5Kernel kernel(h);
  const double sigma = 6.0 / (5.0 * std::numbers::pi);
  for (double s : {0.6, 1.0, 1.4}) {
    const double piece =
        -std::pow(s, 4) / 6 + 5 * std::pow(s, 3) / 6 - 5 * s * s / 4 + 5 * s / 24 + 55.0 / 96;
    EXPECT_NEAR(kernel.value(s), sigma * piece, 1e-14);
  }
  EXPECT_NEAR(kernel.value(0.0), sigma * 115.0 / 192, 1e-14);
  EXPECT_EQ(kernel.value(2.5), 0.0);
  // Derivatives against central differences (step 1e-5: truncation ~1e-10).
  for (double q : {0.3, 0.5, 0.9, 1.5, 2.0}) {
    const double e = 1e-5;
    EXPECT_NEAR(kernel.radial(q).dw, (kernel.value(q + e) - kernel.value(q - e)) / (2 * e), 1e-8);
    EXPECT_NEAR(kernel.radial(q).d2w, (kernel.radial(q + e).dw - kernel.radial(q - e).dw) / (2 * e),
                1e-7);
  }
}

TEST(M5Kernel, HessianMatchesFiniteDifferencesOfGradient) {
  const M5Kernel kernel(0.9);
  const Vec3 r(0.4, -0.7, 0.25);
  const double e = 1e-6;
  const Mat3 h = kernel.hessian(r);
  for (int j = 0; j < 3; ++j) {
    Vec3 dr = Vec3::Zero();
    dr[j] = e;
    const Vec3 column = (kernel.gradient(r + dr) - kernel.gradient(r - dr)) / (2 * e);
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(h(i, j), column[i], 1e-7);
  }
}

}  // namespace
}  // namespace sphcut
