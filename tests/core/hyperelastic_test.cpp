#include "sphcut/core/hyperelastic.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

namespace sphcut {
namespace {

const LameParameters kLame{1.2, 0.8};
const Mat3 kStretch =
    (Mat3() << 1.2, 0.1, -0.05, 0.1, 0.9, 0.08, -0.05, 0.08, 1.05).finished();  // symmetric
const Mat3 kRotation = Eigen::AngleAxisd(1.1, Vec3(1, 2, -0.5).normalized()).toRotationMatrix();
const Mat3 kGeneral = (Mat3() << 1.1, 0.3, -0.2, -0.1, 0.8, 0.25, 0.15, -0.3, 1.3).finished();

std::string model_name(const ::testing::TestParamInfo<MaterialModel>& p) {
  return material_model_name(p.param);
}

class Models : public ::testing::TestWithParam<MaterialModel> {};

TEST(PolarRotation, RecoversTheRotationOfRS) {
  EXPECT_LT((polar_rotation(kRotation * kStretch) - kRotation).norm(), 1e-13);
}

TEST(PolarRotation, IsARotationForAnInvertedCell) {
  const Mat3 inverted = kGeneral * Vec3(1, 1, -1).asDiagonal();
  ASSERT_LT(inverted.determinant(), 0);
  const Mat3 r = polar_rotation(inverted);
  EXPECT_NEAR(r.determinant(), 1.0, 1e-13);
  EXPECT_LT((r.transpose() * r - Mat3::Identity()).norm(), 1e-13);
}

TEST_P(Models, RestIsStressFreeAndEnergyFree) {
  EXPECT_LT(first_piola_stress(GetParam(), kLame, 0.0, Mat3::Identity(), Mat3::Zero()).norm(),
            1e-15);
  EXPECT_NEAR(strain_energy_density(GetParam(), kLame, Mat3::Identity()), 0.0, 1e-15);
}

// P = dpsi/dF: central differences with step 1e-6 are accurate to ~1e-12 (truncation
// 1e-12 |psi'''|, round-off 1e-16 / 1e-6); 1e-8 leaves a wide margin.
TEST_P(Models, StressIsTheEnergyGradient) {
  const Mat3 p = first_piola_stress(GetParam(), kLame, 0.0, kGeneral, Mat3::Zero());
  const Real step = 1e-6;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      Mat3 plus = kGeneral, minus = kGeneral;
      plus(i, j) += step;
      minus(i, j) -= step;
      const Real fd = (strain_energy_density(GetParam(), kLame, plus) -
                       strain_energy_density(GetParam(), kLame, minus)) /
                      (2 * step);
      EXPECT_NEAR(p(i, j), fd, 1e-8) << i << ", " << j;
    }
}

// Frame indifference: P(Q F, Q dF) = Q P(F, dF), psi(Q F) = psi(F), to round-off.
TEST_P(Models, TurnsWithTheBody) {
  const Mat3 rate = 0.3 * kStretch;
  const Mat3 p = first_piola_stress(GetParam(), kLame, 0.5, kGeneral, rate);
  const Mat3 q = first_piola_stress(GetParam(), kLame, 0.5, kRotation * kGeneral, kRotation * rate);
  EXPECT_LT((q - kRotation * p).norm(), 1e-13);
  EXPECT_NEAR(strain_energy_density(GetParam(), kLame, kRotation * kGeneral),
              strain_energy_density(GetParam(), kLame, kGeneral), 1e-13);
}

// A rigid rotation rate (dF/dt = W F, W skew) is not damped.
TEST_P(Models, RigidRotationRateIsNotDamped) {
  Mat3 w;
  w << 0, -0.4, 0.2, 0.4, 0, -0.1, -0.2, 0.1, 0;
  const Mat3 f = kRotation;
  EXPECT_LT(first_piola_stress(GetParam(), kLame, 2.0, f, w * f).norm(), 1e-13);
}

// Small strains: P(I + eps H) / eps -> lambda tr(H) I + mu (H + H^T), error O(eps); with
// eps = 1e-6 the relative error is ~1e-6, checked to 1e-5.
TEST_P(Models, LinearisesToHooke) {
  const Mat3 h = kGeneral - Mat3::Identity() + 0.2 * kStretch;
  const Real eps = 1e-6;
  const Mat3 hooke = kLame.lambda * h.trace() * Mat3::Identity() + kLame.mu * (h + h.transpose());
  const Mat3 p =
      first_piola_stress(GetParam(), kLame, 0.0, Mat3::Identity() + eps * h, Mat3::Zero()) / eps;
  EXPECT_LT((p - hooke).norm(), 1e-5 * hooke.norm());
  // And the damping: Kelvin-Voigt T sigma(sym dF/dt) at rest.
  const Mat3 v = first_piola_stress(GetParam(), kLame, 0.5, Mat3::Identity(), h);
  EXPECT_LT((v - 0.5 * hooke).norm(), 1e-13);
}

INSTANTIATE_TEST_SUITE_P(Nonlinear, Models,
                         ::testing::Values(MaterialModel::Corotational, MaterialModel::NeoHookean),
                         model_name);

TEST(Hyperelastic, LinearModelIsRefused) {
  EXPECT_THROW(first_piola_stress(MaterialModel::Linear, kLame, 0, Mat3::Identity(), Mat3::Zero()),
               std::logic_error);
}

}  // namespace
}  // namespace sphcut
