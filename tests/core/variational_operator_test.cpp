// The variational operator's interior-cell replay (variational_operator.hpp, InteriorCells):
// a cell of the uniform interior reads only its stencil's lattice offsets, so replaying one
// evaluated cell for all the others gives the operator of evaluating each, to the bit, on
// any spacing and origin, through cuts and conversions, for whole compiles and row
// recompiles alike.
#include "sphcut/core/variational_operator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "core/operator_test_support.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/core/model_edit.hpp"
#include "sphcut/cutting/split.hpp"

namespace sphcut {
namespace {

// The cuttable cube on a spacing and origin whose lattice positions are not exact in
// binary, so that the reference positions' differences vary in their last bits from place
// to place (the offsets times the spacing do not).
ModelSpec awkward_cube(int n) {
  ModelSpec spec = test_support::cuttable_cube(n, OperatorKind::Variational);
  spec.body.spacing = 0.0037;
  spec.body.origin = Vec3(0.1, -0.33, 0.707);
  return spec;
}

// A plane x = const between lattice columns, through the whole body.
CutSurface plane_through(const Model& m, Real x_fraction) {
  const Real dx = m.lattice.body.spacing;
  const Vec3 o = m.lattice.body.origin;
  const Int3 n = m.lattice.body.counts;
  CutSurface s;
  s.origin =
      Vec3(o.x() + std::round(x_fraction * n[0]) * dx + 0.3 * dx, o.y() - 3 * dx, o.z() - 3 * dx);
  s.edge = Vec3::UnitZ();
  s.sweep = Vec3::UnitY();
  s.edge_length = (n[2] + 6) * dx;
  s.sweep_length = (0.6 * n[1] + 3) * dx;  // a partial cut: its end stops inside the body
  return s;
}

void expect_replay_is_evaluation(const Model& m) {
  test_support::expect_equal_without_explicit_zeros(
      compile_variational_operator(m, InteriorCells::Replayed),
      compile_variational_operator(m, InteriorCells::Evaluated));
  // A row recompile (what a cut runs) replays too: a band of rows across the body.
  std::vector<Index> rows;
  for (const Index p : m.op.rows)
    if (std::abs(m.lattice.coord_of(p)[0] - m.lattice.body.counts[0] / 2) <= 2) rows.push_back(p);
  test_support::expect_equal_without_explicit_zeros(
      compile_variational_rows(m, rows, InteriorCells::Replayed),
      compile_variational_rows(m, rows, InteriorCells::Evaluated));
}

TEST(VariationalOperator, ReplayedInteriorCellsAreTheEvaluatedOnesToTheBit) {
  Model m = build_model(awkward_cube(11));
  expect_replay_is_evaluation(m);

  ASSERT_GT(split_along(m, plane_through(m, 0.5), m.reference_position).edit.pairs_severed, 0);
  expect_replay_is_evaluation(m);
  // The model's own operator, spliced by the cut, is the fresh compile.
  test_support::expect_equal_without_explicit_zeros(
      m.op, compile_variational_operator(m, InteriorCells::Evaluated));

  std::vector<Index> doomed;
  for (const Index p : m.op.rows) {
    const Int3 c = m.lattice.coord_of(p);
    if (c[0] == 3 && c[1] < 4) doomed.push_back(p);
  }
  ASSERT_GT(convert_to_ghosts(m, doomed).particles_converted, 0);
  expect_replay_is_evaluation(m);
}

// The point of computing r from the lattice offsets: the interior rows of a body on an
// awkward spacing are the same to the bit, so they share one stencil (shared_stencil.hpp)
// as on a unit spacing.
TEST(VariationalOperator, InteriorRowsAgreeToTheBitOnAnySpacing) {
  const int n = 12;
  ModelSpec unit = awkward_cube(n);
  unit.body.spacing = 1.0;
  unit.body.origin = Vec3::Zero();
  const Model exact = build_model(unit);
  const Model awkward = build_model(awkward_cube(n));
  ASSERT_GT(exact.op.stencil.shared_rows, 0);
  EXPECT_EQ(awkward.op.stencil.shared_rows, exact.op.stencil.shared_rows);
  EXPECT_EQ(awkward.op.stencil.shared, exact.op.stencil.shared);
}

}  // namespace
}  // namespace sphcut
