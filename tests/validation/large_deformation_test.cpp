// Large deformations (issue 11, docs/nonlinear.md): the small-strain limit of the
// nonlinear models, a slender cantilever under a large end load against the elastica
// (Bisshopp and Drucker 1945), and a piece freed by a cut that falls and turns.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <Eigen/SparseCholesky>
#include <cmath>
#include <cstdio>

#include "../core/nonlinear_test_support.hpp"
#include "sphcut/core/compiled_operator.hpp"
#include "sphcut/core/deformation_gradient.hpp"
#include "sphcut/core/integrator.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/core/nonlinear_force.hpp"
#include "sphcut/core/stability.hpp"
#include "sphcut/core/state.hpp"

namespace sphcut {
namespace {

// Static equilibrium r(d) = a(d) + f / m = 0 over the rows, by Newton's method with the
// load applied in `increments` equal steps. Each Newton step solves J delta = r, J = -da/dd
// (symmetric: the forces derive from an energy), by conjugate gradients on Jacobian-vector
// products by forward differences, preconditioned by the linear model's operator -K (the
// same energy cells at rest, factored once). Converged when |r| is 1e-7 of its value at
// rest (far below the 1 % and 5 % compared).
struct StaticSolve {
  std::vector<Vec3> d;
  int newton_steps = 0;
  int products = 0;  // force evaluations of the Jacobian-vector products
  bool converged = false;
};
StaticSolve solve_static(const Model& model, const Model& linear, const std::vector<Vec3>& load,
                         int increments = 1) {
  const Index n = linear.op.row_count();
  std::vector<Index> column_of(linear.particle_count(), -1);
  for (Index r = 0; r < n; ++r) column_of[linear.op.rows[r]] = r;
  std::vector<Eigen::Triplet<double>> entries;
  for (Index r = 0; r < n; ++r)
    for (Index e = linear.op.offsets[r]; e < linear.op.offsets[r + 1]; ++e)
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
          entries.emplace_back(3 * r + i, 3 * column_of[linear.op.columns[e]] + j,
                               -entry_block(linear.op, r, e)(i, j));
  Eigen::SparseMatrix<double> k(3 * n, 3 * n);
  k.setFromTriplets(entries.begin(), entries.end());
  const Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(k);
  EXPECT_EQ(ldlt.info(), Eigen::Success);

  StaticSolve s;
  const std::size_t particles = static_cast<std::size_t>(model.particle_count());
  s.d.assign(particles, Vec3::Zero());
  std::vector<Vec3> zero(particles, Vec3::Zero()), work(particles), a(particles, Vec3::Zero()),
      shifted(particles, Vec3::Zero());
  auto acceleration = [&](const std::vector<Vec3>& d, Eigen::VectorXd& out) {
    evaluate_acceleration(model, d, zero, work, a);
    for (Index r = 0; r < n; ++r) out.segment<3>(3 * r) = a[model.op.rows[r]];
  };
  Eigen::VectorXd f(3 * n), a0(3 * n), a1(3 * n), residual(3 * n);
  for (Index r = 0; r < n; ++r) f.segment<3>(3 * r) = load[model.op.rows[r]] / model.particle_mass;
  auto add = [&](std::vector<Vec3>& d, const Eigen::VectorXd& x, Real scale) {
    for (Index r = 0; r < n; ++r) d[model.op.rows[r]] += scale * x.segment<3>(3 * r);
  };
  // J v by forward differences around s.d, with a(s.d) = a0.
  auto jacobian_times = [&](const Eigen::VectorXd& v) {
    const Real norm = v.norm();
    if (norm == 0) return Eigen::VectorXd(Eigen::VectorXd::Zero(3 * n));
    Real largest_d = 0;
    for (const Vec3& x : s.d) largest_d = std::max(largest_d, x.norm());
    const Real eps = 1e-7 * std::max(1.0, largest_d) / norm;
    shifted = s.d;
    add(shifted, v, eps);
    acceleration(shifted, a1);
    ++s.products;
    return Eigen::VectorXd(-(a1 - a0) / eps);
  };
  acceleration(s.d, a0);
  // 1e-7 of the residual at rest: above the round-off of forces that cancel to 1e-6 of
  // their terms (the gravity sag), far below the 1 % and 5 % compared.
  const Real tolerance = 1e-7 * (a0 + f).norm();
  for (int inc = 1; inc <= increments; ++inc) {
    const Real fraction = static_cast<Real>(inc) / increments;
    for (int newton = 0; newton < 40; ++newton) {
      acceleration(s.d, a0);
      residual = a0 + fraction * f;
      if (!residual.allFinite()) return s;
      if (residual.norm() <= (inc == increments ? tolerance : 1e-4 * f.norm())) break;
      ++s.newton_steps;
      // Preconditioned CG on J delta = residual, to 1e-2 of |residual| (inexact Newton).
      Eigen::VectorXd delta = Eigen::VectorXd::Zero(3 * n), r = residual;
      Eigen::VectorXd z = ldlt.solve(r), p = z;
      Real rz = r.dot(z);
      for (int it = 0; it < 300 && r.norm() > 1e-2 * residual.norm(); ++it) {
        const Eigen::VectorXd jp = jacobian_times(p);
        const Real alpha = rz / p.dot(jp);
        delta += alpha * p;
        r -= alpha * jp;
        z = ldlt.solve(r);
        const Real rz_next = r.dot(z);
        p = z + (rz_next / rz) * p;
        rz = rz_next;
      }
      add(s.d, delta, 1.0);
    }
  }
  acceleration(s.d, a0);
  residual = a0 + f;
  s.converged = residual.allFinite() && residual.norm() <= tolerance;
  return s;
}

// A bar of length 20 and square section 2 (4 * refinement particles across), clamped at
// x = 0, stress-free elsewhere, E = 1, nu = 0.3.
ModelSpec bar(MaterialModel model, int refinement) {
  ModelSpec s;
  s.body.counts = {40 * refinement, 4 * refinement, 4 * refinement};
  s.body.spacing = 0.5 / refinement;
  s.material = {1.0, 0.3, 0.0, 1.0};
  s.material.model = model;
  s.boundaries.faces[static_cast<int>(Face::MinusX)].type = FaceType::Fixed;
  return s;
}

// Mean displacement component over the particles of the free end (x index counts - 1).
Real end_mean(const Model& m, const std::vector<Vec3>& d, int component) {
  Real sum = 0;
  int count = 0;
  for (Index p : m.op.rows)
    if (m.lattice.coord_of(p)[0] == m.spec.body.counts[0] - 1) {
      sum += d[p][component];
      ++count;
    }
  return sum / count;
}

std::vector<Vec3> end_load(const Model& m, const Vec3& total) {
  std::vector<Vec3> f(m.particle_count(), Vec3::Zero());
  int count = 0;
  for (Index p : m.op.rows) count += m.lattice.coord_of(p)[0] == m.spec.body.counts[0] - 1;
  for (Index p : m.op.rows)
    if (m.lattice.coord_of(p)[0] == m.spec.body.counts[0] - 1) f[p] = total / count;
  return f;
}

// The elastica of an inextensible cantilever with a dead end load, theta'' = -alpha cos
// theta on s in [0, 1], theta(0) = 0, theta'(1) = 0 (Bisshopp and Drucker 1945): the tip's
// transverse deflection over the length, by shooting on theta'(0) with RK4 (2000 steps:
// error ~1e-12, far below the 5 % compared).
Real elastica_deflection(Real alpha) {
  auto shoot = [alpha](Real k, Real* deflection) {
    const int steps = 2000;
    const Real h = 1.0 / steps;
    Real theta = 0, omega = k, y = 0;
    for (int i = 0; i < steps; ++i) {
      auto f = [alpha](Real t, Real o) {
        return std::array<Real, 3>{o, -alpha * std::cos(t), std::sin(t)};
      };
      const auto k1 = f(theta, omega);
      const auto k2 = f(theta + 0.5 * h * k1[0], omega + 0.5 * h * k1[1]);
      const auto k3 = f(theta + 0.5 * h * k2[0], omega + 0.5 * h * k2[1]);
      const auto k4 = f(theta + h * k3[0], omega + h * k3[1]);
      theta += h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]);
      omega += h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]);
      y += h / 6 * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2]);
    }
    if (deflection) *deflection = y;
    return omega;  // theta'(1), to be zero
  };
  Real lo = 0, hi = alpha;  // theta'(1) < 0 at k = 0, > 0 at k = alpha (cos <= 1)
  for (int i = 0; i < 100; ++i) {
    const Real mid = 0.5 * (lo + hi);
    (shoot(mid, nullptr) < 0 ? lo : hi) = mid;
  }
  Real y = 0;
  shoot(0.5 * (lo + hi), &y);
  return y;
}

struct CantileverResult {
  Real measured;  // tip deflection over the loaded length
  Real elastica;  // Bisshopp-Drucker, plus the linear shear deflection
  Real linear_beam;
  bool converged;
};

// End load P = alpha E I / L_e^2 along -z, L_e = L - dx/2 (the loaded particles' x).
CantileverResult cantilever(MaterialModel model, int refinement, Real alpha) {
  const Model m = build_model(bar(model, refinement));
  const Model linear = build_model(bar(MaterialModel::Linear, refinement));
  const Real h = 2, e = 1, nu = 0.3, inertia = h * h * h * h / 12;
  const Real length = 20 - 0.5 * m.spec.body.spacing;
  const Real p = alpha * e * inertia / (length * length);
  const StaticSolve s = solve_static(m, linear, end_load(m, Vec3(0, 0, -p)), 2);
  std::printf("  refinement %d: %d Newton steps, %d Jacobian products\n", refinement,
              s.newton_steps, s.products);
  // Shear (Timoshenko, kappa = 5/6) adds P L / (kappa G A), 0.8 % of the deflection here.
  const Real shear = p * length / (5.0 / 6 * e / (2 * (1 + nu)) * h * h) / length;
  return {-end_mean(m, s.d, 2) / length, elastica_deflection(alpha) + shear, alpha / 3 + shear,
          s.converged};
}

TEST(Elastica, ShootingMatchesBisshoppDrucker) {
  // Bisshopp and Drucker's table: PL^2/EI = 1 gives a vertical tip deflection 0.3017 L.
  EXPECT_NEAR(elastica_deflection(1.0), 0.3017, 5e-4);
  EXPECT_NEAR(elastica_deflection(1e-4), 1e-4 / 3, 1e-10);  // the linear limit
}

// issue 11: alpha = 1 deflects the tip by 30 % of the length. Tolerances: 5 % against the
// elastica with 8 particles across (issue 11); the error must fall with refinement.
// Measured: +12.2 % with 4 across, +2.9 % with 8 (docs/nonlinear.md). The slowest test of
// the file (the preconditioner's solves with 8 across): the Neo-Hookean model is checked
// against this one at 4 across instead of a second refinement series.
TEST(Cantilever, CorotationalLargeDeflectionMatchesTheElastica) {
  const CantileverResult coarse = cantilever(MaterialModel::Corotational, 1, 1.0);
  const CantileverResult fine = cantilever(MaterialModel::Corotational, 2, 1.0);
  ASSERT_TRUE(coarse.converged && fine.converged);
  const Real e1 = coarse.measured / coarse.elastica - 1, e2 = fine.measured / fine.elastica - 1;
  std::printf("corotational: tip %.4f / elastica %.4f (%+.1f %%), fine %.4f / %.4f (%+.1f %%)\n",
              coarse.measured, coarse.elastica, 100 * e1, fine.measured, fine.elastica, 100 * e2);
  EXPECT_LT(std::abs(e2), 0.05);
  EXPECT_LT(std::abs(e2), std::abs(e1));
}

// The Neo-Hookean model at 30 % deflection (strains ~1e-2) is within 1 % of the
// corotational one at the same resolution (measured: 0.06 %; both +2.9 % from the
// elastica with 8 across in a run of both series).
TEST(Cantilever, NeoHookeanAgreesWithCorotationalAtLargeDeflection) {
  const CantileverResult nh = cantilever(MaterialModel::NeoHookean, 1, 1.0);
  const CantileverResult co = cantilever(MaterialModel::Corotational, 1, 1.0);
  ASSERT_TRUE(nh.converged && co.converged);
  std::printf("neo_hookean: tip %.4f, corotational %.4f, elastica %.4f\n", nh.measured, co.measured,
              nh.elastica);
  EXPECT_NEAR(nh.measured, co.measured, 0.01 * co.measured);
}

// Characterisation: the linear model ignores the shortening of the lever arm and follows
// beam theory, alpha / 3, which is 10 % over the elastica; at the same resolution it
// deflects more than the corotational model by about that (measured: 1.136 times, 4
// across). Required: more than 1.05 times.
TEST(Cantilever, LinearModelOvershootsTheElastica) {
  const CantileverResult lin = cantilever(MaterialModel::Linear, 1, 1.0);
  const CantileverResult co = cantilever(MaterialModel::Corotational, 1, 1.0);
  ASSERT_TRUE(lin.converged && co.converged);
  std::printf("linear: tip %.4f, corotational %.4f (ratio %.3f; beam theory / elastica %.3f)\n",
              lin.measured, co.measured, lin.measured / co.measured,
              lin.linear_beam / lin.elastica);
  EXPECT_GT(lin.measured, 1.05 * co.measured);
}

// The bar of the uniaxial stretch: 20 x 4 x 4, both ends fixed, stretched by 1e-4.
ModelSpec stretched_bar(MaterialModel model) {
  ModelSpec s = bar(model, 1);
  s.body.counts = {20, 4, 4};
  FaceCondition& pulled = s.boundaries.faces[static_cast<int>(Face::PlusX)];
  pulled.type = FaceType::Fixed;
  pulled.displacement.offset = Vec3(1e-4 * s.body.extent().x(), 0, 0);
  return s;
}

// Lateral contraction: the summed y displacement of the +y half of the middle section.
Real lateral(const Model& m, const std::vector<Vec3>& d) {
  Real sum = 0;
  for (Index p : m.op.rows) {
    const Int3 c = m.lattice.coord_of(p);
    if (c[0] == m.spec.body.counts[0] / 2 && c[1] >= m.spec.body.counts[1] / 2) sum += d[p].y();
  }
  return sum;
}

// Small strains (issue 11): the nonlinear models within 1 % of the linear one on a gravity
// sag (tip deflection 3.4e-3 of the length) and a uniaxial stretch by 1e-4.
TEST(SmallStrainLimit, GravitySagMatchesTheLinearModel) {
  for (const MaterialModel model : {MaterialModel::Corotational, MaterialModel::NeoHookean}) {
    ModelSpec s = bar(model, 1);
    s.gravity = Vec3(0, 0, -1e-6);
    ModelSpec l = s;
    l.material.model = MaterialModel::Linear;
    const Model m = build_model(s), linear = build_model(l);
    const std::vector<Vec3> none(m.particle_count(), Vec3::Zero());
    const StaticSolve nl = solve_static(m, linear, none), lin = solve_static(linear, linear, none);
    ASSERT_TRUE(nl.converged && lin.converged);
    const Real tip = end_mean(m, nl.d, 2), tip_linear = end_mean(linear, lin.d, 2);
    std::printf("%s: sag %.6e, linear %.6e\n", material_model_name(model), tip, tip_linear);
    EXPECT_NEAR(tip, tip_linear, 0.01 * std::abs(tip_linear));
  }
}

TEST(SmallStrainLimit, UniaxialStretchMatchesTheLinearModel) {
  for (const MaterialModel model : {MaterialModel::Corotational, MaterialModel::NeoHookean}) {
    ModelSpec s = stretched_bar(model);
    ModelSpec l = s;
    l.material.model = MaterialModel::Linear;
    const Model m = build_model(s), linear = build_model(l);
    const std::vector<Vec3> none(m.particle_count(), Vec3::Zero());
    const StaticSolve nl = solve_static(m, linear, none), lin = solve_static(linear, linear, none);
    ASSERT_TRUE(nl.converged && lin.converged);
    const Real axial = end_mean(m, nl.d, 0), axial_linear = end_mean(linear, lin.d, 0);
    const Real side = lateral(m, nl.d), side_linear = lateral(linear, lin.d);
    std::printf("%s: end %.6e (linear %.6e), lateral %.6e (linear %.6e)\n",
                material_model_name(model), axial, axial_linear, side, side_linear);
    EXPECT_NEAR(axial, axial_linear, 0.01 * std::abs(axial_linear));
    EXPECT_NEAR(side, side_linear, 0.01 * std::abs(side_linear));
    EXPECT_LT(side_linear, 0);  // it does contract
  }
}

// A piece freed by a full cut (issue 11): a bar 8 x 3 x 3 clamped at x = 0, cut through at
// its middle; the free half falls under gravity spinning about y at omega, undamped,
// explicit Beeman, for half a turn. Energy: kinetic + elastic + gravity of the whole body.
struct FreedPiece {
  Real turned;            // angle of the piece at the end, radians
  Real largest_gain;      // max over the run of E(t) - E(0), over the largest kinetic energy
  Real largest_loss;      // max over the run of E(0) - E(t), likewise
  Real piece_strain;      // largest |sigma_i(F) - 1| over the piece's cells at the end
  bool converged = true;  // every implicit solve
};

Real kinetic_energy(const Model& m, const State& s) {
  Real k = 0;
  for (Index p : m.op.rows) k += 0.5 * m.particle_mass * s.velocity[p].squaredNorm();
  return k;
}

Real elastic_energy(const Model& m, const std::vector<Vec3>& d) {
  if (m.spec.material.model != MaterialModel::Linear) return nonlinear_elastic_energy(m, d);
  std::vector<Vec3> kd(d.size(), Vec3::Zero());
  apply(m.op, d, kd, false);  // E = -1/2 m d . K d (K = -Hessian / m)
  Real e = 0;
  for (Index p : m.op.rows) e -= 0.5 * m.particle_mass * d[p].dot(kd[p]);
  return e;
}

FreedPiece freed_piece(MaterialModel model, IntegratorKind kind = IntegratorKind::Beeman,
                       Real dt_factor = 0.25) {
  ModelSpec spec;
  spec.body.counts = {8, 3, 3};
  spec.body.spacing = 0.5;
  spec.material = {50.0, 0.3, 0.0, 1.0};
  spec.material.model = MaterialModel::Corotational;  // the stencil, for the strain measure
  spec.gravity = Vec3(0, 0, -1.0);
  spec.boundaries.faces[static_cast<int>(Face::MinusX)].type = FaceType::Fixed;
  ModelSpec run_spec = spec;
  run_spec.material.model = model;
  Model measure = build_model(spec), m = build_model(run_spec);
  testing::cut_at_x(measure, 2.0);
  EXPECT_GT(testing::cut_at_x(m, 2.0).pairs_severed, 0);  // between x = 1.75 and 2.25
  State s = make_state(m);
  const Vec3 centre(3.0, 0.75, 0.75);
  const Real omega = 0.4;  // centrifugal strain rho omega^2 r^2 / E ~ 3e-3
  for (Index p : m.op.rows)
    if (m.reference_position[p].x() > 2.0)
      s.velocity[p] = Vec3(0, omega, 0).cross(m.reference_position[p] - centre);
  auto energy = [&](const State& st) {
    Real g = 0;
    for (Index p : m.op.rows) g -= m.particle_mass * spec.gravity.dot(st.displacement[p]);
    return kinetic_energy(m, st) + elastic_energy(m, st.displacement) + g;
  };
  FreedPiece r{};
  const Real e0 = energy(s);
  Real largest_kinetic = kinetic_energy(m, s), gain = 0, loss = 0;
  const Real dt = dt_factor * estimate_stability(m).dt_beeman;
  const Real duration = 3.14159265358979323846 / omega;  // half a turn
  IntegratorSettings settings;
  settings.kind = kind;
  settings.startup = StartupKind::Extrapolated;
  const int steps = static_cast<int>(duration / dt);
  for (int i = 0; i < steps; ++i) {
    step(m, s, dt, settings);
    r.converged = r.converged && s.solve.converged;
    const Real e = energy(s);
    gain = std::max(gain, e - e0);
    loss = std::max(loss, e0 - e);
    largest_kinetic = std::max(largest_kinetic, kinetic_energy(m, s));
  }
  r.largest_gain = gain / largest_kinetic;
  r.largest_loss = loss / largest_kinetic;
  // The piece's angle: of the chord between the centres of its two end layers.
  Vec3 near = Vec3::Zero(), far = Vec3::Zero();
  for (Index p : m.op.rows) {
    const Int3 c = m.lattice.coord_of(p);
    const Vec3 x = m.reference_position[p] + s.displacement[p];
    if (c[0] == 4) near += x;
    if (c[0] == 7) far += x;
  }
  const Vec3 chord = far - near;
  r.turned = std::atan2(-chord.z(), chord.x());
  if (r.turned < 0) r.turned += 2 * 3.14159265358979323846;
  // The true strain of the piece, the same measure for every model.
  const DeformationStencil& st = measure.deformation;
  for (Index c = 0; c < st.cell_count(); ++c) {
    if (measure.reference_position[st.cells[c]].x() < 2.0) continue;
    const Mat3 f = Mat3::Identity() + displacement_gradient(st, c, s.displacement);
    const Vec3 sigma = Eigen::JacobiSVD<Mat3>(f).singularValues();
    r.piece_strain = std::max(r.piece_strain, (sigma - Vec3::Ones()).cwiseAbs().maxCoeff());
  }
  return r;
}

// Measured (corotational and Neo-Hookean): see docs/nonlinear.md. Tolerances: the piece
// turns by omega t = pi within 0.1 rad (its centrifugal stretch and the wobble it starts
// with); the energy gains at most 1e-3 of the largest kinetic energy (Beeman's energy
// error at dt = dt_max / 4 is far below); the piece's strain stays below 0.05 (the spin's
// centrifugal strain is ~3e-3).
TEST(FreedPiece, FallsAndTurnsWithoutGainingEnergy) {
  for (const MaterialModel model : {MaterialModel::Corotational, MaterialModel::NeoHookean}) {
    const FreedPiece r = freed_piece(model);
    std::printf("%s: turned %.3f rad, energy gain %.2e, loss %.2e, piece strain %.2e\n",
                material_model_name(model), r.turned, r.largest_gain, r.largest_loss,
                r.piece_strain);
    EXPECT_NEAR(r.turned, 3.14159265358979323846, 0.1);
    EXPECT_LT(r.largest_gain, 1e-3);
    EXPECT_LT(r.piece_strain, 0.05);
  }
}

// Characterisation: the linear model resists the rotation (a turn by pi is a strain of -2
// on reference positions): the piece is strained by order one and turns less.
TEST(FreedPiece, LinearModelStrainsATurningPiece) {
  const FreedPiece r = freed_piece(MaterialModel::Linear);
  std::printf("linear: turned %.3f rad, energy gain %.2e, loss %.2e, piece strain %.2e\n", r.turned,
              r.largest_gain, r.largest_loss, r.piece_strain);
  EXPECT_GT(r.piece_strain, 0.2);
}

// --- The implicit integrators with the nonlinear models (docs/nonlinear.md) ---

// Runs an implicit scheme from rest to its steady state: T = 0, so only the scheme's own
// damping settles it (backward Euler: per step by 1 / sqrt(1 + (omega dt)^2), at most 0.45
// for omega dt >= 2, so 40 steps leave 1e-14 of the start).
std::vector<Vec3> settle(const Model& m, Real dt, bool& converged) {
  State s = make_state(m);
  IntegratorSettings settings;
  settings.kind = IntegratorKind::BackwardEuler;
  settings.solver.preconditioner = PreconditionerKind::Cholesky;
  converged = true;
  for (int i = 0; i < 40; ++i) {
    step(m, s, dt, settings);
    converged = converged && s.solve.converged;
  }
  return s.displacement;
}

// The implicit steady state is the explicit force's equilibrium (solve_static on the same
// model's forces): gravity sag of the bar (dt = 400: omega_1 dt ~ 2 for its first bending
// mode, omega_1 ~ 5e-3; 2e5 times the explicit limit). Required 1 % (the brief); measured
// in docs/nonlinear.md.
TEST(NonlinearImplicit, GravitySagEqualsTheExplicitEquilibrium) {
  for (const MaterialModel model : {MaterialModel::Corotational, MaterialModel::NeoHookean}) {
    ModelSpec s = bar(model, 1);
    s.gravity = Vec3(0, 0, -1e-6);
    ModelSpec l = s;
    l.material.model = MaterialModel::Linear;
    const Model m = build_model(s), linear = build_model(l);
    const std::vector<Vec3> none(m.particle_count(), Vec3::Zero());
    const StaticSolve explicit_static = solve_static(m, linear, none);
    ASSERT_TRUE(explicit_static.converged);
    bool converged = false;
    const std::vector<Vec3> d = settle(m, 400.0, converged);
    EXPECT_TRUE(converged);
    const Real tip = end_mean(m, d, 2), tip_static = end_mean(m, explicit_static.d, 2);
    std::printf("%s: implicit sag %.8e, explicit equilibrium %.8e (relative %.1e)\n",
                material_model_name(model), tip, tip_static, tip / tip_static - 1);
    EXPECT_NEAR(tip, tip_static, 0.01 * std::abs(tip_static));
  }
}

// The same for the uniaxial stretch (stretched_bar; dt = 6: omega dt ~ 2 for the axial
// mode, omega = pi c / L ~ 0.36).
TEST(NonlinearImplicit, UniaxialStretchEqualsTheExplicitEquilibrium) {
  for (const MaterialModel model : {MaterialModel::Corotational, MaterialModel::NeoHookean}) {
    ModelSpec s = stretched_bar(model);
    ModelSpec l = s;
    l.material.model = MaterialModel::Linear;
    const Model m = build_model(s), linear = build_model(l);
    const std::vector<Vec3> none(m.particle_count(), Vec3::Zero());
    const StaticSolve explicit_static = solve_static(m, linear, none);
    ASSERT_TRUE(explicit_static.converged);
    bool converged = false;
    const std::vector<Vec3> d = settle(m, 6.0, converged);
    EXPECT_TRUE(converged);
    const Real axial = end_mean(m, d, 0), axial_static = end_mean(m, explicit_static.d, 0);
    const Real side = lateral(m, d), side_static = lateral(m, explicit_static.d);
    std::printf("%s: implicit end %.8e (explicit %.8e), lateral %.8e (explicit %.8e)\n",
                material_model_name(model), axial, axial_static, side, side_static);
    EXPECT_NEAR(axial, axial_static, 0.01 * std::abs(axial_static));
    EXPECT_NEAR(side, side_static, 0.01 * std::abs(side_static));
  }
}

// The freed piece of FreedPiece.FallsAndTurnsWithoutGainingEnergy under backward Euler at
// dt = 10 dt_max, 40 times the explicit run's step: stable, no energy gain (tolerance 1e-3
// of the largest kinetic energy, as the explicit test), the piece not strained (< 0.05).
// Backward Euler damps the spin too (its tangent-line steps stretch the turning piece and
// the stretch is dissipated): it turns less than omega t = pi (measured in
// docs/nonlinear.md); required: more than half of it.
TEST(NonlinearImplicit, FreedPieceAtLargeStepDoesNotGainEnergy) {
  for (const MaterialModel model : {MaterialModel::Corotational, MaterialModel::NeoHookean}) {
    const FreedPiece r = freed_piece(model, IntegratorKind::BackwardEuler, 10.0);
    std::printf(
        "%s, backward Euler: turned %.3f rad, energy gain %.2e, loss %.2e, piece strain "
        "%.2e\n",
        material_model_name(model), r.turned, r.largest_gain, r.largest_loss, r.piece_strain);
    EXPECT_TRUE(r.converged);
    EXPECT_GT(r.turned, 0.5 * 3.14159265358979323846);
    EXPECT_LT(r.turned, 3.14159265358979323846 + 0.1);
    EXPECT_LT(r.largest_gain, 1e-3);
    EXPECT_LT(r.piece_strain, 0.05);
  }
}

// Characterisation: Newmark's average acceleration has no numerical damping, and with the
// nonlinear models it is not energy-stable at large steps (the trapezoidal rule is
// A-stable for linear systems only). Measured (docs/nonlinear.md): the corotational
// fixed-rotation step gains energy at every dt, growing with it (2.7e-4 of the largest
// kinetic energy at dt_max, 5.4e-2 at 10 dt_max); Neo-Hookean with Newton conserves it to
// 1e-5 up to 3 dt_max and diverges at 10 dt_max (Newton fails). Required: those signs.
TEST(NonlinearImplicit, NewmarkFreedPieceCharacterisation) {
  for (const MaterialModel model : {MaterialModel::Corotational, MaterialModel::NeoHookean})
    for (const Real factor : {1.0, 3.0, 10.0}) {
      const FreedPiece r = freed_piece(model, IntegratorKind::Newmark, factor);
      std::printf(
          "%s, Newmark at %.0f dt_max: turned %.3f rad, energy gain %.2e, loss %.2e, "
          "piece strain %.2e, converged %d\n",
          material_model_name(model), factor, r.turned, r.largest_gain, r.largest_loss,
          r.piece_strain, r.converged);
      const bool corotational = model == MaterialModel::Corotational;
      if (corotational && factor == 10.0) {
        EXPECT_GT(r.largest_gain, 1e-2);
      }
      if (!corotational && factor <= 3.0) {
        EXPECT_TRUE(r.converged);
        EXPECT_LT(r.largest_gain, 1e-3);
      }
    }
}

// A cut during an implicit nonlinear run: the bar of the freed-piece test hangs from its
// fixed face under gravity (Newmark, dt = 10 dt_max, T = 0.05) and is cut through at its
// middle; the freed half then falls freely: its internal forces sum to zero, so its centre
// of mass follows z0 + v0 t - g t^2 / 2 to the solves' tolerance (required: 1e-6 of the fall).
TEST(NonlinearImplicit, CutDuringAnImplicitRun) {
  for (const MaterialModel model : {MaterialModel::Corotational, MaterialModel::NeoHookean}) {
    ModelSpec spec;
    spec.body.counts = {8, 3, 3};
    spec.body.spacing = 0.5;
    spec.material = {50.0, 0.3, 0.05, 1.0};
    spec.material.model = model;
    spec.gravity = Vec3(0, 0, -1.0);
    spec.boundaries.faces[static_cast<int>(Face::MinusX)].type = FaceType::Fixed;
    Model m = build_model(spec);
    State s = make_state(m);
    IntegratorSettings settings;
    settings.kind = IntegratorKind::Newmark;
    const Real dt = 10 * estimate_stability(m).dt_beeman;
    for (int i = 0; i < 20; ++i) step(m, s, dt, settings);
    ASSERT_TRUE(s.solve.converged);
    ASSERT_GT(testing::cut_at_x(m, 2.0).pairs_severed, 0);
    mark_topology_change(s);
    auto centre = [&](Real& z, Real& w) {
      z = w = 0;
      int count = 0;
      for (Index p : m.op.rows)
        if (m.reference_position[p].x() > 2.0) {
          z += s.displacement[p].z();
          w += s.velocity[p].z();
          ++count;
        }
      z /= count;
      w /= count;
    };
    Real z0 = 0, w0 = 0;
    centre(z0, w0);
    const int steps = 30;
    bool converged = true;
    for (int i = 0; i < steps; ++i) {
      step(m, s, dt, settings);
      converged = converged && s.solve.converged;
    }
    Real z = 0, w = 0;
    centre(z, w);
    const Real t = steps * dt;
    const Real expected = z0 + w0 * t - 0.5 * t * t;
    std::printf("%s: freed half's centre fell %.8e, free fall %.8e (relative %.1e)\n",
                material_model_name(model), z - z0, expected - z0,
                (z - expected) / (expected - z0));
    EXPECT_TRUE(converged);
    EXPECT_NEAR(z, expected, 1e-6 * std::abs(expected - z0));
  }
}

}  // namespace
}  // namespace sphcut
