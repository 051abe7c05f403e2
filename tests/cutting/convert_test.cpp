// Cutting by converting particles (thesis 3.2).
#include "sphcut/cutting/convert.hpp"

#include <gtest/gtest.h>

#include "sphcut/core/compile.hpp"
#include "sphcut/core/diagnostics.hpp"
#include "sphcut/core/integrator.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/core/model_edit.hpp"
#include "sphcut/core/state.hpp"

namespace sphcut {
namespace {

ModelSpec cube(OperatorKind op = OperatorKind::Variational) {
  ModelSpec spec;
  spec.material = {0.7, 0.3, 0.2, 1.0};
  spec.body.counts = {9, 9, 9};
  spec.body.spacing = 0.25;
  spec.operator_kind = op;
  spec.boundaries.stress_free_rule = StressFreeRule::Copy;  // the thesis rule (strong form)
  for (Face f : {Face::MinusX, Face::PlusX}) {
    FaceCondition& c = spec.boundaries.faces[static_cast<int>(f)];
    c.type = FaceType::Fixed;
    c.displacement.gradient = Mat3::Zero();
    c.displacement.gradient(0, 0) = 0.1;
  }
  return spec;
}

// A vertical blade pushed down through the top centre of the cube to `depth` (thesis
// figure 5-1, a perforation), sampled every quarter spacing.
ConvertResult perforate(Model& m, Real depth) {
  const Blade blade{0.5};
  ConvertResult total;
  const Real top = m.spec.body.extent().z();
  for (Real z = top + 0.5; z >= top - depth - 1e-12; z -= 0.0625) {
    // The edge points down from its tip; the tip is its upper end here.
    const BladePose pose{Vec3(1.125, 1.125, z), -Vec3::UnitZ()};
    const ConvertResult r = convert_under_blade(m, pose, blade, m.reference_position);
    total.converted += r.converted;
    total.volume_lost += r.volume_lost;
  }
  return total;
}

TEST(Convert, ReportedVolumeLossIsTheConvertedParticlesVolume) {
  Model m = build_model(cube());
  const Index before = m.op.row_count();
  const ConvertResult r = perforate(m, 1.2);
  EXPECT_GT(r.converted, 0);
  EXPECT_EQ(m.op.row_count(), before - r.converted);
  EXPECT_DOUBLE_EQ(r.volume_lost, r.converted * m.particle_volume);
  // The blade runs down x = y = 1.125 through particle centres: one column. Its lowest
  // point reaches z = 2.25 - 1.2 - 0.5 = 0.55 (within a sampling step of 1/16), which
  // lies in the cell [0.5, 0.75] of layer k = 2: layers 2 to 8 are converted.
  EXPECT_EQ(r.converted, 7);
}

TEST(Convert, RecompiledRowsEqualAFullCompile) {
  for (OperatorKind op : {OperatorKind::Variational, OperatorKind::Corrected}) {
    Model m = build_model(cube(op));
    perforate(m, 1.2);
    const CompiledOperator full = compile_operator(m);
    ASSERT_EQ(m.op.rows, full.rows);
    ASSERT_EQ(m.op.columns, full.columns);
    const BlockArray cut = entry_blocks(m.op), fresh = entry_blocks(full);
    for (std::size_t e = 0; e < fresh.size(); ++e) ASSERT_EQ(cut[e], fresh[e]);
  }
}

TEST(Convert, NoRowReadsAConvertedParticle) {
  for (OperatorKind op : {OperatorKind::Variational, OperatorKind::Corrected}) {
    Model m = build_model(cube(op));
    perforate(m, 1.2);
    for (Index c : m.op.columns) ASSERT_TRUE(has_state(m.kind[c])) << "column " << c;
  }
}

TEST(Convert, PerforationStaysOpen) {
  Model m = build_model(cube());
  perforate(m, 1.2);
  State s = make_state(m);
  for (Index p : m.op.rows) s.displacement[p] = Vec3(0.1 * m.reference_position[p].x(), 0, 0);
  mark_topology_change(s);
  for (int i = 0; i < 5000; ++i) step(m, s, 0.01, IntegratorSettings{});
  ASSERT_FALSE(first_non_finite(m, s));
  // The particles on either side of the hole (x neighbours of the removed column, at the
  // top) stay farther apart than they were as neighbours: the hole does not close.
  const Lattice& lat = m.lattice;
  const Index left = lat.index_of({3, 4, 8}), right = lat.index_of({5, 4, 8});
  const Vec3 xl = m.reference_position[left] + s.displacement[left];
  const Vec3 xr = m.reference_position[right] + s.displacement[right];
  EXPECT_GT((xr - xl).norm(), 1.5 * m.spec.body.spacing);
}

TEST(Convert, BestLinkFollowsEquationThreePointThree) {
  // A ghost at the origin linked to +x and +y neighbours: a consultant along +x copies
  // +x; one on the diagonal gets the average of both (a tie).
  const std::vector<Vec3> links{Vec3::UnitX(), Vec3::UnitY()};
  EXPECT_EQ(best_links(Vec3::Zero(), Vec3(2, 0.1, 0), links), std::vector<std::size_t>{0});
  EXPECT_EQ(best_links(Vec3::Zero(), Vec3(1, 1, 0), links), (std::vector<std::size_t>{0, 1}));
}

}  // namespace
}  // namespace sphcut
