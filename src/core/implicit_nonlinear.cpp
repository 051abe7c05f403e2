#include "sphcut/core/implicit_nonlinear.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "sphcut/core/clamp.hpp"
#include "sphcut/core/deformation_gradient.hpp"
#include "sphcut/core/hyperelastic.hpp"
#include "sphcut/core/implicit_integrator.hpp"
#include "sphcut/core/krylov_solver.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/core/nonlinear_force.hpp"
#include "sphcut/core/parallel.hpp"
#include "sphcut/core/state.hpp"

namespace sphcut {
namespace {

using Mat9 = Eigen::Matrix<Real, 9, 9>;

// dP_ik / dF_jl at (3 i + k, 3 j + l) of the rotated Hooke law P = R sigma(sym(R^T F) - I),
// R held fixed: lambda R_ik R_jl + mu (delta_ij delta_kl + R_il R_jk). R = I: Hooke's.
Mat9 rotated_hooke(const LameParameters& l, const Mat3& r) {
  Mat9 c;
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k)
      for (int j = 0; j < 3; ++j)
        for (int m = 0; m < 3; ++m)
          c(3 * i + k, 3 * j + m) =
              l.lambda * r(i, k) * r(j, m) + l.mu * ((i == j) * (k == m) + r(i, m) * r(j, k));
  return c;
}

Real levi_civita(int i, int j, int k) { return 0.5 * (i - j) * (j - k) * (k - i); }

// d^2 psi / dF^2 of the stable Neo-Hookean model (hyperelastic.hpp), P = mu F + lambda'
// (J - alpha) cof F: mu I + lambda' vec(cof F) vec(cof F)^T + lambda' (J - alpha) d^2 J /
// dF^2, with d^2 J / dF_ik dF_jl = sum_mn eps_ijm eps_kln F_mn.
Mat9 neo_hookean_tangent(const LameParameters& l, const Mat3& f) {
  const Real mu = l.mu, lambda = l.lambda + l.mu, alpha = 1.0 + l.mu / lambda;
  Mat3 cof;
  cof.col(0) = f.col(1).cross(f.col(2));
  cof.col(1) = f.col(2).cross(f.col(0));
  cof.col(2) = f.col(0).cross(f.col(1));
  const Real j_term = lambda * (f.determinant() - alpha);
  Mat9 c = mu * Mat9::Identity();
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k)
      for (int j = 0; j < 3; ++j)
        for (int m = 0; m < 3; ++m) {
          Real hessian = 0;
          for (int a = 0; a < 3; ++a)
            for (int b = 0; b < 3; ++b)
              hessian += levi_civita(i, j, a) * levi_civita(k, m, b) * f(a, b);
          c(3 * i + k, 3 * j + m) += lambda * cof(i, k) * cof(j, m) + j_term * hessian;
        }
  return c;
}

// The block of column `column` in row r of `op` (columns sorted).
Mat3& block_at(CompiledOperator& op, Index r, Index column) {
  const auto begin = op.columns.begin() + op.offsets[r];
  const auto end = op.columns.begin() + op.offsets[r + 1];
  const auto it = std::lower_bound(begin, end, column);
  if (it == end || *it != column)
    throw std::logic_error("nonlinear_tangent: a pair of the energy cells is not in model.op");
  return op.blocks[static_cast<std::size_t>(it - op.columns.begin())];
}

}  // namespace

CompiledOperator nonlinear_tangent(const Model& model, const std::vector<Vec3>& displacement,
                                   Real rate_weight) {
  const Material& material = model.spec.material;
  if (material.model == MaterialModel::Linear)
    throw std::logic_error("nonlinear_tangent: the material is linear");
  const DeformationStencil& s = model.deformation;
  if (s.cell_of.size() != model.kind.size())
    throw std::logic_error("nonlinear_tangent: the deformation stencil is stale");
  const Real t = material.relaxation_time;
  const Real volume = model.particle_volume;
  const Real damping = rate_weight * t;  // K_u = T (elastic and hourglass parts alike)
  const Real hourglass_scale = 1.0 + damping;

  // Per cell: V (C_d + rate_weight T C_R) and Gamma_c = sum_b gamma_cb o_b o_b^T.
  const Index cells = s.cell_count();
  std::vector<Mat9> tangent(static_cast<std::size_t>(cells));
  std::vector<Mat3> gamma(static_cast<std::size_t>(cells));
#pragma omp parallel for schedule(static) if (cells > parallel_threshold)
  for (Index c = 0; c < cells; ++c) {
    const Mat3 f = Mat3::Identity() + displacement_gradient(s, c, displacement);
    const Mat9 rotated = rotated_hooke(model.lame, polar_rotation(f));
    const Mat9 elastic =
        material.model == MaterialModel::NeoHookean ? neo_hookean_tangent(model.lame, f) : rotated;
    tangent[static_cast<std::size_t>(c)] = volume * (elastic + damping * rotated);
    Mat3 g = Mat3::Zero();
    for (Index e = s.offsets[c]; e < s.offsets[c + 1]; ++e)
      g += s.entries[e].hourglass * s.entries[e].offset * s.entries[e].offset.transpose();
    gamma[static_cast<std::size_t>(c)] = hourglass_scale * g;
  }

  // Per row p: -(1 / rho V) sum over p's incidences (e, coefficient) of coefficient
  // d f_e / d Delta_e' d Delta_e' / d d_q, f_e = V P g_e + the hourglass force, with
  //   V dP[v g_e'^T] g_e = M v,   M_ij = sum_kl C_(ik)(jl) g_e,k g_e',l,
  //   hourglass: h I, h = gamma_e delta_ee' - gamma_e g_e'.o_e - gamma_e' g_e.o_e'
  //                       + g_e^T Gamma g_e'.
  CompiledOperator op;
  op.rows = model.op.rows;
  op.offsets = model.op.offsets;
  op.columns = model.op.columns;
  op.blocks.assign(model.op.columns.size(), Mat3::Zero());
  op.constant.assign(model.op.rows.size(), Vec3::Zero());
  const Real scale = -1.0 / (material.density * volume);
  const Index rows = op.row_count();
#pragma omp parallel for schedule(static) if (rows > parallel_threshold)
  for (Index r = 0; r < rows; ++r) {
    const Index p = op.rows[r];
    for (Index i = s.incidence_offsets[p]; i < s.incidence_offsets[p + 1]; ++i) {
      const StencilIncidence& inc = s.incidences[i];
      const Index c = s.entry_cell[inc.entry];
      const Mat9& cc = tangent[static_cast<std::size_t>(c)];
      const Mat3& gc = gamma[static_cast<std::size_t>(c)];
      const StencilEntry& x = s.entries[inc.entry];
      const Vec3& a = x.gradient;
      Mat3 contracted[3];  // (i, j) of sum_k C_(ik)(jl) a_k, for each l
      for (int l = 0; l < 3; ++l)
        for (int ii = 0; ii < 3; ++ii)
          for (int jj = 0; jj < 3; ++jj)
            contracted[l](ii, jj) = cc(3 * ii + 0, 3 * jj + l) * a[0] +
                                    cc(3 * ii + 1, 3 * jj + l) * a[1] +
                                    cc(3 * ii + 2, 3 * jj + l) * a[2];
      const Vec3 ga = gc * a;  // Gamma g_e (Gamma symmetric)
      const Real factor = scale * inc.coefficient;
      Mat3 own = Mat3::Zero();  // the cell particle's column: -sum over e'
      for (Index e = s.offsets[c]; e < s.offsets[c + 1]; ++e) {
        const StencilEntry& y = s.entries[e];
        const Vec3& b = y.gradient;
        Real h =
            -hourglass_scale * (x.hourglass * b.dot(x.offset) + y.hourglass * a.dot(y.offset)) +
            ga.dot(b);
        if (e == inc.entry) h += hourglass_scale * x.hourglass;
        Mat3 m = contracted[0] * b[0] + contracted[1] * b[1] + contracted[2] * b[2];
        m.diagonal().array() += h;
        m *= factor;
        block_at(op, r, y.particle) += y.sign * m;
        own -= m;
      }
      block_at(op, r, s.cells[c]) += own;
    }
  }
  return op;
}

namespace {

Real norm_over(const std::vector<Index>& rows, const std::vector<Vec3>& v) {
  Real sum = 0;  // in row order: deterministic
  for (const Index i : rows) sum += v[i].squaredNorm();
  return std::sqrt(sum);
}

}  // namespace

NewtonReport implicit_nonlinear_step(const Model& model, const std::vector<Clamp>* clamps,
                                     const ClampWorkspace* workspace, State& state, Real dt,
                                     const IntegratorSettings& settings,
                                     const NewtonSettings& newton) {
  const MaterialModel kind = model.spec.material.model;
  if (!is_implicit(settings.kind))
    throw std::invalid_argument("implicit_nonlinear_step: not an implicit integrator");
  if (kind == MaterialModel::Linear)
    throw std::invalid_argument("implicit_nonlinear_step: the material is linear");
  if ((clamps == nullptr) != (workspace == nullptr))
    throw std::invalid_argument("implicit_nonlinear_step: clamps need their workspace");
  const bool euler = settings.kind == IntegratorKind::BackwardEuler;
  // The fixed-rotation step (one linear solve); with newton.corotational_newton the
  // corotational model takes Newton's path like the Neo-Hookean one.
  const bool corotational = kind == MaterialModel::Corotational && !newton.corotational_newton;
  const Real t = model.spec.material.relaxation_time;
  const std::vector<Index>& rows = model.op.rows;
  const Index n = model.particle_count();
  auto held = [&](Index i) {
    return clamps != nullptr && workspace->held[static_cast<std::size_t>(i)] != 0;
  };

  // a(d0, u0) of the true force, the clamps at their motion of t.
  if (clamps != nullptr) apply_clamps(model, *clamps, state.time, state);
  std::vector<Vec3> a_start(static_cast<std::size_t>(n), Vec3::Zero());
  evaluate_acceleration(model, state.displacement, state.velocity, state.work, a_start);
  if (!state.acceleration_valid) {
    for (const Index i : rows) state.acceleration[i] = a_start[i];
    state.acceleration_valid = true;
  }

  // The linearisation of the corotational step: K_R, with c_R in its constant.
  CompiledOperator fixed;
  if (corotational) {
    fixed = nonlinear_tangent(model, state.displacement, 0);
    std::vector<Vec3>& w0 = state.scratch_velocity;  // scratch until the iterate fills it
    for (const Index i : rows) w0[i] = state.displacement[i] + t * state.velocity[i];
    apply(fixed, w0, state.scratch_displacement, false);
    for (Index r = 0; r < fixed.row_count(); ++r) {
      const Index i = fixed.rows[static_cast<std::size_t>(r)];
      fixed.constant[static_cast<std::size_t>(r)] = a_start[i] - state.scratch_displacement[i];
    }
  }
  if (clamps != nullptr) apply_clamps(model, *clamps, state.time + dt, state);

  // The iterate x and the state it stands for (scratch_displacement, scratch_velocity;
  // the clamped rows keep their prescribed values of t + dt there).
  const std::vector<Vec3>& d0 = state.displacement;
  const std::vector<Vec3>& u0 = state.velocity;
  const std::vector<Vec3>& a0 = state.acceleration;
  std::vector<Vec3>& dk = state.scratch_displacement;
  std::vector<Vec3>& uk = state.scratch_velocity;
  std::vector<Vec3> x(static_cast<std::size_t>(n), Vec3::Zero());
  std::vector<Vec3> ak(static_cast<std::size_t>(n), Vec3::Zero());
  std::vector<Vec3> residual(static_cast<std::size_t>(n), Vec3::Zero());
  const Real half = 0.5 * dt, quarter = 0.25 * dt * dt;
  auto residual_norm = [&] {
    for (const Index i : rows) {
      if (held(i)) continue;
      if (euler) {
        dk[i] = d0[i] + dt * (u0[i] + x[i]);
        uk[i] = u0[i] + x[i];
      } else {
        const Vec3 sum = 2 * a0[i] + x[i];
        dk[i] = d0[i] + dt * u0[i] + quarter * sum;
        uk[i] = u0[i] + half * sum;
      }
    }
    if (corotational) {
      std::vector<Vec3>& w = state.work;
      if (w.size() < static_cast<std::size_t>(n)) w.resize(static_cast<std::size_t>(n));
      for (const Index i : rows) w[i] = dk[i] + t * uk[i];
      apply(fixed, w, ak);
    } else {
      evaluate_acceleration(model, dk, uk, state.work, ak);
    }
    for (const Index i : rows) {
      if (held(i))
        residual[i].setZero();
      else if (euler)
        residual[i] = x[i] - dt * ak[i];
      else
        residual[i] = a0[i] + x[i] - ak[i];
    }
    return norm_over(rows, residual);
  };

  const Real beta = euler ? dt * dt : quarter;
  const Real rate_weight = euler ? 1.0 / dt : 2.0 / dt;
  KrylovWorkspace& w = state.solver_work;
  static const std::vector<std::uint8_t> none;
  w.fixed = clamps != nullptr ? workspace->held : none;

  NewtonReport report;
  const Real initial = residual_norm();
  // Round-off floor: forces are sums of terms of the unit-strain size E / (rho dx) (which
  // cancel in a body at rest, rotated or not), so a residual of 1e-12 of that (per row,
  // times dt for backward Euler's) is what round-off leaves; 1e-6 |r(0)| cannot go below.
  const Material& material = model.spec.material;
  const Real floor = 1e-12 * material.youngs_modulus /
                     (material.density * model.lattice.body.spacing) * (euler ? dt : 1.0) *
                     std::sqrt(static_cast<Real>(rows.size()));
  const Real target = std::max(newton.tolerance * initial, floor);
  Real current = initial;
  SolveReport last;
  int krylov = 0;
  bool solves_converged = true;
  while (current > target) {
    if (report.iterations == newton.max_iterations) break;
    CompiledOperator tangent;
    if (!corotational) tangent = nonlinear_tangent(model, dk, rate_weight);
    const CompiledOperator& op = corotational ? fixed : tangent;
    // A new operator each solve: the preconditioner and symmetry are measured again (a kept
    // factorisation serves as the preconditioner of the changed operator, as across cuts).
    w.valid = false;
    prepare_workspace(op, n, corotational ? beta * (1.0 + rate_weight * t) : beta, w,
                      settings.solver.preconditioner);
    const bool first = report.iterations == 0;
    for (const Index i : rows) {
      w.b[i] = -residual[i];
      if (!first)
        w.x[i].setZero();
      else if (euler)
        w.x[i] = dt * state.acceleration[i];  // the previous step's change, as the linear path
      else
        w.x[i] = state.history >= 1 ? Vec3(state.acceleration[i] - state.previous_acceleration[i])
                                    : Vec3::Zero();
    }
    last = solve_implicit_system(op, settings.solver, w);
    krylov += last.iterations;
    solves_converged = solves_converged && last.converged;
    for (const Index i : rows) x[i] += w.x[i];
    ++report.iterations;
    current = residual_norm();
    if (corotational) break;  // the fixed-rotation system is linear: one solve is its solution
  }
  report.krylov_iterations = krylov;
  report.residual = initial > 0 ? current / initial : 0;
  report.converged = solves_converged && (corotational || current <= target);

  for (const Index i : rows) {
    if (held(i)) continue;  // already at t + dt
    state.previous_acceleration[i] = state.acceleration[i];
    if (euler) {
      state.velocity[i] += x[i];
      state.displacement[i] += dt * state.velocity[i];
      state.acceleration[i] = x[i] / dt;  // the scheme's own, as the linear path
    } else {
      const Vec3 sum = 2 * state.acceleration[i] + x[i];
      state.displacement[i] += dt * state.velocity[i] + quarter * sum;
      state.velocity[i] += half * sum;
      state.acceleration[i] += x[i];
    }
  }
  if (clamps != nullptr) {  // the force on the clamped rows at t + dt (clamp_reaction)
    evaluate_acceleration(model, state.displacement, state.velocity, state.work, ak);
    for (const Index i : rows)
      if (held(i)) {
        state.previous_acceleration[i] = state.acceleration[i];
        state.acceleration[i] = ak[i];
      }
  }
  last.iterations = krylov;
  last.converged = report.converged;
  state.solve = last;
  state.history = std::min(state.history + 1, 2);
  state.time += dt;
  ++state.step;
  return report;
}

}  // namespace sphcut
