#include "sphcut/core/krylov_solver.hpp"

#include <Eigen/IterativeLinearSolvers>
#include <Eigen/LU>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>

#include "sphcut/core/parallel.hpp"

namespace sphcut {

// A factorisation of I - beta K over the free rows at the time it was computed, with the
// particle of each block of unknowns.
struct SparseFactor {
  using Matrix = Eigen::SparseMatrix<Real>;
  PreconditionerKind kind = PreconditionerKind::Cholesky;
  Real beta = 0;
  std::vector<Index> slot;  // (particles then) block of unknowns of the particle, -1: none
  Index blocks = 0;
  // Floating-point operations of the factorisation (sum over columns of L of their squared
  // counts) over those of one CG iteration with it (the block product and two triangular
  // solves): how many extra iterations make refactoring worth it.
  Real worth_iterations = 0;
  Eigen::SimplicialLLT<Matrix, Eigen::Lower, Eigen::AMDOrdering<int>> cholesky;
  Eigen::IncompleteCholesky<Real, Eigen::Lower, Eigen::AMDOrdering<int>> incomplete;
};

namespace {

bool is_fixed(const KrylovWorkspace& w, Index i) {
  return !w.fixed.empty() && w.fixed[static_cast<std::size_t>(i)] != 0;
}

// Null when the factorisation fails (the matrix not positive definite in round-off).
std::shared_ptr<const SparseFactor> factorise(const CompiledOperator& op, Index particle_count,
                                              Real beta, const KrylovWorkspace& w,
                                              PreconditionerKind kind) {
  auto f = std::make_shared<SparseFactor>();
  f->kind = kind;
  f->beta = beta;
  f->slot.assign(static_cast<std::size_t>(particle_count), -1);
  for (Index r = 0; r < op.row_count(); ++r)
    if (!is_fixed(w, op.rows[r])) f->slot[static_cast<std::size_t>(op.rows[r])] = f->blocks++;
  std::vector<Eigen::Triplet<Real>> entries;
  entries.reserve(op.columns.size() * 6);  // the lower triangle and the diagonal blocks
  for (Index r = 0; r < op.row_count(); ++r) {
    const Index a = f->slot[static_cast<std::size_t>(op.rows[r])];
    if (a < 0) continue;
    for (Index e = op.offsets[r]; e < op.offsets[r + 1]; ++e) {
      const Index col = op.columns[e];
      const Index b = col < particle_count ? f->slot[static_cast<std::size_t>(col)] : -1;
      if (b < 0 || b > a) continue;  // a fixed column (its value is in the right-hand side)
      // A cut's explicit zeros (compile.hpp) are no couplings: left out, the factor's
      // pattern and so its bits are a fresh compile's (a resumed run's).
      if (b != a && is_explicit_zero(entry_block(op, r, e))) continue;
      Mat3 block = -beta * entry_block(op, r, e);
      if (b == a) block += Mat3::Identity();
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
          if (3 * a + i >= 3 * b + j) entries.emplace_back(3 * a + i, 3 * b + j, block(i, j));
    }
  }
  SparseFactor::Matrix m(3 * f->blocks, 3 * f->blocks);
  m.setFromTriplets(entries.begin(), entries.end());
  const SparseFactor::Matrix* l = nullptr;
  if (kind == PreconditionerKind::Cholesky) {
    f->cholesky.compute(m);
    if (f->cholesky.info() != Eigen::Success) return nullptr;
    l = &f->cholesky.matrixL().nestedExpression();
  } else {
    f->incomplete.compute(m);
    if (f->incomplete.info() != Eigen::Success) return nullptr;
    l = &f->incomplete.matrixL();
  }
  Real factor_flops = 0;
  for (Index j = 0; j < l->outerSize(); ++j) {
    const Real c = static_cast<Real>(l->outerIndexPtr()[j + 1] - l->outerIndexPtr()[j]);
    factor_flops += c * c;
  }
  std::size_t couplings = 0;
  for (Index r = 0; r < op.row_count(); ++r)
    for (Index e = op.offsets[r]; e < op.offsets[r + 1]; ++e)
      couplings += is_explicit_zero(entry_block(op, r, e)) ? 0 : 1;
  const Real iteration_flops =
      18 * static_cast<Real>(couplings) + 4 * static_cast<Real>(l->nonZeros());
  f->worth_iterations = factor_flops / iteration_flops;
  return f;
}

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

// out = (I - beta K) x on the free rows, out = x on the fixed ones (where x stays 0). K x
// by the compiled operator's `apply`, which reads the lattice's shared stencil for the
// rows that are bitwise the stencil (shared_stencil.hpp): the same products summed in the
// same order as the rows' own blocks, so the result is bit for bit the same.
void apply_system(const CompiledOperator& op, KrylovWorkspace& w, const std::vector<Vec3>& x,
                  std::vector<Vec3>& out) {
  const Index rows = op.row_count();
  const Real beta = w.beta;
  apply(op, x, w.product, false);
#pragma omp parallel for schedule(static) if (rows > parallel_threshold)
  for (Index r = 0; r < rows; ++r) {
    const Index i = op.rows[r];
    out[i] = is_fixed(w, i) ? x[i] : Vec3(x[i] - beta * w.product[i]);
  }
}

// out = M^-1 in on the rows: block Jacobi, or the factor on the rows it has (on one thread)
// and block Jacobi on the others. Either is symmetric positive definite: the factor's part
// is a principal submatrix of the inverse of a symmetric positive definite matrix.
void precondition(const CompiledOperator& op, KrylovWorkspace& w, const std::vector<Vec3>& in,
                  std::vector<Vec3>& out) {
  const Index rows = op.row_count();
  if (w.multigrid) {
    // The V-cycle over the free rows it was built for: those of the current operator.
    const MultigridHierarchy& h = *w.multigrid;
    const std::vector<Index>& particle = h.particle;
    const Index n = static_cast<Index>(particle.size());
#pragma omp parallel for schedule(static) if (n > parallel_threshold)
    for (Index k = 0; k < n; ++k) w.multigrid_in[k] = in[particle[k]];
    apply_multigrid(h, w.multigrid_scratch, w.multigrid_in, w.multigrid_out);
#pragma omp parallel for schedule(static) if (rows > parallel_threshold)
    for (Index r = 0; r < rows; ++r) out[op.rows[r]].setZero();  // the fixed rows
#pragma omp parallel for schedule(static) if (n > parallel_threshold)
    for (Index k = 0; k < n; ++k) out[particle[k]] = w.multigrid_out[k];
    return;
  }
  if (w.factor) {
    const SparseFactor& f = *w.factor;
    const auto slot = [&](Index i) {
      return i < static_cast<Index>(f.slot.size()) ? f.slot[static_cast<std::size_t>(i)] : -1;
    };
    w.factor_in.setZero(3 * f.blocks);
    for (Index r = 0; r < rows; ++r) {
      const Index i = op.rows[r], a = slot(i);
      if (a >= 0 && !is_fixed(w, i)) w.factor_in.segment<3>(3 * a) = in[i];
    }
    if (f.kind == PreconditionerKind::Cholesky)
      w.factor_out = f.cholesky.solve(w.factor_in);
    else
      w.factor_out = f.incomplete.solve(w.factor_in);
    for (Index r = 0; r < rows; ++r) {
      const Index i = op.rows[r], a = slot(i);
      if (is_fixed(w, i))
        out[i].setZero();
      else if (a >= 0)
        out[i] = w.factor_out.segment<3>(3 * a);
      else
        out[i] = w.preconditioner[static_cast<std::size_t>(r)] * in[i];
    }
    return;
  }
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
  std::vector<Real>& partial = w.partial;
  const Real b_norm = std::sqrt(dot(op, partial, w.b, w.b));
  if (b_norm == 0) {
    for_rows(op, [&](Index i) { w.x[i].setZero(); });
    return report;
  }
  apply_system(op, w, w.x, w.t);
  for_rows(op, [&](Index i) { w.r[i] = w.b[i] - w.t[i]; });
  Real r_norm = std::sqrt(dot(op, partial, w.r, w.r));
  precondition(op, w, w.r, w.z);
  for_rows(op, [&](Index i) { w.p[i] = w.z[i]; });
  Real rz = dot(op, partial, w.r, w.z);
  int it = 0;
  while (r_norm > settings.tolerance * b_norm && it < settings.max_iterations) {
    apply_system(op, w, w.p, w.t);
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
  std::vector<Real>& partial = w.partial;
  const Real b_norm = std::sqrt(dot(op, partial, w.b, w.b));
  if (b_norm == 0) {
    for_rows(op, [&](Index i) { w.x[i].setZero(); });
    return report;
  }
  const Real target = settings.tolerance * b_norm;
  auto restart = [&] {
    apply_system(op, w, w.x, w.t);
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
    apply_system(op, w, w.z, w.v);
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
    apply_system(op, w, w.z, w.t);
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
      largest = std::max(largest, entry_block(op, r, e).cwiseAbs().maxCoeff());
      const Index c = row_of[static_cast<std::size_t>(op.columns[e])];
      Mat3 transposed = Mat3::Zero();
      if (c >= 0) {
        // Columns of a row are sorted (compile.cpp merges them by column).
        const auto begin = op.columns.begin() + op.offsets[c];
        const auto end = op.columns.begin() + op.offsets[c + 1];
        const auto it = std::lower_bound(begin, end, a);
        if (it != end && *it == a)
          transposed = entry_block(op, c, static_cast<Index>(it - op.columns.begin())).transpose();
      }
      difference = std::max(difference, (entry_block(op, r, e) - transposed).cwiseAbs().maxCoeff());
    }
  }
  return largest > 0 ? difference / largest : 0;
}

void prepare_workspace(const CompiledOperator& op, Index particle_count, Real beta,
                       KrylovWorkspace& w, PreconditionerKind preconditioner,
                       const Lattice* lattice) {
  const std::size_t n = static_cast<std::size_t>(particle_count);
  for (std::vector<Vec3>* v : {&w.b, &w.x, &w.r, &w.r0, &w.p, &w.v, &w.s, &w.z, &w.t, &w.product})
    if (v->size() != n) v->assign(n, Vec3::Zero());
  w.partial.resize(static_cast<std::size_t>(chunk_count(op.row_count())));
  const bool unchanged = w.valid && w.beta == beta;  // the operator, fixed rows and beta
  if (!w.valid) {
    w.asymmetry = operator_asymmetry(op, particle_count);
    w.symmetric = w.asymmetry <= symmetry_tolerance;
    w.beta = -1;
    w.factor_current = false;
  }
  if (!w.valid || w.beta != beta) {
    w.preconditioner.resize(static_cast<std::size_t>(op.row_count()));
    const Index rows = op.row_count();
#pragma omp parallel for schedule(static) if (rows > parallel_threshold)
    for (Index r = 0; r < rows; ++r) {
      Mat3 diagonal = Mat3::Identity();
      if (!is_fixed(w, op.rows[r]))
        for (Index e = op.offsets[r]; e < op.offsets[r + 1]; ++e)
          if (op.columns[e] == op.rows[r]) diagonal -= beta * entry_block(op, r, e);
      // Symmetrised for CG, whose preconditioner must be symmetric (it is already, up to
      // round-off, when K is).
      if (w.symmetric) diagonal = 0.5 * (diagonal + diagonal.transpose()).eval();
      w.preconditioner[static_cast<std::size_t>(r)] = diagonal.inverse();
    }
    w.beta = beta;
  }
  // Multigrid: rebuilt for every operator, fixed rows and beta (deterministic, so a resumed
  // run builds the same hierarchy); none on a non-symmetric operator (block Jacobi).
  if (preconditioner == PreconditionerKind::Multigrid && w.symmetric) {
    if (!unchanged || !w.multigrid) {
      w.multigrid = build_multigrid(op, particle_count, beta, w.fixed, lattice);
      if (w.multigrid) {
        const std::size_t unknowns = w.multigrid->particle.size();
        w.multigrid_in.assign(unknowns, Vec3::Zero());
        w.multigrid_out.assign(unknowns, Vec3::Zero());
        w.multigrid_built = true;
      }
    }
  } else {
    w.multigrid.reset();
  }
  const bool factorised = preconditioner != PreconditionerKind::BlockJacobi &&
                          preconditioner != PreconditionerKind::Multigrid && w.symmetric;
  // factor_iterations == failed: the factorisation of this operator and beta failed (not
  // positive definite in round-off); block Jacobi until either changes.
  constexpr int failed = -2;
  const bool gave_up = !w.factor && w.factor_iterations == failed && unchanged;
  if (!factorised) {
    w.factor.reset();
  } else if (!gave_up && (!w.factor || w.refactor || w.factor->kind != preconditioner ||
                          w.factor->beta != beta)) {
    w.factor = factorise(op, particle_count, beta, w, preconditioner);
    w.factor_current = true;
    w.factor_iterations = w.factor ? -1 : failed;  // -1: set by the next solve
  }
  w.refactor = false;
  w.valid = true;
}

void restart_preconditioner(KrylovWorkspace& work) {
  work.factor.reset();
  work.factor_current = false;
}

SolveReport solve_implicit_system(const CompiledOperator& op, const SolverSettings& settings,
                                  KrylovWorkspace& work) {
  KrylovMethod method = settings.method;
  if (method == KrylovMethod::Automatic)
    method = work.symmetric ? KrylovMethod::ConjugateGradient : KrylovMethod::BiCgStab;
  if (!work.fixed.empty())
    for_rows(op, [&](Index i) {
      if (is_fixed(work, i)) {
        work.b[i].setZero();
        work.x[i].setZero();
      }
    });
  SolveReport report = method == KrylovMethod::ConjugateGradient
                           ? conjugate_gradient(op, settings, work)
                           : bicgstab(op, settings, work);
  report.preconditioner = work.factor      ? work.factor->kind
                          : work.multigrid ? PreconditionerKind::Multigrid
                                           : PreconditionerKind::BlockJacobi;
  report.refactored = work.multigrid && work.multigrid_built;
  work.multigrid_built = false;
  if (work.factor) {
    report.refactored = work.factor_iterations < 0;
    if (report.refactored) {
      work.factor_iterations = report.iterations;
      work.factor_excess = 0;
    } else if (!work.factor_current) {
      work.factor_excess += std::max(0, report.iterations - work.factor_iterations);
      if (work.factor_excess >= work.factor->worth_iterations) work.refactor = true;
    }
  }
  return report;
}

}  // namespace sphcut
