#include "sphcut/core/compiled_operator.hpp"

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

void apply(const CompiledOperator& op, const std::vector<Vec3>& w, std::vector<Vec3>& out,
           bool with_constant) {
  const Index rows = op.row_count();
  const SharedStencil& stencil = op.stencil;
  if (!stencil.describes(rows) || stencil.shared_rows == 0) {
    apply_reference(op, w, out, with_constant);
    return;
  }
  const Index length = static_cast<Index>(stencil.offset.size());
  const Index* offset = stencil.offset.data();
  const Mat3* block = stencil.block.data();
  const std::uint8_t* shared = stencil.shared.data();
#pragma omp parallel for schedule(static) if (rows > parallel_threshold)
  for (Index r = 0; r < rows; ++r) {
    const Index p = op.rows[r];
    Vec3 sum = with_constant ? op.constant[r] : Vec3::Zero();
    if (shared[r]) {
      const Vec3* wp = w.data() + p;
      for (Index s = 0; s < length; ++s) sum += block[s] * wp[offset[s]];
    } else {
      for (Index e = op.offsets[r]; e < op.offsets[r + 1]; ++e)
        sum += op.blocks[e] * w[op.columns[e]];
    }
    out[p] = sum;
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
