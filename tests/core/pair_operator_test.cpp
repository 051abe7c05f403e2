#include "sphcut/core/pair_operator.hpp"

#include <gtest/gtest.h>

#include <functional>

#include "sphcut/core/model.hpp"

namespace sphcut {
namespace {

using Field = std::function<double(const Vec3&)>;

struct Stencil {
  std::vector<Vec3> neighbors;
  Vec3 center;
};

// The lattice neighbours of a particle within the kernel support (the full stencil an
// interior particle, or one whose ghosts fill the lattice, has).
Stencil lattice_stencil(double ratio, double dx, const Vec3& center) {
  Stencil s{{}, center};
  const M5Kernel kernel(ratio * dx);
  const int reach = static_cast<int>(std::ceil(2.5 * ratio));
  for (int k = -reach; k <= reach; ++k)
    for (int j = -reach; j <= reach; ++j)
      for (int i = -reach; i <= reach; ++i) {
        const Vec3 r = dx * Vec3(i, j, k);
        if ((i || j || k) && r.norm() < kernel.support_radius()) s.neighbors.push_back(center + r);
      }
  return s;
}

Mat3 hessian_estimate(const Stencil& s, const std::vector<PairWeights>& w, const Field& f) {
  Mat3 h = Mat3::Zero();
  for (std::size_t b = 0; b < s.neighbors.size(); ++b)
    h += w[b].hessian * (f(s.neighbors[b]) - f(s.center));
  return h;
}

Vec3 gradient_estimate(const Stencil& s, const std::vector<PairWeights>& w, const Field& f) {
  Vec3 g = Vec3::Zero();
  for (std::size_t b = 0; b < s.neighbors.size(); ++b)
    g += w[b].gradient * (f(s.neighbors[b]) - f(s.center));
  return g;
}

// Every monomial of degree 1 and 2, with its exact gradient and Hessian.
struct Monomial {
  Field f;
  Vec3 gradient_at_center;  // filled per centre below
  Mat3 hessian;
};

class CorrectedOperatorTest : public ::testing::TestWithParam<double> {};

TEST_P(CorrectedOperatorTest, ReproducesLinearAndQuadraticFieldsExactly) {
  const double ratio = GetParam(), dx = 0.37;
  const Vec3 c(0.3, -1.1, 2.0);
  const Stencil s = lattice_stencil(ratio, dx, c);
  const M5Kernel kernel(ratio * dx);
  std::vector<PairWeights> w;
  pair_weights(OperatorKind::Corrected, kernel, dx, c, s.neighbors, dx * dx * dx, w);
  for (int i = 0; i < 3; ++i) {
    // Linear: x_i has gradient e_i and zero Hessian.
    const Field lin = [i](const Vec3& x) { return x[i]; };
    EXPECT_LT((gradient_estimate(s, w, lin) - Vec3::Unit(i)).norm(), 1e-11);
    EXPECT_LT(hessian_estimate(s, w, lin).norm(), 1e-9);
    for (int j = 0; j < 3; ++j) {
      // Quadratic: x_i x_j has Hessian e_i e_j^T + e_j e_i^T.
      const Field quad = [i, j](const Vec3& x) { return x[i] * x[j]; };
      const Mat3 exact =
          Vec3::Unit(i) * Vec3::Unit(j).transpose() + Vec3::Unit(j) * Vec3::Unit(i).transpose();
      const Vec3 exact_gradient = c[j] * Vec3::Unit(i) + c[i] * Vec3::Unit(j);
      // Round-off: Hessian weights scale as 1/dx^2 and field values as |c|^2 ~ 5, so
      // cancellation leaves ~1e-15 * 5 / dx^2 * (stencil size): bound 1e-9.
      EXPECT_LT((hessian_estimate(s, w, quad) - exact).norm(), 1e-9) << i << j;
      EXPECT_LT((gradient_estimate(s, w, quad) - exact_gradient).norm(), 1e-10) << i << j;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(SmoothingRatios, CorrectedOperatorTest,
                         ::testing::Values(0.75, 1.0, 1.5, 2.0));

TEST(ThesisOperator, CharacterisedDeviationOn26NeighbourStencil) {
  // DESIGN.md section 2 measured the plain operator (Eq. 2.6, normalised kernel) on the
  // 26-neighbour stencil: d2(x^2/2)/dx2 = 1.52, d2(y^2/2)/dx2 = -0.07, d2(xy)/dxdy = 0.73.
  const double dx = 1.0;
  const Vec3 c = Vec3::Zero();
  const Stencil s = lattice_stencil(0.75, dx, c);
  ASSERT_EQ(s.neighbors.size(), 26u);
  std::vector<PairWeights> w;
  pair_weights(OperatorKind::Thesis, M5Kernel(0.75), dx, c, s.neighbors, 1.0, w);
  const Mat3 hx = hessian_estimate(s, w, [](const Vec3& x) { return 0.5 * x.x() * x.x(); });
  const Mat3 hy = hessian_estimate(s, w, [](const Vec3& x) { return 0.5 * x.y() * x.y(); });
  const Mat3 hxy = hessian_estimate(s, w, [](const Vec3& x) { return x.x() * x.y(); });
  // Two decimals, as DESIGN.md reports them.
  EXPECT_NEAR(hx(0, 0), 1.52, 0.005);
  EXPECT_NEAR(hy(0, 0), -0.07, 0.005);
  EXPECT_NEAR(hxy(0, 1), 0.73, 0.005);
}

}  // namespace
}  // namespace sphcut
