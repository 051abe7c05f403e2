// Static uniaxial stretch of a slender bar (issue 2): clamped at x = 0, displaced by 10 %
// of its length at x = L, other faces stress-free, damped to equilibrium.
#include <gtest/gtest.h>

#include <Eigen/Dense>

#include "sphcut/core/integrator.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/core/stability.hpp"
#include "sphcut/core/state.hpp"

namespace sphcut {
namespace {

struct StretchResult {
  double axial_strain;
  double lateral_strain_y;
  double lateral_strain_z;
  double residual_velocity;
};

// Least-squares slope of component `c` of d against xi[axis] over the middle third.
double middle_third_slope(const Model& m, const State& s, int component, int axis) {
  const double length = m.spec.body.extent().x();
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  int n = 0;
  for (Index p : m.op.rows) {
    const Vec3& xi = m.reference_position[p];
    if (xi.x() < length / 3 || xi.x() > 2 * length / 3) continue;
    const double x = xi[axis], y = s.displacement[p][component];
    sx += x;
    sy += y;
    sxx += x * x;
    sxy += x * y;
    ++n;
  }
  return (n * sxy - sx * sy) / (n * sxx - sx * sx);
}

StretchResult stretch(StressFreeRule rule, double nu, OperatorKind op = OperatorKind::Corrected) {
  ModelSpec spec;
  spec.body.counts = {30, 5, 5};  // length 6 x width
  spec.body.spacing = 1.0;
  spec.material = {1.0, nu, 2.0, 1.0};
  spec.boundaries.stress_free_rule = rule;
  spec.operator_kind = op;
  const double length = spec.body.extent().x();
  spec.boundaries.faces[static_cast<int>(Face::MinusX)].type = FaceType::Fixed;
  spec.boundaries.faces[static_cast<int>(Face::PlusX)] = {FaceType::Fixed, {}};
  spec.boundaries.faces[static_cast<int>(Face::PlusX)].displacement.offset =
      Vec3(0.1 * length, 0, 0);
  const Model m = build_model(spec);
  State s = make_state(m);
  // Start from the uniform stretch, which meets both clamps; the lateral contraction
  // develops and the Kelvin-Voigt damping takes the bar to rest.
  for (Index p : m.op.rows) s.displacement[p] = Vec3(0.1 * m.reference_position[p].x(), 0, 0);
  const double dt = 0.5 * estimate_stability(m).dt_beeman;
  const IntegratorSettings beeman{};
  double vmax = 0;
  for (int chunk = 0; chunk < 400; ++chunk) {
    for (int i = 0; i < 100; ++i) step(m, s, dt, beeman);
    vmax = 0;
    for (Index p : m.op.rows) vmax = std::max(vmax, s.velocity[p].norm());
    if (vmax < 1e-10) break;
  }
  return {middle_third_slope(m, s, 0, 0), middle_third_slope(m, s, 1, 1),
          middle_third_slope(m, s, 2, 2), vmax};
}

TEST(UniaxialStretch, TractionFreeRuleGivesAxialAndLateralStrain) {
  const double nu = 0.3;
  const StretchResult r = stretch(StressFreeRule::TractionFree, nu);
  ASSERT_LT(r.residual_velocity, 1e-10);         // at rest: the damped run reached equilibrium
  EXPECT_NEAR(r.axial_strain, 0.1, 0.02 * 0.1);  // issue 2: within 2 %
  EXPECT_NEAR(r.lateral_strain_y, -nu * 0.1, 0.05 * nu * 0.1);  // within 5 %
  EXPECT_NEAR(r.lateral_strain_z, -nu * 0.1, 0.05 * nu * 0.1);
  RecordProperty("axial_strain", std::to_string(r.axial_strain));
  RecordProperty("lateral_strain", std::to_string(r.lateral_strain_y));
  std::printf("traction-free: axial %.6f lateral %.6f (expected %.6f)\n", r.axial_strain,
              r.lateral_strain_y, -nu * 0.1);
}

// The variational operator has sigma n = 0 as its natural boundary condition.
TEST(UniaxialStretch, VariationalOperatorGivesAxialAndLateralStrain) {
  for (double nu : {0.3, 0.45}) {
    const StretchResult r = stretch(StressFreeRule::TractionFree, nu, OperatorKind::Variational);
    ASSERT_LT(r.residual_velocity, 1e-10);
    std::printf("variational nu %.2f: axial %.6f lateral %.6f %.6f (expected %.6f)\n", nu,
                r.axial_strain, r.lateral_strain_y, r.lateral_strain_z, -nu * 0.1);
    EXPECT_NEAR(r.axial_strain, 0.1, 0.02 * 0.1);
    EXPECT_NEAR(r.lateral_strain_y, -nu * 0.1, 0.05 * nu * 0.1);
    EXPECT_NEAR(r.lateral_strain_z, -nu * 0.1, 0.05 * nu * 0.1);
  }
}

// Characterisation of the thesis copy rule (dd/dn = 0 on the free faces): it suppresses
// the lateral contraction entirely. The uniform stretch without contraction already has
// dd_y/dy = 0 at the free faces, so the copy rule takes it for equilibrium: measured
// lateral strain 0 instead of -0.03 (100 % short), axial strain exactly 0.1.
TEST(UniaxialStretch, CopyRuleFailsLateralStrain) {
  const double nu = 0.3;
  const StretchResult r = stretch(StressFreeRule::Copy, nu);
  ASSERT_LT(r.residual_velocity, 1e-10);
  std::printf("copy rule: axial %.6f lateral %.6f (expected %.6f)\n", r.axial_strain,
              r.lateral_strain_y, -nu * 0.1);
  EXPECT_NEAR(r.lateral_strain_y, 0.0, 1e-9);
  EXPECT_NEAR(r.axial_strain, 0.1, 1e-9);
}

}  // namespace
}  // namespace sphcut
