// The shared lattice stencil (shared_stencil.hpp): derived bitwise from the compiled
// operator, maintained through cuts and conversions, and the optimised apply/step agree
// with the plain per-row reference bit for bit (bound 0: a shared row multiplies the same
// blocks by the same values and sums them in the same order, so nothing may differ).
#include "sphcut/core/shared_stencil.hpp"

#include <gtest/gtest.h>
#include <omp.h>

#include <cstring>
#include <vector>

#include "sphcut/core/compile.hpp"
#include "sphcut/core/integrator.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/core/model_edit.hpp"
#include "sphcut/core/state.hpp"
#include "sphcut/cutting/split.hpp"

namespace sphcut {
namespace {

ModelSpec cube(int n, OperatorKind op) {
  ModelSpec spec;
  spec.body.counts = {n, n, n};
  spec.body.spacing = 1.0;
  spec.operator_kind = op;
  spec.gravity = Vec3(0, 0, -0.01);
  // The thesis's copy rule: the strong-form operators can then be cut.
  spec.boundaries.stress_free_rule = StressFreeRule::Copy;
  // One clamped face, so that rows differ by boundary as well as by distance to a face.
  FaceCondition& c = spec.boundaries.faces[static_cast<int>(Face::MinusX)];
  c.type = FaceType::Fixed;
  c.displacement.gradient = Mat3::Zero();
  return spec;
}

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

void expect_apply_matches_reference(const Model& m) {
  const std::vector<Vec3> w = test_field(m);
  for (bool with_constant : {true, false}) {
    std::vector<Vec3> fast(m.particle_count(), Vec3::Zero()), ref = fast;
    apply(m.op, w, fast, with_constant);
    apply_reference(m.op, w, ref, with_constant);
    EXPECT_TRUE(bitwise_equal(fast, ref)) << "with_constant " << with_constant;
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

TEST(SharedStencil, ApplyIsBitwiseTheReferenceOnOneAndTwoThreads) {
  // 17^3 = 4913 rows: above parallel_threshold, so two threads really split the rows.
  for (OperatorKind kind : kOperators) {
    const Model m = build_model(cube(17, kind));
    for (int threads : {1, 2}) {
      omp_set_num_threads(threads);
      expect_apply_matches_reference(m);
    }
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
  for (OperatorKind kind : kOperators) {
    Model m = build_model(cube(13, kind));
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
    std::vector<Index> doomed;
    for (Index p : m.op.rows)
      if (std::abs(m.reference_position[p].x() - 6.5) < 0.1 && m.reference_position[p].y() < 6)
        doomed.push_back(p);
    const EditResult converted = convert_to_ghosts(m, doomed);
    ASSERT_GT(converted.particles_converted, 0);
    expect_consistent(m.op);
    expect_apply_matches_reference(m);
  }
}

// Steps of a model on the stencil path against the same model with its stencil removed
// (every row from its own blocks), through a cut: bit-identical states.
TEST(SharedStencil, StepsMatchThePerRowReferenceThroughACut) {
  for (OperatorKind kind : {OperatorKind::Variational, OperatorKind::Corrected}) {
    Model fast = build_model(cube(13, kind));
    Model ref = fast;
    ref.op.stencil = SharedStencil{};
    ASSERT_FALSE(ref.op.stencil.describes(ref.op.row_count()));
    State sf = make_state(fast), sr = make_state(ref);
    const Vec3 centre = 0.5 * fast.lattice.body.extent();
    for (Index p : fast.op.rows) sf.displacement[p] = 0.01 * (fast.reference_position[p] - centre);
    sr.displacement = sf.displacement;
    for (int k = 0; k < 30; ++k) {
      if (k == 10) {
        split_along(fast, mid_plane(), fast.reference_position);
        split_along(ref, mid_plane(), ref.reference_position);
        ref.op.stencil = SharedStencil{};
        mark_topology_change(sf);
        mark_topology_change(sr);
      }
      step(fast, sf, 0.01, {});
      step(ref, sr, 0.01, {});
    }
    EXPECT_TRUE(bitwise_equal(sf.displacement, sr.displacement)) << "operator " << int(kind);
    EXPECT_TRUE(bitwise_equal(sf.velocity, sr.velocity)) << "operator " << int(kind);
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
