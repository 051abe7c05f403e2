#include "sphcut/surface/display_kernel.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "sphcut/core/kernel.hpp"

namespace sphcut {
namespace {

constexpr DisplayKernelKind kinds[] = {DisplayKernelKind::Cone, DisplayKernelKind::M5};
constexpr double ratios[] = {1.0, 1.25, 1.5, 2.0, 2.5};

// Lattice-sum density sum_n dx^3 W(x - n dx) of an infinite lattice at x.
double lattice_density(const DisplayKernel& kernel, double dx, const Vec3& x) {
  const int reach = static_cast<int>(std::ceil(kernel.support_radius() / dx)) + 1;
  double sum = 0;
  for (int k = -reach; k <= reach; ++k)
    for (int j = -reach; j <= reach; ++j)
      for (int i = -reach; i <= reach; ++i)
        sum += kernel.value_squared((x - dx * Vec3(i, j, k)).squaredNorm());
  return dx * dx * dx * sum;
}

struct Ripple {
  double min, max;
};

// Min and max over the symmetric eighth [0, dx/2]^3 of the unit cell (the lattice's
// mirror symmetries give the rest), 17 samples per axis: corners, edge midpoints, face
// and cell centres are among them.
Ripple lattice_ripple(DisplayKernelKind kind, double ratio) {
  const double dx = 1.0;
  const DisplayKernel kernel(kind, ratio * dx);
  Ripple r{1e300, -1e300};
  const int samples = 17;
  for (int k = 0; k < samples; ++k)
    for (int j = 0; j < samples; ++j)
      for (int i = 0; i < samples; ++i) {
        const Vec3 x = 0.5 * dx / (samples - 1) * Vec3(i, j, k);
        const double rho = lattice_density(kernel, dx, x);
        r.min = std::min(r.min, rho);
        r.max = std::max(r.max, rho);
      }
  return r;
}

TEST(DisplayKernel, IntegratesToOneIn3D) {
  // Radial midpoint rule on 4 pi r^2 W(r): both kernels are smooth inside (0, R) piece by
  // piece, so 20000 cells leave an error below 1e-8.
  for (const DisplayKernelKind kind : kinds) {
    for (const double radius : {0.3, 1.0, 2.7}) {
      const DisplayKernel kernel(kind, radius);
      const int cells = 20000;
      const double dr = radius / cells;
      double sum = 0;
      for (int i = 0; i < cells; ++i) {
        const double r = (i + 0.5) * dr;
        sum += 4 * std::numbers::pi * r * r * kernel.value(r) * dr;
      }
      EXPECT_NEAR(sum, 1.0, 1e-8) << to_string(kind) << " R = " << radius;
    }
  }
}

TEST(DisplayKernel, ConeIsThesisEquation29) {
  const double radius = 1.7;
  const DisplayKernel cone(DisplayKernelKind::Cone, radius);
  const double c = 3 / std::numbers::pi / std::pow(radius, 3);
  for (const double r : {0.0, 0.2, 0.85, 1.6}) {
    EXPECT_NEAR(cone.value(r), c * (1 - r / radius), 1e-15 * c);
    EXPECT_DOUBLE_EQ(cone.value_squared(r * r), cone.value(r));
  }
  EXPECT_EQ(cone.value(radius), 0.0);
  EXPECT_EQ(cone.value_squared(radius * radius), 0.0);
  EXPECT_EQ(cone.value(5.0), 0.0);
  EXPECT_DOUBLE_EQ(cone.max_slope(), c / radius);
}

TEST(DisplayKernel, M5IsTheCoreSplineWithSupportR) {
  const double radius = 1.9;
  const DisplayKernel m5(DisplayKernelKind::M5, radius);
  const M5Kernel core(radius / 2.5);
  for (const double r : {0.0, 0.3, 0.7, 1.2, 1.89, 1.9, 2.5}) {
    EXPECT_EQ(m5.value(r), core.value(r)) << r;
  }
}

TEST(DisplayKernel, MaxSlopeBoundsTheDerivative) {
  // Central differences (step 1e-6 R: truncation ~1e-12) never exceed max_slope.
  for (const DisplayKernelKind kind : kinds) {
    const double radius = 1.3;
    const DisplayKernel kernel(kind, radius);
    double steepest = 0;
    for (int i = 1; i < 999; ++i) {
      const double r = radius * i / 1000.0, e = 1e-6 * radius;
      steepest = std::max(steepest, std::abs(kernel.value(r + e) - kernel.value(r - e)) / (2 * e));
    }
    EXPECT_LE(steepest, kernel.max_slope() * (1 + 1e-9)) << "the cone's slope is exact";
    EXPECT_GE(steepest, 0.98 * kernel.max_slope()) << "bound no tighter than its 1 % margin";
  }
}

TEST(DisplayKernel, RejectsBadSupport) {
  EXPECT_THROW(DisplayKernel(DisplayKernelKind::Cone, 0.0), std::invalid_argument);
  EXPECT_THROW(DisplayKernel(DisplayKernelKind::M5, -1.0), std::invalid_argument);
  EXPECT_THROW(DisplayKernel(DisplayKernelKind::Cone, std::nan("")), std::invalid_argument);
  EXPECT_THROW(DisplayKernel(static_cast<DisplayKernelKind>(7), 1.0), std::invalid_argument);
}

// The table of display_kernel.hpp, measured again (4 decimals there, so 6e-5 here).
TEST(DisplayKernel, LatticeRippleIsTheDocumentedOne) {
  const Ripple documented[2][5] = {
      {{0.8920, 1.1188}, {0.9245, 1.2015}, {0.9380, 1.0430}, {0.9889, 1.0309}, {0.9907, 1.0077}},
      {{0.0250, 3.5748}, {0.3543, 1.8780}, {0.7347, 1.2728}, {0.9910, 1.0089}, {0.9998, 1.0005}}};
  for (int k = 0; k < 2; ++k) {
    for (int r = 0; r < 5; ++r) {
      const Ripple measured = lattice_ripple(kinds[k], ratios[r]);
      std::printf("%-4s support_ratio %.2f: lattice density min %.4f max %.4f\n",
                  to_string(kinds[k]), ratios[r], measured.min, measured.max);
      EXPECT_NEAR(measured.min, documented[k][r].min, 6e-5);
      EXPECT_NEAR(measured.max, documented[k][r].max, 6e-5);
    }
  }
}

TEST(DisplayKernel, InteriorOfAFiniteLatticeStaysWithinTheRipple) {
  // The default (cone, 1.5): random points at least R inside a 10^3 lattice see the
  // infinite lattice; the sampled min/max bound them up to the sampling (2e-3: the 17^3
  // sample misses the extremes by at most the variation over 1/32 cell).
  const double dx = 0.37, radius = 1.5 * dx;
  const DisplayKernel kernel(DisplayKernelKind::Cone, radius);
  const Ripple ripple = lattice_ripple(DisplayKernelKind::Cone, 1.5);
  std::vector<Vec3> lattice;
  for (int k = 0; k < 10; ++k)
    for (int j = 0; j < 10; ++j)
      for (int i = 0; i < 10; ++i) lattice.push_back(dx * Vec3(i, j, k));
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> inside(radius, 9 * dx - radius);
  for (int sample = 0; sample < 200; ++sample) {
    const Vec3 x(inside(rng), inside(rng), inside(rng));
    double rho = 0;
    for (const Vec3& b : lattice) rho += dx * dx * dx * kernel.value_squared((x - b).squaredNorm());
    EXPECT_GE(rho, ripple.min - 2e-3);
    EXPECT_LE(rho, ripple.max + 2e-3);
    EXPECT_GT(rho, 0.8) << "no interior hole at the default iso";
  }
}

// Height above the top layer z = 0 of the outermost crossing of `iso` by the density of
// the semi-infinite lattice (layers z <= 0) on the vertical line through (x, y); NaN if
// the density never reaches iso between z = R and z = -R - dx.
double iso_height(const DisplayKernel& kernel, double dx, double x, double y, double iso) {
  const double radius = kernel.support_radius();
  const int reach = static_cast<int>(std::ceil(radius / dx)) + 1;
  const auto rho = [&](double z) {
    double sum = 0;
    for (int layer = 0; z + layer * dx < radius; ++layer)
      for (int j = -reach; j <= reach; ++j)
        for (int i = -reach; i <= reach; ++i)
          sum += kernel.value_squared(Vec3(x - i * dx, y - j * dx, z + layer * dx).squaredNorm());
    return dx * dx * dx * sum;
  };
  double outside = radius;
  for (double z = radius - dx / 16; z >= -radius - dx; z -= dx / 16) {
    if (rho(z) < iso) {
      outside = z;
      continue;
    }
    double inside = z;
    for (int it = 0; it < 40; ++it) {
      const double mid = 0.5 * (inside + outside);
      (rho(mid) >= iso ? inside : outside) = mid;
    }
    return 0.5 * (inside + outside);
  }
  return std::nan("");
}

// The surface bumps of a flat face at iso 0.8 (the other half of choosing the default):
// the spread of the iso height over a 5 x 5 sample of [0, dx/2]^2 (the lateral symmetric
// quarter-cell), documented in display_kernel.hpp.
TEST(DisplayKernel, PlanarFaceBumpsAreTheDocumentedOnes) {
  const double documented[2][5] = {{0.1913, 0.1262, 0.0818, 0.0463, 0.0748},
                                   {0.3007, 0.3158, 0.1894, 0.0109, 0.0013}};
  for (int k = 0; k < 2; ++k) {
    for (int r = 0; r < 5; ++r) {
      const DisplayKernel kernel(kinds[k], ratios[r]);
      double low = 1e300, high = -1e300;
      for (int b = 0; b < 5; ++b)
        for (int a = 0; a < 5; ++a) {
          const double z = iso_height(kernel, 1.0, a / 8.0, b / 8.0, 0.8);
          low = std::min(low, z);
          high = std::max(high, z);
        }
      std::printf("%-4s support_ratio %.2f: iso 0.8 face height %.4f .. %.4f, bumps %.4f dx\n",
                  to_string(kinds[k]), ratios[r], low, high, high - low);
      EXPECT_NEAR(high - low, documented[k][r], 5e-5);  // 4 decimals documented
    }
  }
}

// Brute force: the laterally averaged density of layers z = 0, -dx, ... at height z by a
// 3D lattice sum, averaged over an n x n midpoint sample of the lateral unit cell.
double brute_averaged_density(const DisplayKernel& kernel, double dx, double z, int n) {
  const int reach = static_cast<int>(std::ceil(kernel.support_radius() / dx)) + 1;
  double sum = 0;
  for (int b = 0; b < n; ++b)
    for (int a = 0; a < n; ++a) {
      const double x = (a + 0.5) * dx / n, y = (b + 0.5) * dx / n;
      for (int layer = 0; z + layer * dx < kernel.support_radius(); ++layer)
        for (int j = -reach; j <= reach; ++j)
          for (int i = -reach; i <= reach; ++i)
            sum += kernel.value_squared(Vec3(x - i * dx, y - j * dx, z + layer * dx).squaredNorm());
    }
  return dx * dx * dx * sum / (n * n);
}

TEST(DisplayKernel, PlanarFaceOffsetMatchesBruteForceLatticeSum) {
  const double dx = 0.8;
  for (const DisplayKernelKind kind : kinds) {
    for (const double ratio : {1.5, 2.0, 2.5}) {
      for (const double iso : {0.5, 0.8}) {
        const double offset = planar_face_offset(kind, ratio, dx, iso);
        const DisplayKernel kernel(kind, ratio * dx);
        // Bisection on the brute-force profile between z = -R/2 (dense) and z = R (empty).
        double inside = -0.5 * ratio * dx, outside = ratio * dx;
        for (int it = 0; it < 40; ++it) {
          const double mid = 0.5 * (inside + outside);
          (brute_averaged_density(kernel, dx, mid, 24) >= iso ? inside : outside) = mid;
        }
        const double brute = 0.5 * dx - 0.5 * (inside + outside);
        std::printf("%-4s ratio %.2f iso %.2f: face offset %.5f dx (brute force %.5f dx)\n",
                    to_string(kind), ratio, iso, offset / dx, brute / dx);
        // 24^2 lateral samples of a kinked kernel: the aliasing error of the average stays
        // below 1e-4 in density, 1e-4 dx in height for profiles of slope ~1/R.
        EXPECT_NEAR(offset, brute, 1e-4 * dx) << to_string(kind) << " " << ratio << " " << iso;
      }
    }
  }
}

TEST(DisplayKernel, PlanarFaceOffsetScalesAndRejectsBadInput) {
  const double unit = planar_face_offset(DisplayKernelKind::Cone, 1.5, 1.0, 0.8);
  EXPECT_GT(unit, 0) << "iso 0.8 lies inside the face (where the density is about 0.5)";
  EXPECT_LT(unit, 1.5) << "and within R of it";
  EXPECT_NEAR(planar_face_offset(DisplayKernelKind::Cone, 1.5, 0.25, 0.8), 0.25 * unit, 1e-12);
  EXPECT_THROW(planar_face_offset(DisplayKernelKind::Cone, 1.5, 1.0, 1.5), std::invalid_argument);
  EXPECT_THROW(planar_face_offset(DisplayKernelKind::Cone, 1.5, 1.0, 0.0), std::invalid_argument);
  EXPECT_THROW(planar_face_offset(DisplayKernelKind::Cone, 0.0, 1.0, 0.8), std::invalid_argument);
  EXPECT_THROW(planar_face_offset(DisplayKernelKind::M5, 1.5, -1.0, 0.8), std::invalid_argument);
}

}  // namespace
}  // namespace sphcut
