// The float copy of the compiled operator's non-shared rows (FloatRows, apply_float)
// against the double operator on the same scenes, including after cuts. The bound is
// derived per row: each block entry is rounded to float once (relative error at most
// u_f = 2^-24, round to nearest), products and sums stay double, so
//   |out_float - out_double| <= u_f sum_e |K_e| |w_e| + 2 (m + 1) u_d sum_e |K_e| |w_e|
// component by component, m the row's length, u_d = 2^-53: the second term covers the two
// paths' own double round-off (each at most m + 1 roundings of terms bounded by the sum).
#include "sphcut/core/compiled_operator.hpp"

#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include "core/operator_test_support.hpp"
#include "sphcut/core/compile.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/core/model_edit.hpp"
#include "sphcut/cutting/split.hpp"

namespace sphcut {
namespace {

ModelSpec cube(int n, OperatorKind op) { return test_support::cuttable_cube(n, op); }

std::vector<Vec3> test_field(const Model& m) {
  std::vector<Vec3> w(m.particle_count());
  for (Index p = 0; p < m.particle_count(); ++p) {
    const Vec3& x = m.reference_position[p];
    w[p] = Vec3(std::sin(0.7 * x.x() + 0.3 * x.y()), std::cos(0.5 * x.z() - 0.2 * x.x()),
                0.01 * x.squaredNorm());
  }
  return w;
}

bool bitwise_equal(const Vec3& a, const Vec3& b) { return std::memcmp(&a, &b, sizeof(Vec3)) == 0; }

// apply_float against apply_reference, row by row, within the bound above; shared rows
// (the double stencil) bit for bit apply's. Returns how many rows differ at all.
Index expect_within_bound(const Model& m) {
  const CompiledOperator& op = m.op;
  const FloatRows f = make_float_rows(op);
  EXPECT_TRUE(f.describes(op));
  const std::vector<Vec3> w = test_field(m);
  std::vector<Vec3> fast(m.particle_count(), Vec3::Zero()), ref = fast, double_path = fast;
  apply_float(op, f, w, fast);
  apply_reference(op, w, ref);
  apply(op, w, double_path);
  const bool stencil = op.stencil.describes(op.row_count());
  Index differing = 0;
  for (Index r = 0; r < op.row_count(); ++r) {
    const Index p = op.rows[r];
    if (stencil && op.stencil.shared[r]) {
      EXPECT_TRUE(bitwise_equal(fast[p], double_path[p])) << "shared row " << r;
      continue;
    }
    Vec3 magnitude = op.constant[r].cwiseAbs();
    for (Index e = op.offsets[r]; e < op.offsets[r + 1]; ++e)
      magnitude += entry_block(op, r, e).cwiseAbs() * w[op.columns[e]].cwiseAbs();
    const double m_len = op.offsets[r + 1] - op.offsets[r];
    const Vec3 bound = (std::ldexp(1.0, -24) + 2 * (m_len + 1) * std::ldexp(1.0, -53)) * magnitude;
    for (int i = 0; i < 3; ++i)
      EXPECT_LE(std::abs(fast[p][i] - ref[p][i]), bound[i]) << "row " << r << " component " << i;
    differing += bitwise_equal(fast[p], ref[p]) ? 0 : 1;
  }
  return differing;
}

CutSurface mid_plane() {
  CutSurface s;
  s.origin = Vec3(6.3, -5, -5);
  s.edge = Vec3::UnitZ();
  s.sweep = Vec3::UnitY();
  s.edge_length = 30;
  s.sweep_length = 30;
  return s;
}

TEST(CompiledOperator, FloatRowsCopyExactlyTheOwnRowsBlocks) {
  const Model m = build_model(cube(12, OperatorKind::Corrected));
  const CompiledOperator& op = m.op;
  ASSERT_GT(op.stencil.shared_rows, 0);
  ASSERT_GT(op.stencil.classed_rows, 0);
  const FloatRows f = make_float_rows(op);
  ASSERT_TRUE(f.describes(op));
  for (Index r = 0; r < op.row_count(); ++r) {
    const Index length = f.begin[r + 1] - f.begin[r];
    const bool own = !op.stencil.shared[r] && op.stencil.class_of[r] == 0;
    ASSERT_EQ(length, own ? op.offsets[r + 1] - op.offsets[r] : 0) << r;
    for (Index k = 0; k < length; ++k)
      ASSERT_EQ(f.block[f.begin[r] + k], row_blocks(op, r)[k].cast<float>());
  }
  // Without a stencil every row is copied.
  CompiledOperator plain = op;
  drop_stencil(plain);
  const FloatRows all = make_float_rows(plain);
  EXPECT_TRUE(all.describes(plain));
  EXPECT_EQ(all.block.size(), plain.columns.size());
  EXPECT_FALSE(all.describes(op));
}

TEST(CompiledOperator, FloatRowsAreWithinTheRoundOffBoundOfDoubleThroughCuts) {
  for (OperatorKind kind : {OperatorKind::Corrected, OperatorKind::Variational}) {
    Model m = build_model(cube(13, kind));
    // The float path is exercised: rounding the blocks changes some rows' results.
    EXPECT_GT(expect_within_bound(m), 0) << int(kind);
    split_along(m, mid_plane(), m.reference_position);
    EXPECT_GT(expect_within_bound(m), 0) << int(kind);
    const std::vector<Index> doomed = test_support::slot_rows(m);
    ASSERT_GT(convert_to_ghosts(m, doomed).particles_converted, 0);
    EXPECT_GT(expect_within_bound(m), 0) << int(kind);
    // And without the stencil (every row from the float copy).
    drop_stencil(m.op);
    EXPECT_GT(expect_within_bound(m), 0) << int(kind);
  }
}

TEST(CompiledOperator, FloatRowsGiveIdenticalBitsOnOneAndTwoThreads) {
  // 17^3 = 4913 rows: above parallel_threshold, so two threads really split the rows.
  const Model m = build_model(cube(17, OperatorKind::Corrected));
  const FloatRows f = make_float_rows(m.op);
  const std::vector<Vec3> w = test_field(m);
  std::vector<Vec3> out[2];
  for (int threads : {1, 2}) {
    omp_set_num_threads(threads);
    out[threads - 1].assign(m.particle_count(), Vec3::Zero());
    apply_float(m.op, f, w, out[threads - 1]);
  }
  omp_set_num_threads(2);
  EXPECT_EQ(std::memcmp(out[0].data(), out[1].data(), out[0].size() * sizeof(Vec3)), 0);
}

}  // namespace
}  // namespace sphcut

namespace sphcut {
namespace {

// Which rows store their blocks (compiled_operator.hpp, block_start): a row the stencil or a
// class carries with exactly its columns stores none; every other row's blocks lie in a
// range of `blocks` of its length, the ranges disjoint; the holes cuts leave stay below the
// packing threshold of splice_rows (twice the stored blocks plus 4096). Returns the rows
// that store blocks.
Index expect_storage_consistent(const CompiledOperator& op) {
  const SharedStencil& st = op.stencil;
  EXPECT_TRUE(st.classes_describe(op.row_count()));
  EXPECT_EQ(op.block_start.size(), op.rows.size());
  std::vector<std::pair<Index, Index>> ranges;
  std::size_t stored = 0;
  for (Index r = 0; r < op.row_count(); ++r) {
    const Index length = op.offsets[r + 1] - op.offsets[r];
    const Index c = st.class_of[r];
    const bool carried = (st.shared[r] && length == static_cast<Index>(st.offset.size())) ||
                         (c > 0 && length == st.class_begin[c] - st.class_begin[c - 1]);
    EXPECT_EQ(op.block_start[r] < 0, carried) << "row " << r;
    if (op.block_start[r] < 0) continue;
    ranges.emplace_back(op.block_start[r], length);
    stored += static_cast<std::size_t>(length);
  }
  std::sort(ranges.begin(), ranges.end());
  for (std::size_t i = 0; i < ranges.size(); ++i) {
    const Index end = ranges[i].first + ranges[i].second;
    EXPECT_LE(static_cast<std::size_t>(end), op.blocks.size());
    if (i + 1 < ranges.size()) {
      EXPECT_LE(end, ranges[i + 1].first) << "overlapping rows";
    }
  }
  EXPECT_LE(op.blocks.size(), 2 * stored + 4096);
  return static_cast<Index>(ranges.size());
}

// The operator holds, row by row, the bits of every row compiled on its own (no stencil, each
// row's blocks stored), explicit zeros left out.
void expect_rows_are_their_own_compile(const Model& m) {
  test_support::expect_equal_without_explicit_zeros(m.op, compile_operator_rows(m, m.op.rows));
}

// The interior rows share the stencil and the faces' and edges' rows classes, so that only
// the corners' rows store blocks: at most 8 (2 reach)^3 = 64 of them, reach 1 for the default
// kernel (measured 56 and 64). Through cuts and a conversion, the rows the cuts change
// store theirs, and every row still reads its own compile's bits.
TEST(CompiledOperator, StoresBlocksOnlyForTheRowsThatDiffer) {
  for (OperatorKind kind : {OperatorKind::Corrected, OperatorKind::Variational}) {
    Model m = build_model(cube(13, kind));
    const Index uncut = expect_storage_consistent(m.op);
    EXPECT_GT(uncut, 0) << int(kind);
    EXPECT_LE(uncut, 64) << int(kind);
    EXPECT_LT(m.op.blocks.size(), m.op.columns.size() / 20) << "a few per cent of the entries";
    expect_rows_are_their_own_compile(m);
    // The room for cuts (reserve_cut_room): the stored blocks stay, and a cut's rows go to
    // the room without moving them.
    const BlockArray before = m.op.blocks;
    reserve_cut_room(m.op);
    EXPECT_TRUE(m.op.blocks == before);
    EXPECT_GE(m.op.blocks.capacity(), before.size() + m.op.columns.size() / kCutRoomFraction);
    const Mat3* storage = m.op.blocks.data();
    // Partial cuts (the in-place splice), one across the first's end, then a conversion
    // (rows lose their state: the compacting splice).
    split_along(m, test_support::plane_x_at(6.3, 9), m.reference_position);
    EXPECT_EQ(m.op.blocks.data(), storage) << "the stored blocks were not moved";
    const Index once = expect_storage_consistent(m.op);
    EXPECT_GT(once, uncut) << int(kind);
    expect_rows_are_their_own_compile(m);
    CutSurface across = test_support::plane_x_at(3.3, 9);
    across.origin = Vec3(-5, 8.7, -5);
    across.sweep = Vec3::UnitX();
    across.sweep_length = 20;
    split_along(m, across, m.reference_position);
    expect_storage_consistent(m.op);
    expect_rows_are_their_own_compile(m);
    const std::vector<Index> doomed = test_support::slot_rows(m);
    ASSERT_GT(convert_to_ghosts(m, doomed).particles_converted, 0);
    expect_storage_consistent(m.op);
    expect_rows_are_their_own_compile(m);
    // Without the stencil every row stores its blocks again, in entry order.
    drop_stencil(m.op);
    EXPECT_TRUE(m.op.block_start.empty());
    EXPECT_EQ(m.op.blocks.size(), m.op.columns.size());
    expect_rows_are_their_own_compile(m);
  }
}

}  // namespace
}  // namespace sphcut
