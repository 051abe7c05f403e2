#include "sphcut/core/compiled_operator.hpp"

#include <omp.h>

#include <cstdint>

#include "sphcut/core/parallel.hpp"

namespace sphcut {

void apply_reference(const CompiledOperator& op, const std::vector<Vec3>& w, std::vector<Vec3>& out,
                     bool with_constant) {
  const Index rows = op.row_count();
#pragma omp parallel for schedule(static) if (rows > parallel_threshold)
  for (Index r = 0; r < rows; ++r) {
    Vec3 sum = with_constant ? op.constant[r] : Vec3::Zero();
    for (Index e = op.offsets[r]; e < op.offsets[r + 1]; ++e)
      sum += op.blocks[e] * w[op.columns[e]];
    out[op.rows[r]] = sum;
  }
}

namespace {

// Shared rows come in runs of consecutive particles (lattice lines along x). A run is
// applied stencil entry by stencil entry: one block times the run's values, so the block
// stays in registers and the rows' sums are independent dependency chains instead of one long
// dependency chain per row. A point-symmetric stencil is applied pair by pair (half the
// products; the sum's order differs from the row's own, docs/performance.md gives the
// bound); otherwise every row adds the same products in the same order as its own blocks.
// `finish(p, sum)` stores row p's result (and, fused, what the integrator does with it).
// Without a stencil (`shared` null) every row is its own.
constexpr Index kRun = 32;

template <class Finish>
void apply_rows(const CompiledOperator& op, const std::uint8_t* shared, const FloatRows* rows_f,
                const std::vector<Vec3>& w, bool with_constant, Index begin, Index end,
                const Finish& finish) {
  const SharedStencil& stencil = op.stencil;
  const Index length = static_cast<Index>(stencil.offset.size());
  Vec3 sum[kRun];
  Index r = begin;
  while (r < end) {
    const Index p = op.rows[r];
    if (!shared || !shared[r]) {
      Vec3 row = with_constant ? op.constant[r] : Vec3::Zero();
      if (rows_f) {
        const Index* column = op.columns.data() + op.offsets[r];
        const Eigen::Matrix3f* block = rows_f->block.data() + rows_f->begin[r];
        const Index entries = rows_f->begin[r + 1] - rows_f->begin[r];
        for (Index k = 0; k < entries; ++k) row += block[k].cast<Real>() * w[column[k]];
      } else {
        for (Index e = op.offsets[r]; e < op.offsets[r + 1]; ++e)
          row += op.blocks[e] * w[op.columns[e]];
      }
      finish(p, row);
      ++r;
      continue;
    }
    Index n = 1;
    while (n < kRun && r + n < end && shared[r + n] && op.rows[r + n] == p + n) ++n;
    for (Index j = 0; j < n; ++j) sum[j] = with_constant ? op.constant[r + j] : Vec3::Zero();
    const Vec3* wp = w.data() + p;
    if (stencil.paired()) {
      // P (w[p + o] + w[p - o]): one product per pair (shared_stencil.hpp).
      const Index pairs = static_cast<Index>(stencil.pair_offset.size());
      for (Index k = 0; k < pairs; ++k) {
        const Mat3 b = stencil.pair_block[k];
        const Vec3* wa = wp + stencil.pair_offset[k];
        const Vec3* wb = wp - stencil.pair_offset[k];
        for (Index j = 0; j < n; ++j) sum[j] += b * (wa[j] + wb[j]);
      }
      if (stencil.centre >= 0) {
        const Mat3 b = stencil.block[stencil.centre];
        for (Index j = 0; j < n; ++j) sum[j] += b * wp[j];
      }
    } else {
      for (Index s = 0; s < length; ++s) {
        const Mat3 b = stencil.block[s];
        const Vec3* ws = wp + stencil.offset[s];
        for (Index j = 0; j < n; ++j) sum[j] += b * ws[j];
      }
    }
    for (Index j = 0; j < n; ++j) finish(p + j, sum[j]);
    r += n;
  }
}

// Each thread takes one contiguous range of rows (rows are independent: no reduction), so
// the result does not depend on the number of threads.
template <class Finish>
void apply_parallel(const CompiledOperator& op, const FloatRows* rows_f, const std::vector<Vec3>& w,
                    bool with_constant, const Finish& finish) {
  const Index rows = op.row_count();
  const SharedStencil& stencil = op.stencil;
  const std::uint8_t* shared =
      stencil.describes(rows) && stencil.shared_rows > 0 ? stencil.shared.data() : nullptr;
#pragma omp parallel if (rows > parallel_threshold)
  {
    const Index threads = omp_get_num_threads(), t = omp_get_thread_num();
    const Index begin = static_cast<Index>(static_cast<std::int64_t>(rows) * t / threads);
    const Index end = static_cast<Index>(static_cast<std::int64_t>(rows) * (t + 1) / threads);
    apply_rows(op, shared, rows_f, w, with_constant, begin, end, finish);
  }
}

}  // namespace

void apply(const CompiledOperator& op, const std::vector<Vec3>& w, std::vector<Vec3>& out,
           bool with_constant) {
  const SharedStencil& stencil = op.stencil;
  if (!stencil.describes(op.row_count()) || stencil.shared_rows == 0) {
    apply_reference(op, w, out, with_constant);
    return;
  }
  Vec3* o = out.data();
  apply_parallel(op, nullptr, w, with_constant, [o](Index p, const Vec3& sum) { o[p] = sum; });
}

bool FloatRows::describes(const CompiledOperator& op) const {
  const Index rows = op.row_count();
  if (begin.size() != static_cast<std::size_t>(rows) + 1) return false;
  const bool stencil = op.stencil.describes(rows) && op.stencil.shared_rows > 0;
  const Index copied =
      static_cast<Index>(op.columns.size()) -
      (stencil ? op.stencil.shared_rows * static_cast<Index>(op.stencil.offset.size()) : 0);
  return begin.back() == copied && block.size() == static_cast<std::size_t>(copied);
}

std::size_t FloatRows::memory_bytes() const {
  return block.capacity() * sizeof(Eigen::Matrix3f) + begin.capacity() * sizeof(Index);
}

FloatRows make_float_rows(const CompiledOperator& op) {
  const Index rows = op.row_count();
  const bool stencil = op.stencil.describes(rows) && op.stencil.shared_rows > 0;
  FloatRows f;
  f.begin.resize(static_cast<std::size_t>(rows) + 1);
  f.begin[0] = 0;
  for (Index r = 0; r < rows; ++r)
    f.begin[r + 1] =
        f.begin[r] + (stencil && op.stencil.shared[r] ? 0 : op.offsets[r + 1] - op.offsets[r]);
  f.block.resize(static_cast<std::size_t>(f.begin[rows]));
#pragma omp parallel for schedule(static) if (rows > parallel_threshold)
  for (Index r = 0; r < rows; ++r)
    for (Index k = 0; k < f.begin[r + 1] - f.begin[r]; ++k)
      f.block[f.begin[r] + k] = op.blocks[op.offsets[r] + k].cast<float>();
  return f;
}

void apply_float(const CompiledOperator& op, const FloatRows& rows_f, const std::vector<Vec3>& w,
                 std::vector<Vec3>& out, bool with_constant) {
  Vec3* o = out.data();
  apply_parallel(op, &rows_f, w, with_constant, [o](Index p, const Vec3& sum) { o[p] = sum; });
}

void apply_beeman(const CompiledOperator& op, const std::vector<Vec3>& w, std::vector<Vec3>& out,
                  const BeemanCorrector& c, const FloatRows* rows_f) {
  Vec3* o = out.data();
  const Vec3* a = c.acceleration;
  const Vec3* ap = c.previous_acceleration;
  Vec3* u = c.velocity;
  const Real dt12 = c.dt / 12.0;
  apply_parallel(op, rows_f, w, true, [=](Index p, const Vec3& sum) {
    o[p] = sum;
    // The expression of the unfused corrector, term for term (integrator.cpp).
    u[p] += dt12 * (5.0 * sum + 8.0 * a[p] - ap[p]);
  });
}

Eigen::MatrixXd dense_matrix(const CompiledOperator& op, Index particle_count) {
  const Index n = op.row_count();
  std::vector<Index> column_of(particle_count, -1);
  for (Index r = 0; r < n; ++r) column_of[op.rows[r]] = r;
  Eigen::MatrixXd k = Eigen::MatrixXd::Zero(3 * n, 3 * n);
  for (Index r = 0; r < n; ++r)
    for (Index e = op.offsets[r]; e < op.offsets[r + 1]; ++e)
      k.block(3 * r, 3 * column_of[op.columns[e]], 3, 3) = op.blocks[e];
  return k;
}

std::size_t CompiledOperator::memory_bytes() const {
  return rows.capacity() * sizeof(Index) + offsets.capacity() * sizeof(Index) +
         columns.capacity() * sizeof(Index) + blocks.capacity() * sizeof(Mat3) +
         constant.capacity() * sizeof(Vec3) + stencil.memory_bytes();
}

}  // namespace sphcut
