#pragma once
// Comparing operators that cuts spliced with fresh compiles.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "sphcut/core/compile.hpp"
#include "sphcut/core/compiled_operator.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/cutting/cut_surface.hpp"

namespace sphcut::test_support {

// An n^3 cube (spacing 1, slight gravity) that every operator can cut: the thesis's copy
// rule for the stress-free ghosts (the strong-form operators cannot be cut with the
// traction-free rule), and the -x face clamped, so that rows differ by boundary kind as
// well as by distance to a face.
inline ModelSpec cuttable_cube(int n, OperatorKind op) {
  ModelSpec spec;
  spec.body.counts = {n, n, n};
  spec.body.spacing = 1.0;
  spec.operator_kind = op;
  spec.gravity = Vec3(0, 0, -0.01);
  spec.boundaries.stress_free_rule = StressFreeRule::Copy;
  FaceCondition& c = spec.boundaries.faces[static_cast<int>(Face::MinusX)];
  c.type = FaceType::Fixed;
  c.displacement.gradient = Mat3::Zero();
  return spec;
}

// The same rules, term by term, to the bit.
inline void expect_same_rules(const RuleTable& a, const RuleTable& b) {
  ASSERT_EQ(a.size(), b.size());
  for (Index r = 0; r < a.size(); ++r) {
    ASSERT_EQ(a.begin(r), b.begin(r));
    ASSERT_EQ(a.end(r), b.end(r));
    ASSERT_EQ(a.constant(r), b.constant(r));
    for (Index t = a.begin(r); t < a.end(r); ++t) {
      ASSERT_EQ(a.term(t).particle, b.term(t).particle);
      ASSERT_EQ(a.term(t).coefficient, b.term(t).coefficient);
    }
  }
}

// The plane x = x0 from y = z = -5, `sweep` long along +y and `edge` along +z: through the
// whole of a cube of up to 24^3 (spacing 1) at the defaults, a partial cut for a shorter
// sweep. Particles sit at k + 1/2, so an x0 such as 6.3 runs between two columns.
inline CutSurface plane_x_at(Real x0, Real sweep = 30, Real edge = 30) {
  CutSurface s;
  s.origin = Vec3(x0, -5, -5);
  s.edge = Vec3::UnitZ();
  s.sweep = Vec3::UnitY();
  s.edge_length = edge;
  s.sweep_length = sweep;
  return s;
}

// The rows of m on the plane x = 6.5 below y = 6: what the tests convert to ghosts (a
// slot through part of a 13^3 cube, particles sitting at k + 1/2).
inline std::vector<Index> slot_rows(const Model& m) {
  std::vector<Index> rows;
  for (Index p : m.op.rows)
    if (std::abs(m.reference_position[p].x() - 6.5) < 0.1 && m.reference_position[p].y() < 6)
      rows.push_back(p);
  return rows;
}

// op without its explicit zero blocks (compile.hpp): the entries a fresh compile of the
// same model holds. The stencil is not carried over.
inline CompiledOperator without_explicit_zeros(const CompiledOperator& op) {
  CompiledOperator out;
  out.rows = op.rows;
  out.constant = op.constant;
  out.offsets.push_back(0);
  for (Index r = 0; r < op.row_count(); ++r) {
    for (Index e = op.offsets[r]; e < op.offsets[r + 1]; ++e)
      if (!is_explicit_zero(entry_block(op, r, e))) {
        out.columns.push_back(op.columns[e]);
        out.blocks.push_back(entry_block(op, r, e));
      }
    out.offsets.push_back(static_cast<Index>(out.columns.size()));
  }
  return out;
}

// a and b, their explicit zeros left out, have the same arrays bit for bit.
inline void expect_equal_without_explicit_zeros(const CompiledOperator& a,
                                                const CompiledOperator& b) {
  const CompiledOperator x = without_explicit_zeros(a), y = without_explicit_zeros(b);
  ASSERT_EQ(x.rows, y.rows);
  ASSERT_EQ(x.offsets, y.offsets);
  ASSERT_EQ(x.columns, y.columns);
  for (std::size_t e = 0; e < y.blocks.size(); ++e) ASSERT_EQ(x.blocks[e], y.blocks[e]) << e;
  for (std::size_t r = 0; r < y.constant.size(); ++r) ASSERT_EQ(x.constant[r], y.constant[r]) << r;
}

}  // namespace sphcut::test_support
