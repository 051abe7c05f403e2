#include "sphcut/core/compiled_operator.hpp"

#include "sphcut/core/parallel.hpp"

namespace sphcut {

void apply(const CompiledOperator& op, const std::vector<Vec3>& w, std::vector<Vec3>& out,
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
         constant.capacity() * sizeof(Vec3);
}

}  // namespace sphcut
