#include "sphcut/core/model.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include "sphcut/core/integrator.hpp"
#include "sphcut/core/stability.hpp"
#include "sphcut/core/state.hpp"

namespace sphcut {
namespace {

// Acceleration of every material particle for displacement d and u = 0.
std::vector<Vec3> acceleration_of(const Model& m, const std::vector<Vec3>& d) {
  std::vector<Vec3> u(d.size(), Vec3::Zero()), work(d.size()), a(d.size(), Vec3::Zero());
  evaluate_acceleration(m, d, u, work, a);
  return a;
}

std::vector<Vec3> sample(const Model& m, const AffineField& f) {
  std::vector<Vec3> d(m.particle_count(), Vec3::Zero());
  for (Index p : m.op.rows) d[p] = f.at(m.reference_position[p]);
  return d;
}

Real max_norm(const Model& m, const std::vector<Vec3>& a) {
  Real r = 0;
  for (Index p : m.op.rows) r = std::max(r, a[p].norm());
  return r;
}

ModelSpec small_box(StressFreeRule rule) {
  ModelSpec s;
  s.operator_kind = OperatorKind::Corrected;
  s.body.counts = {7, 5, 6};
  s.body.spacing = 0.3;
  s.body.origin = Vec3(-0.4, 0.2, 1.0);
  s.material = {2.0, 0.3, 0.1, 1.5};
  s.boundaries.stress_free_rule = rule;
  return s;
}

TEST(Model, ThesisCubeHas2197Particles) {
  const Model m = build_model(ModelSpec{});  // 9^3 material, h = 0.75 dx
  EXPECT_EQ(m.lattice.layers, 2);
  EXPECT_EQ(m.particle_count(), 2197);
  EXPECT_EQ(m.count(ParticleKind::Material), 729);
  // h = 0.75 dx: the support 1.875 dx holds exactly the 26 direct neighbours.
  for (Index p : m.op.rows) ASSERT_EQ(m.pairs.offsets[p + 1] - m.pairs.offsets[p], 26);
}

// A fixed face reproduces any affine field exactly (linear extrapolation, Eq. 2.23), so
// clamping every face to an affine field leaves no force anywhere, ghosts included.
TEST(Model, AllFacesFixedToAffineFieldIsInEquilibrium) {
  for (OperatorKind op : {OperatorKind::Corrected, OperatorKind::Thesis}) {
    ModelSpec s = small_box(StressFreeRule::TractionFree);
    s.operator_kind = op;
    AffineField f;
    f.gradient << 0.1, 0.02, -0.03, 0.01, -0.05, 0.04, 0.02, 0.03, 0.06;
    f.offset = Vec3(0.1, -0.2, 0.3);
    for (FaceCondition& face : s.boundaries.faces) face = {FaceType::Fixed, f};
    const Model m = build_model(s);
    // Round-off: blocks ~ E / (rho dx^2) ~ 15, displacements ~ 0.3, 26+ terms: 1e-12.
    EXPECT_LT(max_norm(m, acceleration_of(m, sample(m, f))), 1e-12);
  }
}

// Uniaxial stress along x with the exact lateral contraction is traction-free on the
// y and z faces; with the x faces clamped to it, the traction-free rule must leave no
// force at any particle, at edges and corners between fixed and free faces too.
TEST(Model, TractionFreeRuleIsExactForUniaxialStress) {
  for (Real nu : {0.0, 0.3, 0.45, -0.2}) {
    for (OperatorKind op : {OperatorKind::Corrected, OperatorKind::Thesis}) {
      ModelSpec s = small_box(StressFreeRule::TractionFree);
      s.material.poisson_ratio = nu;
      s.operator_kind = op;
      AffineField f;
      f.gradient.diagonal() << 0.1, -nu * 0.1, -nu * 0.1;
      f.gradient(1, 2) = 0.02;  // plus an infinitesimal rotation: stress-free too
      f.gradient(2, 1) = -0.02;
      f.offset = Vec3(0.05, 0, -0.1);
      s.boundaries.faces[0] = {FaceType::Fixed, f};
      s.boundaries.faces[1] = {FaceType::Fixed, f};
      const Model m = build_model(s);
      EXPECT_LT(max_norm(m, acceleration_of(m, sample(m, f))), 1e-11) << "nu " << nu;
    }
  }
}

// The thesis copy rule enforces only dd/dn = 0: for nu != 0 the same field is not in
// equilibrium next to the free faces (characterisation: the force is of order
// E nu eps / dx).
TEST(Model, CopyRuleIsNotTractionFreeForNonzeroPoissonRatio) {
  ModelSpec s = small_box(StressFreeRule::Copy);
  const Real nu = s.material.poisson_ratio;
  AffineField f;
  f.gradient.diagonal() << 0.1, -nu * 0.1, -nu * 0.1;
  s.boundaries.faces[0] = {FaceType::Fixed, f};
  s.boundaries.faces[1] = {FaceType::Fixed, f};
  const Model m = build_model(s);
  EXPECT_GT(max_norm(m, acceleration_of(m, sample(m, f))), 0.1);
  // With nu = 0 there is no lateral strain and the copy rule is exact.
  s.material.poisson_ratio = 0;
  f.gradient.diagonal() << 0.1, 0, 0;
  s.boundaries.faces[0] = {FaceType::Fixed, f};
  s.boundaries.faces[1] = {FaceType::Fixed, f};
  const Model m0 = build_model(s);
  EXPECT_LT(max_norm(m0, acceleration_of(m0, sample(m0, f))), 1e-11);
}

// Navier-Cauchy of a quadratic field: with every neighbour (ghosts too) holding the exact
// field, each material particle's pair blocks give rho a = (lambda+mu) grad div d + mu lap d
// exactly, at boundary particles as well as in the interior.
TEST(Model, PairBlocksReproduceQuadraticFieldsAtEveryParticle) {
  ModelSpec s = small_box(StressFreeRule::TractionFree);
  const Model m = build_model(s);
  const LameParameters l = m.lame;
  // d = (x^2, y z, x z): grad div d = grad(2x + z + x) = (3, 0, 1); lap d = (2, 0, 0).
  auto field = [](const Vec3& x) { return Vec3(x.x() * x.x(), x.y() * x.z(), x.x() * x.z()); };
  const Vec3 expected = (l.lambda + l.mu) * Vec3(3, 0, 1) + l.mu * Vec3(2, 0, 0);
  for (Index a : m.op.rows) {
    Vec3 sum = Vec3::Zero();
    for (Index e = m.pairs.offsets[a]; e < m.pairs.offsets[a + 1]; ++e)
      sum += m.pairs.block[e] *
             (field(m.reference_position[m.pairs.neighbor[e]]) - field(m.reference_position[a]));
    // Round-off: blocks ~ E/dx^2 ~ 20 times values ~ 4: 1e-10.
    ASSERT_LT((sum - expected).norm(), 1e-10) << "particle " << a;
  }
}

// Dense spectrum of the compiled operator (DESIGN.md section 2: check the operator by
// its spectrum, not by a short run). With the copy rule both strong-form operators have a
// real, non-positive spectrum on a free body: every mode q'' = l (q + T q') with l <= 0
// is bounded for any T >= 0. (Clamps do not keep it real: the Eq. 2.23 ghosts depend on
// the consulting particle, which makes the operator non-symmetric, and so do the
// traction-free ghosts: BoundaryGrowthRate below.)
class OperatorSpectrum : public ::testing::TestWithParam<std::tuple<double, int>> {};

TEST_P(OperatorSpectrum, CopyRuleSpectrumIsRealAndNonPositive) {
  const auto [ratio, op] = GetParam();
  ModelSpec s;
  s.body.counts = {6, 5, 5};
  s.smoothing_ratio = ratio;
  s.operator_kind = static_cast<OperatorKind>(op);
  s.boundaries.stress_free_rule = StressFreeRule::Copy;
  const Model m = build_model(s);
  const Eigen::MatrixXd k = dense_matrix(m.op, m.particle_count());
  const Eigen::VectorXcd ev = Eigen::EigenSolver<Eigen::MatrixXd>(k, false).eigenvalues();
  const Real largest = ev.cwiseAbs().maxCoeff();
  // Rigid-body modes of a free body are zero eigenvalues; round-off of the dense solver
  // is ~1e-14 of the largest eigenvalue, so 1e-10 separates zero from growth.
  EXPECT_LT(ev.real().maxCoeff(), 1e-10 * largest);
  EXPECT_LT(ev.imag().cwiseAbs().maxCoeff(), 1e-10 * largest);
}

INSTANTIATE_TEST_SUITE_P(Kernels, OperatorSpectrum,
                         ::testing::Combine(::testing::Values(0.75, 1.0, 1.5),
                                            ::testing::Values(0, 1)));

}  // namespace
}  // namespace sphcut

namespace sphcut {
namespace {

ModelSpec variational_box(double nu) {
  ModelSpec s;
  s.body.counts = {8, 7, 6};
  s.body.spacing = 0.3;
  s.material = {2.0, nu, 0.1, 1.5};
  s.operator_kind = OperatorKind::Variational;
  return s;
}

// Patch test: uniaxial stress with the exact lateral contraction, clamped at both x faces
// to the same field, leaves no force on any particle: the traction-free condition is the
// energy's natural one, and the odd images of the clamp ghosts hold the prescribed
// displacement on the face.
TEST(VariationalOperator, UniaxialStressIsExactEquilibrium) {
  for (double nu : {0.0, 0.3, 0.49}) {
    ModelSpec s = variational_box(nu);
    AffineField f;
    f.gradient.diagonal() << 0.1, -nu * 0.1, -nu * 0.1;
    f.gradient(0, 1) = 0.03;  // plus an infinitesimal rotation
    f.gradient(1, 0) = -0.03;
    s.boundaries.faces[0] = {FaceType::Fixed, f};
    s.boundaries.faces[1] = {FaceType::Fixed, f};
    const Model m = build_model(s);
    std::vector<Vec3> d(m.particle_count(), Vec3::Zero()), u = d, work = d, a = d;
    for (Index p : m.op.rows) d[p] = f.at(m.reference_position[p]);
    evaluate_acceleration(m, d, u, work, a);
    Real worst = 0;
    for (Index p : m.op.rows) worst = std::max(worst, a[p].norm());
    // Round-off: blocks ~ (lambda + 2 mu) / (rho dx^2) ~ 100 at nu = 0.49, 125 terms.
    EXPECT_LT(worst, 1e-10) << "nu " << nu;
  }
}

// A free body: rigid translations and infinitesimal rotations carry no force at all.
TEST(VariationalOperator, RigidMotionsOfAFreeBodyAreForceFree) {
  const Model m = build_model(variational_box(0.45));
  AffineField f;
  f.gradient << 0, 0.02, -0.01, -0.02, 0, 0.03, 0.01, -0.03, 0;
  f.offset = Vec3(0.1, -0.2, 0.3);
  std::vector<Vec3> d(m.particle_count(), Vec3::Zero()), u = d, work = d, a = d;
  for (Index p : m.op.rows) d[p] = f.at(m.reference_position[p]);
  evaluate_acceleration(m, d, u, work, a);
  for (Index p : m.op.rows) ASSERT_LT(a[p].norm(), 1e-11) << p;
}

// On the uniform interior stencil the hourglass forces vanish for quadratic fields and
// the central gradients commute, so the operator is exact there for quadratics.
TEST(VariationalOperator, InteriorReproducesQuadraticFields) {
  const Model m = build_model(variational_box(0.3));
  const LameParameters l = m.lame;
  auto field = [](const Vec3& x) { return Vec3(x.x() * x.x(), x.y() * x.z(), x.x() * x.z()); };
  const Vec3 expected = ((l.lambda + l.mu) * Vec3(3, 0, 1) + l.mu * Vec3(2, 0, 0)) / 1.5;
  std::vector<Vec3> d(m.particle_count(), Vec3::Zero()), u = d, work = d, a = d;
  for (Index p : m.op.rows) d[p] = field(m.reference_position[p]);
  evaluate_acceleration(m, d, u, work, a);
  int checked = 0;
  for (Index p : m.op.rows) {
    const Int3 c = m.lattice.coord_of(p);
    bool interior = true;  // two hops (the stencil's reach) from every face
    for (int k = 0; k < 3; ++k)
      interior = interior && c[k] >= 2 && c[k] < m.spec.body.counts[k] - 2;
    if (!interior) continue;
    ++checked;
    EXPECT_LT((a[p] - expected).norm(), 1e-9) << "particle " << p;
  }
  EXPECT_GT(checked, 0);
}

// Symmetric and negative semi-definite for every nu: no growing mode; a free body has
// exactly the six rigid-body zero modes (the hourglass term leaves no other).
TEST(VariationalOperator, IsSymmetricNegativeSemidefiniteWithOnlyRigidZeroModes) {
  for (double nu : {0.0, 0.45, 0.49}) {
    for (Int3 counts : {Int3{6, 5, 5}, Int3{8, 3, 2}}) {
      ModelSpec s = variational_box(nu);
      s.body.counts = counts;
      const Model m = build_model(s);
      const Eigen::MatrixXd k = dense_matrix(m.op, m.particle_count());
      EXPECT_LT((k - k.transpose()).norm(), 1e-12 * k.norm());
      const Eigen::VectorXd ev = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(k).eigenvalues();
      const Real largest = ev.cwiseAbs().maxCoeff();
      EXPECT_LT(ev.maxCoeff(), 1e-10 * largest);
      int zeros = 0;
      for (Index i = 0; i < ev.size(); ++i) zeros += std::abs(ev[i]) < 1e-9 * largest;
      EXPECT_EQ(zeros, 6) << "nu " << nu;
    }
  }
}

}  // namespace
}  // namespace sphcut

namespace sphcut {
namespace {

// Characterisation (docs/physics.md): the strong-form operator with traction-free ghosts
// is not symmetric; its complex eigenvalues make modes grow unless the Kelvin-Voigt
// damping outweighs them, and at high Poisson ratios even real ones cross zero. The
// probe that run and info use detects both.
TEST(BoundaryGrowthRate, DetectsTractionFreeGrowth) {
  // The thesis scene with the corrected operator (scenes/thesis_prestretch.json).
  ModelSpec s;
  s.operator_kind = OperatorKind::Corrected;
  s.body.counts = {9, 9, 9};
  s.body.spacing = 0.25;
  AffineField prestretch;
  prestretch.gradient(0, 0) = 0.1;
  s.boundaries.faces[0] = {FaceType::Fixed, prestretch};
  s.boundaries.faces[1] = {FaceType::Fixed, prestretch};
  s.material = {0.7, 0.3, 0.2, 1.0};
  EXPECT_EQ(boundary_growth_rate(s), 0.0);  // damped enough (the thesis parameters)
  s.material.relaxation_time = 0;
  EXPECT_GT(boundary_growth_rate(s), 1e-3);  // undamped: the complex modes grow
  s.material.relaxation_time = 0.2;
  s.material.poisson_ratio = 0.45;
  EXPECT_GT(boundary_growth_rate(s), 1e-3);              // high nu: grows despite the damping
  s.boundaries.stress_free_rule = StressFreeRule::Copy;  // the copy rule is stable
  EXPECT_EQ(boundary_growth_rate(s), 0.0);
  s.operator_kind = OperatorKind::Variational;  // and so is the variational operator
  s.boundaries.stress_free_rule = StressFreeRule::TractionFree;
  EXPECT_EQ(boundary_growth_rate(s), 0.0);
}

}  // namespace
}  // namespace sphcut
