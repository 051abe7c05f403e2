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
// stays in registers and the rows' sums are independent chains instead of one long
// dependency chain per row. Every row still adds the same products in the same order.
constexpr Index kRun = 32;

void apply_rows(const CompiledOperator& op, const std::vector<Vec3>& w, std::vector<Vec3>& out,
                bool with_constant, Index begin, Index end) {
  const SharedStencil& stencil = op.stencil;
  const Index length = static_cast<Index>(stencil.offset.size());
  const std::uint8_t* shared = stencil.shared.data();
  Vec3 sum[kRun];
  Index r = begin;
  while (r < end) {
    const Index p = op.rows[r];
    if (!shared[r]) {
      Vec3 row = with_constant ? op.constant[r] : Vec3::Zero();
      for (Index e = op.offsets[r]; e < op.offsets[r + 1]; ++e)
        row += op.blocks[e] * w[op.columns[e]];
      out[p] = row;
      ++r;
      continue;
    }
    Index n = 1;
    while (n < kRun && r + n < end && shared[r + n] && op.rows[r + n] == p + n) ++n;
    for (Index j = 0; j < n; ++j) sum[j] = with_constant ? op.constant[r + j] : Vec3::Zero();
    const Vec3* wp = w.data() + p;
    for (Index s = 0; s < length; ++s) {
      const Mat3 b = stencil.block[s];
      const Vec3* ws = wp + stencil.offset[s];
      for (Index j = 0; j < n; ++j) sum[j] += b * ws[j];
    }
    for (Index j = 0; j < n; ++j) out[p + j] = sum[j];
    r += n;
  }
}

}  // namespace

void apply(const CompiledOperator& op, const std::vector<Vec3>& w, std::vector<Vec3>& out,
           bool with_constant) {
  const Index rows = op.row_count();
  const SharedStencil& stencil = op.stencil;
  if (!stencil.describes(rows) || stencil.shared_rows == 0) {
    apply_reference(op, w, out, with_constant);
    return;
  }
  // Each thread takes one contiguous range of rows (rows are independent: no reduction).
#pragma omp parallel if (rows > parallel_threshold)
  {
    const Index threads = omp_get_num_threads(), t = omp_get_thread_num();
    const Index begin = static_cast<Index>(static_cast<std::int64_t>(rows) * t / threads);
    const Index end = static_cast<Index>(static_cast<std::int64_t>(rows) * (t + 1) / threads);
    apply_rows(op, w, out, with_constant, begin, end);
  }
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
