#include "sphcut/core/pair_operator.hpp"

#include <Eigen/Dense>
#include <stdexcept>

#include "sphcut/core/model.hpp"

namespace sphcut {
namespace {

using Vec9 = Eigen::Matrix<Real, 9, 1>;
using Mat9 = Eigen::Matrix<Real, 9, 9>;

// Unknowns in the order d/dx, d/dy, d/dz, d2/dx2, d2/dy2, d2/dz2, d2/dxdy, d2/dxdz, d2/dydz;
// the Taylor monomials that multiply them for the offset r = xi_b - xi_a.
Vec9 taylor_monomials(const Vec3& r) {
  Vec9 m;
  m << r.x(), r.y(), r.z(), 0.5 * r.x() * r.x(), 0.5 * r.y() * r.y(), 0.5 * r.z() * r.z(),
      r.x() * r.y(), r.x() * r.z(), r.y() * r.z();
  return m;
}

Vec9 test_functions(const Vec3& gradient, const Mat3& hessian) {
  Vec9 t;
  t << gradient, hessian(0, 0), hessian(1, 1), hessian(2, 2), hessian(0, 1), hessian(0, 2),
      hessian(1, 2);
  return t;
}

Mat3 symmetric_from(const Vec9& g) {
  Mat3 h;
  h << g[3], g[6], g[7], g[6], g[4], g[8], g[7], g[8], g[5];
  return h;
}

}  // namespace

void pair_weights(OperatorKind kind, const M5Kernel& kernel, Real spacing, const Vec3& center,
                  const std::vector<Vec3>& neighbors, Real volume,
                  std::vector<PairWeights>& weights) {
  const std::size_t n = neighbors.size();
  weights.resize(n);

  // Eq. 2.4: the factor that makes sum_b V_b W_ab = 1 scales the derivatives too.
  Real sum = volume * kernel.value(0);
  for (const Vec3& xb : neighbors) sum += volume * kernel.value((center - xb).norm());
  const Real normalisation = 1.0 / sum;

  // The moment system is set up in units of the spacing so that its condition number
  // does not depend on the scene's length unit.
  Mat9 moments = Mat9::Zero();
  std::vector<Vec9> tests(n);
  for (std::size_t b = 0; b < n; ++b) {
    const Vec3 r_ab = center - neighbors[b];
    tests[b] = volume * normalisation * test_functions(kernel.gradient(r_ab), kernel.hessian(r_ab));
    moments += tests[b] * taylor_monomials(-r_ab / spacing).transpose();
  }
  const Eigen::FullPivLU<Mat9> lu(moments);
  if (lu.rank() < 9) {
    throw std::runtime_error(
        "operator: a particle's stencil has too few neighbours in general position to fit "
        "gradient and Hessian (Taylor moment matrix is singular)");
  }
  const Mat9 inverse = lu.inverse();
  const Real s1 = 1.0 / spacing, s2 = s1 * s1;
  for (std::size_t b = 0; b < n; ++b) {
    const Vec9 g = inverse * tests[b];
    weights[b].gradient = s1 * g.head<3>();
    if (kind != OperatorKind::Thesis) {
      weights[b].hessian = s2 * symmetric_from(g);
    } else {
      const Vec3 r_ab = center - neighbors[b];
      weights[b].hessian = volume * normalisation * kernel.hessian(r_ab);
    }
  }
}

Mat3 navier_block(const Mat3& h, const LameParameters& lame) {
  return (lame.lambda + lame.mu) * h + lame.mu * h.trace() * Mat3::Identity();
}

}  // namespace sphcut
