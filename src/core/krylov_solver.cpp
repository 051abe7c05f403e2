#include "sphcut/core/krylov_solver.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>

#include "sphcut/core/parallel.hpp"

namespace sphcut {
namespace {

// Rows per partial sum: fixed, so the order of additions does not depend on the threads.
constexpr Index chunk_rows = 1024;

Index chunk_count(Index rows) { return (rows + chunk_rows - 1) / chunk_rows; }

// sum over rows of f(particle), deterministically: chunks in parallel, each summed in row
// order, then the chunks' sums in chunk order.
template <class F>
Real reduce(const CompiledOperator& op, std::vector<Real>& partial, F f) {
  const Index rows = op.row_count();
  const Index chunks = chunk_count(rows);
#pragma omp parallel for schedule(static) if (rows > parallel_threshold)
  for (Index c = 0; c < chunks; ++c) {
    Real sum = 0;
    const Index end = std::min(rows, (c + 1) * chunk_rows);
    for (Index r = c * chunk_rows; r < end; ++r) sum += f(op.rows[r]);
    partial[static_cast<std::size_t>(c)] = sum;
  }
  Real total = 0;
  for (Index c = 0; c < chunks; ++c) total += partial[static_cast<std::size_t>(c)];
  return total;
}

Real dot(const CompiledOperator& op, std::vector<Real>& partial, const std::vector<Vec3>& x,
         const std::vector<Vec3>& y) {
  return reduce(op, partial, [&](Index i) { return x[i].dot(y[i]); });
}

// out = (I - beta K) x on the rows.
void apply_system(const CompiledOperator& op, Real beta, const std::vector<Vec3>& x,
                  std::vector<Vec3>& out) {
  const Index rows = op.row_count();
#pragma omp parallel for schedule(static) if (rows > parallel_threshold)
  for (Index r = 0; r < rows; ++r) {
    Vec3 sum = Vec3::Zero();
    for (Index e = op.offsets[r]; e < op.offsets[r + 1]; ++e)
      sum += op.blocks[e] * x[op.columns[e]];
    const Index i = op.rows[r];
    out[i] = x[i] - beta * sum;
  }
}

// out = M^-1 in (block Jacobi) on the rows.
void precondition(const CompiledOperator& op, const KrylovWorkspace& w, const std::vector<Vec3>& in,
                  std::vector<Vec3>& out) {
  const Index rows = op.row_count();
#pragma omp parallel for schedule(static) if (rows > parallel_threshold)
  for (Index r = 0; r < rows; ++r) {
    const Index i = op.rows[r];
    out[i] = w.preconditioner[static_cast<std::size_t>(r)] * in[i];
  }
}

// Loops over the rows of x_i = f(i): each row by one thread.
template <class F>
void for_rows(const CompiledOperator& op, F f) {
  const Index rows = op.row_count();
#pragma omp parallel for schedule(static) if (rows > parallel_threshold)
  for (Index r = 0; r < rows; ++r) f(op.rows[r]);
}

SolveReport conjugate_gradient(const CompiledOperator& op, const SolverSettings& settings,
                               KrylovWorkspace& w) {
  SolveReport report;
  report.method = KrylovMethod::ConjugateGradient;
  report.tolerance = settings.tolerance;
  const Real beta = w.beta;
  std::vector<Real>& partial = w.partial;
  const Real b_norm = std::sqrt(dot(op, partial, w.b, w.b));
  if (b_norm == 0) {
    for_rows(op, [&](Index i) { w.x[i].setZero(); });
    return report;
  }
  apply_system(op, beta, w.x, w.t);
  for_rows(op, [&](Index i) { w.r[i] = w.b[i] - w.t[i]; });
  Real r_norm = std::sqrt(dot(op, partial, w.r, w.r));
  precondition(op, w, w.r, w.z);
  for_rows(op, [&](Index i) { w.p[i] = w.z[i]; });
  Real rz = dot(op, partial, w.r, w.z);
  int it = 0;
  while (r_norm > settings.tolerance * b_norm && it < settings.max_iterations) {
    apply_system(op, beta, w.p, w.t);
    const Real pq = dot(op, partial, w.p, w.t);
    if (!(pq > 0)) break;  // not positive definite (or a non-finite value): give up
    const Real alpha = rz / pq;
    for_rows(op, [&](Index i) {
      w.x[i] += alpha * w.p[i];
      w.r[i] -= alpha * w.t[i];
    });
    ++it;
    r_norm = std::sqrt(dot(op, partial, w.r, w.r));
    precondition(op, w, w.r, w.z);
    const Real rz_next = dot(op, partial, w.r, w.z);
    const Real gamma = rz_next / rz;
    rz = rz_next;
    for_rows(op, [&](Index i) { w.p[i] = w.z[i] + gamma * w.p[i]; });
  }
  report.iterations = it;
  report.residual = r_norm / b_norm;
  report.converged = r_norm <= settings.tolerance * b_norm;
  return report;
}

// Right-preconditioned BiCGSTAB (van der Vorst 1992, Algorithm 'BiCGSTAB' with M^-1
// applied to the search directions).
SolveReport bicgstab(const CompiledOperator& op, const SolverSettings& settings,
                     KrylovWorkspace& w) {
  SolveReport report;
  report.method = KrylovMethod::BiCgStab;
  report.tolerance = settings.tolerance;
  const Real beta = w.beta;
  std::vector<Real>& partial = w.partial;
  const Real b_norm = std::sqrt(dot(op, partial, w.b, w.b));
  if (b_norm == 0) {
    for_rows(op, [&](Index i) { w.x[i].setZero(); });
    return report;
  }
  const Real target = settings.tolerance * b_norm;
  auto restart = [&] {
    apply_system(op, beta, w.x, w.t);
    for_rows(op, [&](Index i) {
      w.r[i] = w.b[i] - w.t[i];
      w.r0[i] = w.r[i];
      w.p[i].setZero();
      w.v[i].setZero();
    });
    return std::sqrt(dot(op, partial, w.r, w.r));
  };
  Real r_norm = restart();
  Real rho = 1, alpha = 1, omega = 1;
  int it = 0;
  while (r_norm > target && it < settings.max_iterations) {
    const Real rho_next = dot(op, partial, w.r0, w.r);
    if (rho_next == 0 || omega == 0 || !std::isfinite(rho_next)) {
      // Breakdown: start again from the current iterate with a fresh shadow residual.
      r_norm = restart();
      rho = alpha = omega = 1;
      if (!std::isfinite(r_norm)) break;
      ++it;
      continue;
    }
    const Real gamma = (rho_next / rho) * (alpha / omega);
    rho = rho_next;
    for_rows(op, [&](Index i) { w.p[i] = w.r[i] + gamma * (w.p[i] - omega * w.v[i]); });
    precondition(op, w, w.p, w.z);  // z = M^-1 p
    apply_system(op, beta, w.z, w.v);
    const Real r0v = dot(op, partial, w.r0, w.v);
    if (r0v == 0 || !std::isfinite(r0v)) break;
    alpha = rho / r0v;
    for_rows(op, [&](Index i) {
      w.x[i] += alpha * w.z[i];
      w.s[i] = w.r[i] - alpha * w.v[i];
    });
    ++it;
    const Real s_norm = std::sqrt(dot(op, partial, w.s, w.s));
    if (s_norm <= target) {
      for_rows(op, [&](Index i) { w.r[i] = w.s[i]; });
      r_norm = s_norm;
      break;
    }
    precondition(op, w, w.s, w.z);  // z = M^-1 s
    apply_system(op, beta, w.z, w.t);
    const Real tt = dot(op, partial, w.t, w.t);
    omega = tt > 0 ? dot(op, partial, w.t, w.s) / tt : 0;
    for_rows(op, [&](Index i) {
      w.x[i] += omega * w.z[i];
      w.r[i] = w.s[i] - omega * w.t[i];
    });
    r_norm = std::sqrt(dot(op, partial, w.r, w.r));
  }
  report.iterations = it;
  report.residual = r_norm / b_norm;
  report.converged = r_norm <= target;
  return report;
}

}  // namespace

Real operator_asymmetry(const CompiledOperator& op, Index particle_count) {
  std::vector<Index> row_of(static_cast<std::size_t>(particle_count), -1);
  for (Index r = 0; r < op.row_count(); ++r) row_of[static_cast<std::size_t>(op.rows[r])] = r;
  Real largest = 0, difference = 0;
  for (Index r = 0; r < op.row_count(); ++r) {
    const Index a = op.rows[r];
    for (Index e = op.offsets[r]; e < op.offsets[r + 1]; ++e) {
      largest = std::max(largest, op.blocks[e].cwiseAbs().maxCoeff());
      const Index c = row_of[static_cast<std::size_t>(op.columns[e])];
      Mat3 transposed = Mat3::Zero();
      if (c >= 0) {
        // Columns of a row are sorted (compile.cpp merges them by column).
        const auto begin = op.columns.begin() + op.offsets[c];
        const auto end = op.columns.begin() + op.offsets[c + 1];
        const auto it = std::lower_bound(begin, end, a);
        if (it != end && *it == a) transposed = op.blocks[it - op.columns.begin()].transpose();
      }
      difference = std::max(difference, (op.blocks[e] - transposed).cwiseAbs().maxCoeff());
    }
  }
  return largest > 0 ? difference / largest : 0;
}

void prepare_workspace(const CompiledOperator& op, Index particle_count, Real beta,
                       KrylovWorkspace& w) {
  const std::size_t n = static_cast<std::size_t>(particle_count);
  for (std::vector<Vec3>* v : {&w.b, &w.x, &w.r, &w.r0, &w.p, &w.v, &w.s, &w.z, &w.t})
    if (v->size() != n) v->assign(n, Vec3::Zero());
  w.partial.resize(static_cast<std::size_t>(chunk_count(op.row_count())));
  if (!w.valid) {
    w.asymmetry = operator_asymmetry(op, particle_count);
    w.symmetric = w.asymmetry <= symmetry_tolerance;
    w.beta = -1;
  }
  if (!w.valid || w.beta != beta) {
    w.preconditioner.resize(static_cast<std::size_t>(op.row_count()));
    const Index rows = op.row_count();
#pragma omp parallel for schedule(static) if (rows > parallel_threshold)
    for (Index r = 0; r < rows; ++r) {
      Mat3 diagonal = Mat3::Identity();
      for (Index e = op.offsets[r]; e < op.offsets[r + 1]; ++e)
        if (op.columns[e] == op.rows[r]) diagonal -= beta * op.blocks[e];
      // Symmetrised for CG, whose preconditioner must be symmetric (it is already, up to
      // round-off, when K is).
      if (w.symmetric) diagonal = 0.5 * (diagonal + diagonal.transpose()).eval();
      w.preconditioner[static_cast<std::size_t>(r)] = diagonal.inverse();
    }
    w.beta = beta;
  }
  w.valid = true;
}

SolveReport solve_implicit_system(const CompiledOperator& op, const SolverSettings& settings,
                                  KrylovWorkspace& work) {
  KrylovMethod method = settings.method;
  if (method == KrylovMethod::Automatic)
    method = work.symmetric ? KrylovMethod::ConjugateGradient : KrylovMethod::BiCgStab;
  return method == KrylovMethod::ConjugateGradient ? conjugate_gradient(op, settings, work)
                                                   : bicgstab(op, settings, work);
}

}  // namespace sphcut
