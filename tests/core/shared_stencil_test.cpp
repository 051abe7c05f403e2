// The shared lattice stencil (shared_stencil.hpp): derived bitwise from the compiled
// operator with its classes (face, edge and corner rows), maintained through cuts and
// conversions, optionally paired by point symmetry,
// and the optimised apply/step agree with the plain per-row reference: bit for bit
// without pairs (the same products in the same order), shared rows within the paired
// kernel's round-off bound with them (paired_bound below), 1 and 2 threads bit for bit.
#include "sphcut/core/shared_stencil.hpp"

#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <vector>

#include "core/operator_test_support.hpp"
#include "sphcut/core/compile.hpp"
#include "sphcut/core/integrator.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/core/model_edit.hpp"
#include "sphcut/core/state.hpp"
#include "sphcut/cutting/split.hpp"

namespace sphcut {
namespace {

ModelSpec cube(int n, OperatorKind op) { return test_support::cuttable_cube(n, op); }

// A deterministic, non-affine field over every particle (ghost entries too: the operator
// must not read them, and a non-zero value shows when it does).
std::vector<Vec3> test_field(const Model& m) {
  std::vector<Vec3> w(m.particle_count());
  for (Index p = 0; p < m.particle_count(); ++p) {
    const Vec3& x = m.reference_position[p];
    w[p] = Vec3(std::sin(0.7 * x.x() + 0.3 * x.y()), std::cos(0.5 * x.z() - 0.2 * x.x()),
                0.01 * x.squaredNorm());
  }
  return w;
}

bool bitwise_equal(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(Vec3)) == 0;
}

// The stencil class is exactly the rows that match the stencil, and it has not gone stale.
void expect_consistent(const CompiledOperator& op) {
  ASSERT_TRUE(op.stencil.describes(op.row_count()));
  Index shared = 0;
  for (Index r = 0; r < op.row_count(); ++r) {
    ASSERT_EQ(op.stencil.shared[r] != 0, row_matches(op.stencil, op, r)) << "row " << r;
    shared += op.stencil.shared[r];
  }
  EXPECT_EQ(shared, op.stencil.shared_rows);
}

// Whether the kernel applies row r by pairs: the stencil's (paired) or a paired class's.
bool applied_paired(const CompiledOperator& op, Index r) {
  const SharedStencil& st = op.stencil;
  if (!st.describes(op.row_count())) return false;
  if (st.shared[r]) return st.paired();
  return st.classes_describe(op.row_count()) && st.class_of[r] > 0 &&
         st.class_paired(st.class_of[r] - 1);
}

// The pair block the kernel uses for row r's entry e: the mean of B_o and B_-o (the
// centre: its own block), from the row's own blocks, which the stencil or class holds
// bitwise.
Mat3 pair_block_of(const CompiledOperator& op, Index r, Index e) {
  const Index o = op.columns[e] - op.rows[r];
  if (o == 0) return entry_block(op, r, e);
  for (Index f = op.offsets[r]; f < op.offsets[r + 1]; ++f)
    if (op.columns[f] - op.rows[r] == -o)
      return 0.5 * (entry_block(op, r, e) + entry_block(op, r, f));
  ADD_FAILURE() << "offset " << o << " has no pair";
  return entry_block(op, r, e);
}

// What a paired row r may differ from its own blocks' sum by, per component: both sums'
// round-off, gamma(m + 2) sum_e |B_e| |w_e| each (m products and sums, plus the pair's
// w[p + o] + w[p - o]; gamma(n) = n u / (1 - n u), u = 2^-53), plus the pair blocks'
// departure from the row's own, sum_e |P_e - B_e| |w_e| (B_o and B_-o differ by their
// assembly's round-off, below 1e-13 relative: shared_stencil.hpp). 0 for a row applied by
// its own entries: then the same products in the same order.
Vec3 paired_bound(const CompiledOperator& op, const std::vector<Vec3>& w, Index r) {
  if (!applied_paired(op, r)) return Vec3::Zero();
  const double m = static_cast<double>(op.offsets[r + 1] - op.offsets[r]) + 2;
  const double u = std::ldexp(1.0, -53);
  const double gamma = m * u / (1 - m * u);
  Vec3 magnitude = op.constant[r].cwiseAbs(), departure = Vec3::Zero();
  for (Index e = op.offsets[r]; e < op.offsets[r + 1]; ++e) {
    const Vec3 wa = w[op.columns[e]].cwiseAbs();
    magnitude += entry_block(op, r, e).cwiseAbs() * wa;
    departure += (pair_block_of(op, r, e) - entry_block(op, r, e)).cwiseAbs() * wa;
  }
  return 2 * gamma * magnitude + departure;
}

// apply against apply_reference: rows that are not shared bit for bit, shared rows within
// paired_bound.
void expect_apply_matches_reference(const Model& m) {
  const std::vector<Vec3> w = test_field(m);
  for (bool with_constant : {true, false}) {
    std::vector<Vec3> fast(m.particle_count(), Vec3::Zero()), ref = fast;
    apply(m.op, w, fast, with_constant);
    apply_reference(m.op, w, ref, with_constant);
    for (Index r = 0; r < m.op.row_count(); ++r) {
      const Index p = m.op.rows[r];
      const Vec3 bound = paired_bound(m.op, w, r);
      for (int c = 0; c < 3; ++c)
        ASSERT_LE(std::abs(fast[p][c] - ref[p][c]), bound[c])
            << "row " << r << " component " << c << ", with_constant " << with_constant;
    }
  }
}

const OperatorKind kOperators[] = {OperatorKind::Variational, OperatorKind::Corrected,
                                   OperatorKind::Thesis};

TEST(SharedStencil, InteriorRowsShareOneStencilAndRowsNearFacesDoNot) {
  for (OperatorKind kind : kOperators) {
    const Model m = build_model(cube(12, kind));
    expect_consistent(m.op);
    const Index reach = kind == OperatorKind::Variational ? 4 : 2;  // two hops of the kernel
    ASSERT_GT(m.op.stencil.shared_rows, 0);
    for (Index r = 0; r < m.op.row_count(); ++r) {
      const Int3 c = m.lattice.coord_of(m.op.rows[r]);
      bool deep = true;
      for (int k = 0; k < 3; ++k) deep = deep && c[k] >= reach && c[k] < 12 - reach;
      if (deep) {
        EXPECT_TRUE(m.op.stencil.shared[r]) << "interior row " << r << ", kind " << int(kind);
      }
      // The clamped face's first layer sees ghosts: its rows keep their own blocks.
      if (c[0] == 0) {
        EXPECT_FALSE(m.op.stencil.shared[r]) << "face row " << r;
      }
    }
  }
}

TEST(SharedStencil, InteriorStencilsArePointSymmetricAndPaired) {
  // Every operator's interior stencil pairs o with -o: (length - 1) / 2 pairs and the
  // centre, each pair block within the assembly's round-off of both of its blocks.
  for (OperatorKind kind : kOperators) {
    Model m = build_model(cube(12, kind));
    const SharedStencil& st = m.op.stencil;
    EXPECT_TRUE(st.pairing) << "pairs are the default";
    ASSERT_TRUE(st.paired()) << int(kind);
    EXPECT_EQ(2 * st.pair_offset.size() + 1, st.offset.size()) << int(kind);
    ASSERT_GE(st.centre, 0);
    EXPECT_EQ(st.offset[st.centre], 0);
    const Index r = static_cast<Index>(
        std::find(st.shared.begin(), st.shared.end(), std::uint8_t{1}) - st.shared.begin());
    for (Index e = m.op.offsets[r]; e < m.op.offsets[r + 1]; ++e) {
      const Mat3 d = pair_block_of(m.op, r, e) - entry_block(m.op, r, e);
      EXPECT_LE(d.cwiseAbs().maxCoeff(), 1e-15 * entry_block(m.op, r, e).cwiseAbs().maxCoeff())
          << "kind " << int(kind) << ", offset " << m.op.columns[e] - m.op.rows[r];
    }
  }
}

TEST(SharedStencil, AnAsymmetricStencilIsNotPaired) {
  SharedStencil st;
  st.offset = {-1, 0, 1};
  st.block = {Mat3::Identity(), -2.0 * Mat3::Identity(), 1.5 * Mat3::Identity()};
  pair_stencil(st, kPairTolerance);
  EXPECT_FALSE(st.paired());
  st.block[2] = Mat3::Identity();
  pair_stencil(st, kPairTolerance);
  ASSERT_TRUE(st.paired());
  EXPECT_EQ(st.pair_offset, std::vector<Index>{1});
  EXPECT_EQ(st.centre, 1);
  st.offset = {-1, 0, 2};  // no partner for 2
  pair_stencil(st, kPairTolerance);
  EXPECT_FALSE(st.paired());
}

TEST(SharedStencil, NoStencilWhenNoTwoRowsAgree) {
  CompiledOperator op;
  op.rows = {0, 1};
  op.offsets = {0, 1, 2};
  op.columns = {0, 1};
  op.blocks = {Mat3::Identity(), 2.0 * Mat3::Identity()};
  op.constant = {Vec3::Zero(), Vec3::Zero()};
  const SharedStencil s = derive_shared_stencil(op);
  EXPECT_TRUE(s.offset.empty());
  EXPECT_EQ(s.shared_rows, 0);
  EXPECT_FALSE(row_matches(s, op, 0));
}

TEST(SharedStencil, ApplyIsTheReferenceWithinTheBoundAndBitIdenticalOnOneAndTwoThreads) {
  // 17^3 = 4913 rows: above parallel_threshold, so two threads really split the rows.
  // Without pairs (the default) the bound is 0: bit for bit.
  for (OperatorKind kind : kOperators)
    for (bool paired : {false, true}) {
      Model m = build_model(cube(17, kind));
      if (!paired) clear_pairs(m.op.stencil);
      ASSERT_EQ(m.op.stencil.paired(), paired);
      const std::vector<Vec3> w = test_field(m);
      std::vector<Vec3> out[2];
      for (int threads : {1, 2}) {
        omp_set_num_threads(threads);
        expect_apply_matches_reference(m);
        out[threads - 1].assign(m.particle_count(), Vec3::Zero());
        apply(m.op, w, out[threads - 1]);
      }
      EXPECT_TRUE(bitwise_equal(out[0], out[1])) << int(kind) << " paired " << paired;
    }
  omp_set_num_threads(2);
}

// A plane x = 6.3 through the whole lattice (edge along z, sweep along y).
CutSurface mid_plane() {
  CutSurface s;
  s.origin = Vec3(6.3, -5, -5);
  s.edge = Vec3::UnitZ();
  s.sweep = Vec3::UnitY();
  s.edge_length = 30;
  s.sweep_length = 30;
  return s;
}

TEST(SharedStencil, ACutsRecompiledRowsLeaveTheClassAndTheRestStays) {
  for (OperatorKind kind : kOperators)
    for (bool paired : {false, true}) {
      Model m = build_model(cube(13, kind));
      if (!paired) clear_pairs(m.op.stencil);
      const Index before = m.op.stencil.shared_rows;
      const SplitResult cut = split_along(m, mid_plane(), m.reference_position);
      ASSERT_GT(cut.edit.rows_recompiled, 0);
      expect_consistent(m.op);
      EXPECT_LT(m.op.stencil.shared_rows, before);
      EXPECT_GT(m.op.stencil.shared_rows, 0);
      // The maintained class is what a fresh derivation with the same stencil finds.
      const CompiledOperator fresh = compile_operator(m);
      ASSERT_EQ(fresh.stencil.offset, m.op.stencil.offset);
      EXPECT_EQ(fresh.stencil.shared, m.op.stencil.shared);
      expect_apply_matches_reference(m);

      // A conversion removes rows (the splice's other path): still consistent and exact.
      const std::vector<Index> doomed = test_support::slot_rows(m);
      const EditResult converted = convert_to_ghosts(m, doomed);
      ASSERT_GT(converted.particles_converted, 0);
      expect_consistent(m.op);
      EXPECT_EQ(m.op.stencil.paired(), paired) << "the pairs survive the splices";
      expect_apply_matches_reference(m);
    }
}

// Class c of the stencil as a one-row operator for row particle `row`.
CompiledOperator class_as_row(const SharedStencil& st, Index c, Index row) {
  CompiledOperator out;
  out.rows = {row};
  out.offsets = {0};
  for (Index e = st.class_begin[c]; e < st.class_begin[c + 1]; ++e) {
    out.columns.push_back(row + st.class_offset[e]);
    out.blocks.push_back(st.class_block[e]);
  }
  out.offsets.push_back(static_cast<Index>(out.columns.size()));
  out.constant = {Vec3::Zero()};
  return out;
}

// Every classed row is bitwise its class once the explicit zeros of both are left out (a
// cut's in-place splice keeps the slots of lost couplings as zeros, which add nothing), and
// the counts hold.
void expect_classes_consistent(const CompiledOperator& op) {
  const SharedStencil& st = op.stencil;
  ASSERT_TRUE(st.classes_describe(op.row_count()));
  const CompiledOperator bare = test_support::without_explicit_zeros(op);
  Index classed = 0, entries = 0;
  for (Index r = 0; r < op.row_count(); ++r) {
    if (st.class_of[r] == 0) continue;
    EXPECT_FALSE(st.shared[r]) << r;
    const CompiledOperator bare_class =
        test_support::without_explicit_zeros(class_as_row(st, st.class_of[r] - 1, op.rows[r]));
    const Index begin = bare.offsets[r], length = bare.offsets[r + 1] - begin;
    EXPECT_TRUE(length == bare_class.offsets[1] &&
                std::equal(bare.columns.begin() + begin, bare.columns.begin() + begin + length,
                           bare_class.columns.begin()) &&
                std::memcmp(bare.blocks.data() + begin, bare_class.blocks.data(),
                            static_cast<std::size_t>(length) * sizeof(Mat3)) == 0)
        << r;
    ++classed;
    entries += op.offsets[r + 1] - op.offsets[r];
  }
  EXPECT_EQ(classed, st.classed_rows);
  EXPECT_EQ(entries, st.class_entries);
  // With pairing, exactly the point-symmetric rows are applied paired, whatever their
  // history (shared_stencil.hpp).
  if (!st.pairing) return;
  for (Index r = 0; r < op.row_count(); ++r)
    EXPECT_EQ(applied_paired(op, r), row_is_point_symmetric(op, r)) << "row " << r;
}

// apply and apply_float give the same bits with the unpaired classes as without them, on
// every instruction set of the run kernel: so which rows such a class holds never shows in
// a result. apply from planes of w gives apply's bits, and so do the class runs along y. (A paired
// class's rows are applied paired wherever they are: the invariant of expect_classes_consistent.)
void expect_classes_never_show(const Model& m) {
  CompiledOperator unclassed = m.op;
  expand_blocks(unclassed);  // the rows leaving their classes store their own blocks again
  SharedStencil& us = unclassed.stencil;
  for (std::uint16_t& c : us.class_of)
    if (c > 0 && !us.class_paired(c - 1)) c = 0;
  count_classes(us, unclassed);
  const std::vector<Vec3> w = test_field(m);
  std::vector<Real> x, y, z;
  for (const Vec3& v : w) {
    x.push_back(v.x());
    y.push_back(v.y());
    z.push_back(v.z());
  }
  const FloatRows fc = make_float_rows(m.op), fu = make_float_rows(unclassed);
  ASSERT_LT(fc.block.size(), fu.block.size()) << "classed rows stream no blocks";
  ASSERT_EQ(m.op.stencil.run_stride, m.lattice.dims()[0]);
  CompiledOperator along_x = m.op;
  along_x.stencil.run_stride = 0;
  const KernelIsa native = kernel_isa();
  std::vector<Vec3> first;
  for (const KernelIsa isa : {KernelIsa::Baseline, KernelIsa::Avx2, KernelIsa::Avx512}) {
    if (!set_kernel_isa(isa)) continue;
    for (const bool with_float : {false, true}) {
      std::vector<Vec3> a(m.particle_count(), Vec3::Zero()), b = a;
      if (with_float) {
        apply_float(m.op, fc, w, a);
        apply_float(unclassed, fu, w, b);
      } else {
        apply(m.op, w, a);
        apply(unclassed, w, b);
      }
      EXPECT_TRUE(bitwise_equal(a, b)) << "float " << with_float << " isa " << int(isa);
      if (!with_float && first.empty()) first = a;
      if (!with_float) {
        EXPECT_TRUE(bitwise_equal(a, first)) << "isa " << int(isa);
        // w as planes (the fused step's layout) loads differently, sums the same.
        std::vector<Vec3> c(m.particle_count(), Vec3::Zero()), d = c;
        apply(m.op, Vec3Planes{x.data(), y.data(), z.data()}, c);
        EXPECT_TRUE(bitwise_equal(a, c)) << "planes, isa " << int(isa);
        // So do the class runs along y (run_stride), against runs along x alone.
        apply(along_x, w, d);
        EXPECT_TRUE(bitwise_equal(a, d)) << "runs along y, isa " << int(isa);
      }
    }
  }
  set_kernel_isa(native);
}

TEST(SharedStencil, FacesAndEdgesFormClassesThatNeverShowInAResult) {
  for (OperatorKind kind : kOperators)
    for (bool paired : {false, true}) {
      Model m = build_model(cube(13, kind));
      if (!paired) clear_pairs(m.op.stencil);
      const SharedStencil& st = m.op.stencil;
      EXPECT_GT(st.class_count(), 0) << int(kind);
      expect_classes_consistent(m.op);
      // A row in the middle of the +y face and one in the middle of the (+y, +z) edge are
      // classed: the rows whose other coordinates are as deep share their pattern (a reach
      // of 2 leaves 9 x 9 and 9 of them, the variational reach of 4 leaves 5 x 5 and 5).
      const auto row_of = [&](const Int3& coord) {
        Index r = 0;
        while (r < m.op.row_count() && m.lattice.coord_of(m.op.rows[r]) != coord) ++r;
        return static_cast<std::size_t>(r);
      };
      EXPECT_GT(st.class_of[row_of({6, 12, 6})], 0) << int(kind);
      if (kind != OperatorKind::Variational) {
        EXPECT_GT(st.class_of[row_of({6, 12, 12})], 0);
      }
      expect_classes_never_show(m);

      // Through a cut (patch rows lose their class) and a conversion (rows removed).
      split_along(m, mid_plane(), m.reference_position);
      expect_classes_consistent(m.op);
      expect_classes_never_show(m);
      const std::vector<Index> doomed = test_support::slot_rows(m);
      ASSERT_GT(convert_to_ghosts(m, doomed).particles_converted, 0);
      expect_classes_consistent(m.op);
      expect_classes_never_show(m);
      // A fresh derivation on the cut model classes other rows, with the same bits.
      Model fresh = m;
      fresh.op = compile_operator(m);
      if (!paired) clear_pairs(fresh.op.stencil);
      expect_classes_consistent(fresh.op);
      std::vector<Vec3> a(m.particle_count(), Vec3::Zero()), b = a;
      apply(m.op, test_field(m), a);
      apply(fresh.op, test_field(m), b);
      EXPECT_TRUE(bitwise_equal(a, b)) << int(kind) << " paired " << paired;
    }
}

// A row's result depends on its own blocks alone. On a model this small a cut changes
// which pattern is the most common, so a fresh derivation on the cut model (a checkpoint
// restore, a rebuild) picks another stencil than the one kept through the splice; the two
// operators still give the same bits, in double and in float mode.
// Rows streaming their own blocks: neither the stencil's nor a class's.
Index streaming_rows(const CompiledOperator& op) {
  const SharedStencil& st = op.stencil;
  Index n = 0;
  for (Index r = 0; r < op.row_count(); ++r) n += !st.shared[r] && st.class_of[r] == 0 ? 1 : 0;
  return n;
}

// A planar cut's recompiled rows repeat a few patterns (rows at the same distance from the
// cut and from the faces): the in-place splice gives those classes, so that after the cut
// about as few rows stream their own blocks as a fresh derivation on the cut operator
// leaves, while the results stay bit for bit those of the rows' own blocks.
TEST(SharedStencil, ACutsRecompiledRowsShareClassesWhereTheirPatternsRepeat) {
  for (OperatorKind kind : kOperators) {
    Model m = build_model(cube(13, kind));
    CutSurface plane = mid_plane();
    plane.origin.x() = 6.0;  // between lattice columns 5 and 6 (positions 5.5 and 6.5)
    const SplitResult cut = split_along(m, plane, m.reference_position);
    ASSERT_GT(cut.edit.rows_recompiled, 100);
    expect_classes_consistent(m.op);
    expect_classes_never_show(m);
    const CompiledOperator fresh = compile_operator(m);
    std::printf(
        "operator %d: %d rows recompiled, %d rows stream after the splice, %d after a "
        "fresh derivation\n",
        int(kind), cut.edit.rows_recompiled, streaming_rows(m.op), streaming_rows(fresh));
    // The bound: the fresh derivation may also group a recompiled row with kept rows of
    // its pattern that the splice does not look at; it cannot do much better on a cut
    // whose rows all come from one surface.
    EXPECT_LE(streaming_rows(m.op), streaming_rows(fresh) + cut.edit.rows_recompiled / 10)
        << int(kind);
    std::vector<Vec3> a(m.particle_count(), Vec3::Zero()), b = a;
    apply_reference(m.op, test_field(m), b);
    CompiledOperator unpaired = m.op;
    clear_pairs(unpaired.stencil);
    apply(unpaired, test_field(m), a);
    EXPECT_TRUE(bitwise_equal(a, b)) << int(kind);
  }
}

// classes_for_new_rows groups rows by their exact pattern even where its key (which reads
// only a row's first entries) cannot tell two patterns apart: rows of two patterns that
// differ in their tenth entry only, interleaved, become two classes numbered in order of
// their first row, a pattern too rare for a class gets none, and no row joins a class
// whose bits it does not have.
TEST(SharedStencil, NewRowsWithTheSameKeyButOtherBlocksGetTheirOwnClass) {
  constexpr Index kEntries = 12;
  CompiledOperator from;
  const auto add_row = [&](Index particle, Real tenth) {
    from.rows.push_back(particle);
    if (from.offsets.empty()) from.offsets.push_back(0);
    for (Index e = 0; e < kEntries; ++e) {
      from.columns.push_back(particle + e - kEntries / 2);
      Mat3 block = Mat3::Identity() * static_cast<Real>(e + 1);
      if (e == 9) block(0, 1) = tenth;
      from.blocks.push_back(block);
    }
    from.offsets.push_back(static_cast<Index>(from.columns.size()));
    from.constant.push_back(Vec3::Zero());
  };
  // Row k: pattern A (even k < 16), B (odd k < 16), then C: A's key, too few rows.
  for (Index k = 0; k < 20; ++k) add_row(100 * (k + 1), k >= 16 ? 3.0 : (k % 2 == 0 ? 1.0 : 2.0));
  std::vector<Index> candidates(20);
  for (Index k = 0; k < 20; ++k) candidates[k] = k;
  SharedStencil stencil;
  const std::vector<std::uint16_t> found = classes_for_new_rows(stencil, from, candidates);
  ASSERT_EQ(stencil.class_count(), 2);
  for (Index k = 0; k < 20; ++k) {
    const std::uint16_t expected = k >= 16 ? 0 : (k % 2 == 0 ? 1 : 2);
    EXPECT_EQ(found[k], expected) << "row " << k;
    if (found[k] > 0) {
      EXPECT_TRUE(row_matches_class(stencil, found[k] - 1, from, k)) << "row " << k;
    }
  }
}

TEST(SharedStencil, ARowsResultDoesNotDependOnWhichStencilHistoryChose) {
  int stencil_changed = 0;
  for (OperatorKind kind : kOperators) {
    Model m = build_model(cube(6, kind));
    CutSurface plane = mid_plane();
    plane.origin.x() = 2.3;
    split_along(m, plane, m.reference_position);
    expect_classes_consistent(m.op);
    Model fresh = m;
    fresh.op = compile_operator(m);
    expect_classes_consistent(fresh.op);
    if (fresh.op.stencil.offset != m.op.stencil.offset ||
        fresh.op.stencil.block != m.op.stencil.block)
      ++stencil_changed;
    const std::vector<Vec3> w = test_field(m);
    for (const bool with_float : {false, true}) {
      std::vector<Vec3> a(m.particle_count(), Vec3::Zero()), b = a;
      if (with_float) {
        apply_float(m.op, make_float_rows(m.op), w, a);
        apply_float(fresh.op, make_float_rows(fresh.op), w, b);
      } else {
        apply(m.op, w, a);
        apply(fresh.op, w, b);
      }
      EXPECT_TRUE(bitwise_equal(a, b)) << int(kind) << " float " << with_float;
    }
  }
  EXPECT_GT(stencil_changed, 0) << "the case this test is about did not occur";
}

// Steps of a model on the paired stencil path against the same model with its stencil
// removed (every row from its own blocks), through a cut. Per step the paired kernel changes a
// row's acceleration by at most B_k = max_r paired_bound (this step's w); an acceleration
// error entering at step k moves d by about (N - k) dt^2 of it by step N, and the elastic
// coupling over these 30 steps (omega dt < 0.05, omega t < 1.5) amplifies that by less
// than the factor 10 allowed (as for the float blocks, tests/core/integrator_test.cpp).
TEST(SharedStencil, StepsMatchThePerRowReferenceThroughACut) {
  for (OperatorKind kind : {OperatorKind::Variational, OperatorKind::Corrected}) {
    Model fast = build_model(cube(13, kind));
    Model ref = fast;
    drop_stencil(ref.op);
    ASSERT_TRUE(fast.op.stencil.paired());
    ASSERT_FALSE(ref.op.stencil.describes(ref.op.row_count()));
    State sf = make_state(fast), sr = make_state(ref);
    const Vec3 centre = 0.5 * fast.lattice.body.extent();
    for (Index p : fast.op.rows) sf.displacement[p] = 0.01 * (fast.reference_position[p] - centre);
    sr.displacement = sf.displacement;
    const int n = 30;
    const double dt = 0.01;
    double estimate_d = 0, estimate_u = 0;
    for (int k = 0; k < n; ++k) {
      if (k == 10) {
        split_along(fast, mid_plane(), fast.reference_position);
        split_along(ref, mid_plane(), ref.reference_position);
        drop_stencil(ref.op);
        mark_topology_change(sf);
        mark_topology_change(sr);
      }
      step(fast, sf, dt, {});
      step(ref, sr, dt, {});
      double b = 0;  // B_k, from the w of this step's force evaluation (state.work)
      for (Index r = 0; r < fast.op.row_count(); ++r)
        b = std::max(b, paired_bound(fast.op, sf.work, r).maxCoeff());
      estimate_d += (n - k) * dt * dt * b;
      estimate_u += dt * b;
    }
    double dd = 0, du = 0;
    for (Index p : fast.op.rows) {
      dd = std::max(dd, (sf.displacement[p] - sr.displacement[p]).cwiseAbs().maxCoeff());
      du = std::max(du, (sf.velocity[p] - sr.velocity[p]).cwiseAbs().maxCoeff());
    }
    EXPECT_GT(estimate_d, 0.0) << "the paired kernel ran";
    EXPECT_LE(dd, 10 * estimate_d) << "operator " << int(kind);
    EXPECT_LE(du, 10 * estimate_u) << "operator " << int(kind);
    std::printf("operator %d: max |d - d_ref| = %.3g (bound %.3g), |u - u_ref| = %.3g (%.3g)\n",
                int(kind), dd, 10 * estimate_d, du, 10 * estimate_u);
  }
}

TEST(SharedStencil, StepsAreBitIdenticalOnOneAndTwoThreads) {
  const Model m = build_model(cube(17, OperatorKind::Variational));
  std::vector<Vec3> result[2];
  for (int threads : {1, 2}) {
    omp_set_num_threads(threads);
    State s = make_state(m);
    s.displacement = test_field(m);
    for (Index p = 0; p < m.particle_count(); ++p)
      if (!has_state(m.kind[p])) s.displacement[p] = Vec3::Zero();
    for (int k = 0; k < 10; ++k) step(m, s, 0.01, {});
    result[threads - 1] = s.displacement;
  }
  omp_set_num_threads(2);
  EXPECT_TRUE(bitwise_equal(result[0], result[1]));
}

}  // namespace
}  // namespace sphcut
