#include "sphcut/core/hyperelastic.hpp"

#include <Eigen/Dense>
#include <Eigen/SVD>
#include <stdexcept>

namespace sphcut {
namespace {

Mat3 hooke(const LameParameters& l, const Mat3& e) {
  return l.lambda * e.trace() * Mat3::Identity() + 2.0 * l.mu * e;
}

Mat3 cofactor(const Mat3& f) {
  Mat3 c;
  c.col(0) = f.col(1).cross(f.col(2));
  c.col(1) = f.col(2).cross(f.col(0));
  c.col(2) = f.col(0).cross(f.col(1));
  return c;
}

struct NeoHookeanParameters {
  Real mu, lambda, alpha;
};
NeoHookeanParameters neo_hookean(const LameParameters& l) {
  const Real lambda = l.lambda + l.mu;
  return {l.mu, lambda, 1.0 + l.mu / lambda};
}

void require_nonlinear(MaterialModel model) {
  if (model == MaterialModel::Linear)
    throw std::logic_error("hyperelastic: the linear model is the compiled operator");
}

}  // namespace

Mat3 polar_rotation(const Mat3& f) {
  const Eigen::JacobiSVD<Mat3> svd(f, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 u = svd.matrixU();
  const Mat3& v = svd.matrixV();
  if ((u * v.transpose()).determinant() < 0) u.col(2) = -u.col(2);  // smallest sigma last
  return u * v.transpose();
}

Mat3 first_piola_stress(MaterialModel model, const LameParameters& lame, Real relaxation_time,
                        const Mat3& f, const Mat3& f_rate) {
  require_nonlinear(model);
  const Mat3 r = polar_rotation(f);
  Mat3 strain = Mat3::Zero();  // the elastic part, corotational only
  if (model == MaterialModel::Corotational) {
    const Mat3 s = r.transpose() * f;
    strain = 0.5 * (s + s.transpose()) - Mat3::Identity();
  }
  if (relaxation_time > 0) {
    const Mat3 rate = r.transpose() * f_rate;
    strain += relaxation_time * 0.5 * (rate + rate.transpose());
  }
  Mat3 p = r * hooke(lame, strain);
  if (model == MaterialModel::NeoHookean) {
    const NeoHookeanParameters n = neo_hookean(lame);
    p += n.mu * f + n.lambda * (f.determinant() - n.alpha) * cofactor(f);
  }
  return p;
}

Real strain_energy_density(MaterialModel model, const LameParameters& lame, const Mat3& f) {
  require_nonlinear(model);
  if (model == MaterialModel::Corotational) {
    const Mat3 r = polar_rotation(f);
    const Mat3 s = r.transpose() * f;
    const Real t = s.trace() - 3.0;
    return lame.mu * (f - r).squaredNorm() + 0.5 * lame.lambda * t * t;
  }
  const NeoHookeanParameters n = neo_hookean(lame);
  const Real j = f.determinant() - n.alpha;
  const Real rest = 1.0 - n.alpha;
  return 0.5 * n.mu * (f.squaredNorm() - 3.0) + 0.5 * n.lambda * (j * j - rest * rest);
}

}  // namespace sphcut
