#include "sphcut/core/nonlinear_force.hpp"

#include <gtest/gtest.h>
#include <omp.h>

#include <Eigen/Geometry>
#include <random>

#include "nonlinear_test_support.hpp"
#include "sphcut/core/diagnostics.hpp"
#include "sphcut/core/integrator.hpp"
#include "sphcut/core/model.hpp"

namespace sphcut {
namespace {

using testing::body_centre;
using testing::cut_at_x;
using testing::free_box;
using testing::rigid_rotation;

std::vector<Vec3> acceleration_of(const Model& m, const std::vector<Vec3>& d,
                                  const std::vector<Vec3>& u) {
  std::vector<Vec3> work(d.size(), Vec3::Zero()), a(d.size(), Vec3::Zero());
  evaluate_acceleration(m, d, u, work, a);
  return a;
}

std::vector<Vec3> at_rest(const Model& m) {
  return std::vector<Vec3>(m.particle_count(), Vec3::Zero());
}

Real largest(const Model& m, const std::vector<Vec3>& a, const Vec3& minus = Vec3::Zero()) {
  Real r = 0;
  for (Index p : m.op.rows) r = std::max(r, (a[p] - minus).norm());
  return r;
}

std::vector<Vec3> random_field(const Model& m, Real size, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<Real> u(-size, size);
  std::vector<Vec3> d(m.particle_count(), Vec3::Zero());
  for (Index p : m.op.rows) d[p] = Vec3(u(rng), u(rng), u(rng));
  return d;
}

// Acceleration scale of a strain of 1: E / (rho dx), the force of a unit strain on a cell.
Real unit_strain_acceleration(const Model& m) {
  return m.spec.material.youngs_modulus / (m.spec.material.density * m.spec.body.spacing);
}

// A body with the linear model's edge cases: a fixed face holding a prescribed affine
// displacement, gravity, damping and a cut.
ModelSpec loaded_box(MaterialModel model) {
  ModelSpec s = free_box(model, {7, 5, 4});
  s.material.relaxation_time = 0.3;
  s.gravity = Vec3(0.1, 0, -0.4);
  FaceCondition& fixed = s.boundaries.faces[static_cast<int>(Face::MinusX)];
  fixed.type = FaceType::Fixed;
  fixed.displacement.offset = Vec3(1e-6, -2e-6, 0.5e-6);
  return s;
}

std::string model_name(const ::testing::TestParamInfo<MaterialModel>& p) {
  return material_model_name(p.param);
}

class NonlinearModels : public ::testing::TestWithParam<MaterialModel> {};

// Rigid rotation by 90 degrees of a free body (issue 11): zero force to round-off with the
// nonlinear models. Round-off: F is summed from ~30 terms of size 1 (the rotation's
// displacement over dx), P from F by an SVD, both ~1e-15 relative; forces are a few
// such stresses times g ~ 1/dx, so 1e-12 E / (rho dx) leaves a factor of 100.
TEST_P(NonlinearModels, RigidRotationGivesZeroForce) {
  const Model m = build_model(free_box(GetParam()));
  const Mat3 q = Eigen::AngleAxisd(0.5 * 3.14159265358979323846, Vec3(0.3, -0.5, 1).normalized())
                     .toRotationMatrix();
  const std::vector<Vec3> d = rigid_rotation(m, q, body_centre(m));
  const Real a = largest(m, acceleration_of(m, d, at_rest(m)));
  std::printf("%s: largest |a| after a 90 degree rotation %.3e (scale %.3e)\n",
              material_model_name(GetParam()), a, unit_strain_acceleration(m));
  EXPECT_LT(a, 1e-12 * unit_strain_acceleration(m));
  // Spinning at a constant rate as well: the Kelvin-Voigt damping of the rotated strain
  // rate leaves a rigid motion alone.
  ModelSpec damped = free_box(GetParam());
  damped.material.relaxation_time = 0.5;
  const Model md = build_model(damped);
  const Vec3 omega(0.2, 0.7, -0.4);
  std::vector<Vec3> u = at_rest(md);
  for (Index p : md.op.rows) u[p] = omega.cross(q * (md.reference_position[p] - body_centre(md)));
  EXPECT_LT(largest(md, acceleration_of(md, d, u)), 1e-12 * unit_strain_acceleration(md));
}

// Characterisation: the linear model turns the same rotation into strain of order 1.
TEST(NonlinearForce, LinearModelResistsARigidRotation) {
  const Model m = build_model(free_box(MaterialModel::Linear));
  const Mat3 q = Eigen::AngleAxisd(0.5 * 3.14159265358979323846, Vec3(0.3, -0.5, 1).normalized())
                     .toRotationMatrix();
  const Real a = largest(m, acceleration_of(m, rigid_rotation(m, q, body_centre(m)), at_rest(m)));
  std::printf("linear: largest |a| after a 90 degree rotation %.3e\n", a);
  EXPECT_GT(a, 0.1 * unit_strain_acceleration(m));
}

// Small displacements: the nonlinear forces are the linear operator's (the same energy
// cells) up to O(|grad d|^2). With |d| ~ 1e-6 over dx = 0.5 the strain is ~4e-6, so the
// relative difference ~1e-5; checked to 1e-4 of the elastic part. Cut, fixed face with a
// prescribed displacement, gravity and damping included.
TEST_P(NonlinearModels, SmallDisplacementsGiveTheLinearForces) {
  for (const bool cut : {false, true}) {
    Model linear = build_model(loaded_box(MaterialModel::Linear));
    Model nonlinear = build_model(loaded_box(GetParam()));
    if (cut) {
      EXPECT_GT(cut_at_x(linear, 1.1).pairs_severed, 0);
      EXPECT_GT(cut_at_x(nonlinear, 1.1).pairs_severed, 0);
    }
    const std::vector<Vec3> d = random_field(linear, 1e-6, 1);
    const std::vector<Vec3> u = random_field(linear, 1e-6, 2);
    const std::vector<Vec3> a_lin = acceleration_of(linear, d, u);
    const std::vector<Vec3> a_nl = acceleration_of(nonlinear, d, u);
    // Over every row, and over the hybrids alone (the particles next to the cut).
    for (const bool hybrids : {false, true}) {
      Real diff = 0, elastic = 0;
      for (Index p : linear.op.rows) {
        if (hybrids && linear.kind[p] != ParticleKind::Hybrid) continue;
        diff = std::max(diff, (a_lin[p] - a_nl[p]).norm());
        elastic = std::max(elastic, (a_lin[p] - linear.spec.gravity).norm());
      }
      if (hybrids && !cut) continue;
      std::printf("cut %d, %s: elastic |a| %.3e, nonlinear - linear %.3e\n", cut,
                  hybrids ? "hybrids" : "all rows", elastic, diff);
      EXPECT_GT(elastic, 1e-7);
      EXPECT_LT(diff, 1e-4 * elastic);
    }
  }
}

// The forces are -dE/dd: a directional derivative by central differences (step 1e-6 on a
// displacement of size 0.1: truncation ~1e-12, round-off ~1e-10 relative to the energy
// ~1e-1) agrees with the power sum m a . v to 1e-6 relative.
TEST_P(NonlinearModels, ForcesAreTheEnergyGradient) {
  const Model m = build_model(free_box(GetParam()));
  const std::vector<Vec3> d = random_field(m, 0.1, 3);
  const std::vector<Vec3> v = random_field(m, 1.0, 4);
  const std::vector<Vec3> a = acceleration_of(m, d, at_rest(m));
  Real power = 0;
  for (Index p : m.op.rows) power += m.particle_mass * a[p].dot(v[p]);
  const Real step = 1e-6;
  std::vector<Vec3> plus = d, minus = d;
  for (Index p : m.op.rows) {
    plus[p] += step * v[p];
    minus[p] -= step * v[p];
  }
  const Real fd =
      (nonlinear_elastic_energy(m, plus) - nonlinear_elastic_energy(m, minus)) / (2 * step);
  EXPECT_NEAR(-power, fd, 1e-6 * std::abs(fd));
}

// The diagnostics' elastic energy is the model's own (here, of a 90 degree rotation: zero).
TEST_P(NonlinearModels, DiagnosticElasticEnergyIsTheModels) {
  const Model m = build_model(free_box(GetParam()));
  State s = make_state(m);
  s.displacement = random_field(m, 0.1, 7);
  EXPECT_EQ(elastic_energy(m, s), nonlinear_elastic_energy(m, s.displacement));
  const Mat3 q = Eigen::AngleAxisd(0.5 * 3.14159265358979323846, Vec3::UnitZ()).toRotationMatrix();
  s.displacement = rigid_rotation(m, q, body_centre(m));
  // Round-off: the Neo-Hookean psi takes tr(F^T F) - 3 and J - alpha differences of O(1)
  // terms, ~1e-16 mu per cell; 1e-12 of mu V per cell leaves a wide margin.
  const Real scale = m.lame.mu * m.particle_volume * m.deformation.cell_count();
  EXPECT_LT(std::abs(elastic_energy(m, s)), 1e-12 * scale);
}

// Hourglass control (issue 11): the odd-even pattern d = eps (-1)^(i+j+k) e that a
// central deformation gradient cannot see (F = I exactly on the interior stencil) has
// energy and is pushed back. Its energy is compared with that of a smooth stretch of the
// same amplitude: measured 8.7 times it (both models: the hourglass term is linear);
// required > 0.05 times, i.e. the mode is not close to zero-energy.
TEST_P(NonlinearModels, HourglassModeIsResisted) {
  const Model m = build_model(free_box(GetParam(), {6, 6, 6}));
  const Real eps = 1e-3;
  std::vector<Vec3> hourglass = at_rest(m), smooth = at_rest(m);
  for (Index p : m.op.rows) {
    const Int3 c = m.lattice.coord_of(p);
    hourglass[p] = Vec3(eps * ((c[0] + c[1] + c[2]) % 2 == 0 ? 1 : -1), 0, 0);
    smooth[p] = Vec3(eps * (2.0 * c[0] / 5.0 - 1.0), 0, 0);  // amplitude eps at the ends
  }
  const Real e_hourglass = nonlinear_elastic_energy(m, hourglass);
  const Real e_smooth = nonlinear_elastic_energy(m, smooth);
  const std::vector<Vec3> a = acceleration_of(m, hourglass, at_rest(m));
  Real power = 0;
  for (Index p : m.op.rows) power += a[p].dot(hourglass[p]);
  std::printf("%s: hourglass energy %.3e, smooth stretch %.3e\n", material_model_name(GetParam()),
              e_hourglass, e_smooth);
  EXPECT_GT(e_hourglass, 0.05 * e_smooth);
  EXPECT_LT(power, 0);  // restoring
}

// Determinism: 1 and 2 threads give the same bits (a body above the parallel threshold).
TEST_P(NonlinearModels, ThreadCountDoesNotChangeTheForces) {
  ModelSpec s = free_box(GetParam(), {17, 16, 16});
  s.material.relaxation_time = 0.2;
  const Model m = build_model(s);
  ASSERT_GT(m.op.row_count(), 4096);
  const std::vector<Vec3> d = random_field(m, 0.05, 5), u = random_field(m, 0.05, 6);
  const int threads = omp_get_max_threads();
  omp_set_num_threads(1);
  const std::vector<Vec3> one = acceleration_of(m, d, u);
  omp_set_num_threads(2);
  const std::vector<Vec3> two = acceleration_of(m, d, u);
  omp_set_num_threads(threads);
  for (Index p : m.op.rows) ASSERT_EQ(one[p], two[p]) << p;
}

INSTANTIATE_TEST_SUITE_P(Force, NonlinearModels,
                         ::testing::Values(MaterialModel::Corotational, MaterialModel::NeoHookean),
                         model_name);

TEST(NonlinearForce, NeedsTheVariationalOperator) {
  ModelSpec s = free_box(MaterialModel::Corotational);
  s.operator_kind = OperatorKind::Corrected;
  try {
    validate(s);
    FAIL() << "accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("material.model = \"corotational\""), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace sphcut
