// Convergence order of the implicit integrators on a vibrating bar (issue 9): backward
// Euler 1, Newmark 2. The observed order comes from three step sizes dt, dt/2, dt/4:
// p = log2(|d(dt) - d(dt/2)| / |d(dt/2) - d(dt/4)|) at the same time, which needs no exact
// solution.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "sphcut/core/integrator.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/core/state.hpp"

namespace sphcut {
namespace {

// A 12x3x3 bar clamped at both ends, nu = 0.3, released from its fundamental longitudinal
// shape plus a bending shape (so that shear and bending modes take part too). T = 0.5
// damps the stiff modes the lattice adds to that shape (by e^-20 at t = 8): with less
// damping backward Euler's error is dominated by its own damping of those modes, which is
// not yet asymptotic (measured order 0.76 with T = 0.1, dt = 0.2; 0.88 with dt = 0.05).
std::vector<Vec3> final_displacement(IntegratorKind kind, Real dt, Real end_time) {
  ModelSpec spec;
  spec.body.counts = {12, 3, 3};
  spec.body.spacing = 1.0;
  spec.material = {1.0, 0.3, 0.5, 1.0};
  spec.boundaries.faces[static_cast<int>(Face::MinusX)].type = FaceType::Fixed;
  spec.boundaries.faces[static_cast<int>(Face::PlusX)].type = FaceType::Fixed;
  const Model m = build_model(spec);
  const Real length = spec.body.extent().x();
  State s = make_state(m);
  for (Index p : m.op.rows) {
    const Real x = m.reference_position[p].x();
    s.displacement[p] = Vec3(0.01 * std::sin(std::numbers::pi * x / length), 0,
                             0.01 * std::sin(std::numbers::pi * x / length));
  }
  IntegratorSettings settings;
  settings.kind = kind;
  settings.solver.tolerance = 1e-13;  // solver error far below the time error
  settings.solver.max_iterations = 5000;
  const int steps = static_cast<int>(std::lround(end_time / dt));
  for (int i = 0; i < steps; ++i) step(m, s, dt, settings);
  std::vector<Vec3> d;
  for (Index p : m.op.rows) d.push_back(s.displacement[p]);
  return d;
}

Real distance(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  Real sum = 0;
  for (std::size_t i = 0; i < a.size(); ++i) sum += (a[i] - b[i]).squaredNorm();
  return std::sqrt(sum);
}

Real observed_order(IntegratorKind kind, Real dt) {
  const Real end_time = 8.0;  // about a third of the fundamental period (2 L / c = 24)
  const std::vector<Vec3> coarse = final_displacement(kind, dt, end_time);
  const std::vector<Vec3> middle = final_displacement(kind, dt / 2, end_time);
  const std::vector<Vec3> fine = final_displacement(kind, dt / 4, end_time);
  return std::log2(distance(coarse, middle) / distance(middle, fine));
}

// The slowest modes have omega ~ 0.13-0.3: dt = 0.1 and 0.2 resolve them (omega dt < 0.1).
TEST(ImplicitConvergence, BackwardEulerIsFirstOrder) {
  const Real p = observed_order(IntegratorKind::BackwardEuler, 0.1);
  std::printf("backward Euler: observed order %.3f\n", p);
  EXPECT_NEAR(p, 1.0, 0.1);  // the asymptotic constant of a first-order error: 10 %
}

TEST(ImplicitConvergence, NewmarkIsSecondOrder) {
  const Real p = observed_order(IntegratorKind::Newmark, 0.2);
  std::printf("Newmark: observed order %.3f\n", p);
  EXPECT_NEAR(p, 2.0, 0.1);
}

}  // namespace
}  // namespace sphcut
