#include "sphcut/core/deformation_gradient.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cstring>

#include "nonlinear_test_support.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/core/model_edit.hpp"

namespace sphcut {
namespace {

using testing::cut_at_x;
using testing::free_box;

const Mat3 kGradient = (Mat3() << 0.3, -0.1, 0.05, 0.2, -0.15, 0.1, -0.05, 0.25, 0.4).finished();
const Vec3 kOffset(0.7, -0.2, 0.1);

std::vector<Vec3> affine(const Model& m) {
  std::vector<Vec3> d(m.particle_count(), Vec3::Zero());
  for (Index p : m.op.rows) d[p] = kGradient * m.reference_position[p] + kOffset;
  return d;
}

// Largest |F_c - (I + A)| over the cells. Round-off: the corrected gradient sums about 30
// terms of size |A| |xi| ~ 1 with weights ~ 1/dx, so 1e-12 leaves a factor 100.
Real largest_error(const Model& m, const std::vector<Vec3>& d) {
  Real worst = 0;
  for (Index c = 0; c < m.deformation.cell_count(); ++c)
    worst = std::max(worst, (displacement_gradient(m.deformation, c, d) - kGradient).norm());
  return worst;
}

TEST(DeformationGradient, ReproducesAffineFieldsOnAFreeBody) {
  const Model m = build_model(free_box(MaterialModel::Corotational));
  ASSERT_EQ(m.deformation.cell_count(), m.op.row_count());
  EXPECT_LT(largest_error(m, affine(m)), 1e-12);
}

TEST(DeformationGradient, ReproducesAffineFieldsMeetingAFixedFace) {
  ModelSpec s = free_box(MaterialModel::NeoHookean);
  FaceCondition& fixed = s.boundaries.faces[static_cast<int>(Face::MinusX)];
  fixed.type = FaceType::Fixed;
  fixed.displacement = {kGradient, kOffset};  // the face holds the affine field
  const Model m = build_model(s);
  // The cells next to the face read its ghosts through their odd images.
  bool reads_images = false;
  for (const StencilEntry& e : m.deformation.entries)
    reads_images = reads_images || e.sign < 0 || e.constant.norm() > 0;
  EXPECT_TRUE(reads_images);
  EXPECT_LT(largest_error(m, affine(m)), 1e-12);
}

TEST(DeformationGradient, CutPiecesReproduceTheirOwnAffineFields) {
  Model m = build_model(free_box(MaterialModel::Corotational));
  const EditResult r = cut_at_x(m, 0.4);
  ASSERT_GT(r.pairs_severed, 0);
  // A different affine field on each side: each piece's cells see only their own side.
  std::vector<Vec3> d = affine(m);
  for (Index p : m.op.rows)
    if (m.reference_position[p].x() > 0.4) d[p] += Vec3(5.0, -3.0, 1.0);
  EXPECT_LT(largest_error(m, d), 1e-12);
}

TEST(DeformationGradient, LinearModelBuildsNoStencil) {
  ModelSpec s = free_box(MaterialModel::Linear);
  EXPECT_TRUE(build_model(s).deformation.empty());
}

TEST(DeformationGradient, IncidencesListEveryEntryTwice) {
  const Model m = build_model(free_box(MaterialModel::Corotational));
  const DeformationStencil& s = m.deformation;
  EXPECT_EQ(s.incidences.size(), 2 * s.entries.size());
  for (Index p = 0; p < m.particle_count(); ++p)
    for (Index i = s.incidence_offsets[p] + 1; i < s.incidence_offsets[p + 1]; ++i)
      EXPECT_LE(s.incidences[i - 1].entry, s.incidences[i].entry);
}

// A cut recompiles only the cells near it (recompile_deformation_cells): the stencil it
// leaves equals a full compile bit for bit, after a partial (split) cut, a second cut
// next to the first, and a conversion of particles to ghosts at the cut.
bool same_bits(const void* a, const void* b, std::size_t n) { return std::memcmp(a, b, n) == 0; }

void expect_bitwise_equal(const DeformationStencil& a, const DeformationStencil& b) {
  EXPECT_EQ(a.cells, b.cells);
  EXPECT_EQ(a.cell_of, b.cell_of);
  EXPECT_EQ(a.offsets, b.offsets);
  EXPECT_EQ(a.entry_cell, b.entry_cell);
  EXPECT_EQ(a.incidence_offsets, b.incidence_offsets);
  ASSERT_EQ(a.entries.size(), b.entries.size());
  int differing = 0;
  for (std::size_t e = 0; e < a.entries.size(); ++e) {
    const StencilEntry &x = a.entries[e], &y = b.entries[e];
    const bool same = same_bits(x.gradient.data(), y.gradient.data(), sizeof(Real) * 3) &&
                      same_bits(x.offset.data(), y.offset.data(), sizeof(Real) * 3) &&
                      same_bits(&x.hourglass, &y.hourglass, sizeof(Real)) &&
                      x.particle == y.particle && same_bits(&x.sign, &y.sign, sizeof(Real)) &&
                      same_bits(x.constant.data(), y.constant.data(), sizeof(Real) * 3);
    differing += !same;
  }
  EXPECT_EQ(differing, 0);
  ASSERT_EQ(a.incidences.size(), b.incidences.size());
  for (std::size_t i = 0; i < a.incidences.size(); ++i) {
    EXPECT_EQ(a.incidences[i].entry, b.incidences[i].entry);
    EXPECT_TRUE(
        same_bits(&a.incidences[i].coefficient, &b.incidences[i].coefficient, sizeof(Real)));
  }
}

TEST(DeformationGradient, LocalRecompileAfterCutsEqualsAFullCompile) {
  ModelSpec spec = free_box(MaterialModel::NeoHookean, {9, 6, 5});
  FaceCondition& fixed = spec.boundaries.faces[static_cast<int>(Face::MinusX)];
  fixed.type = FaceType::Fixed;
  fixed.displacement.offset = Vec3(0.01, -0.02, 0.03);  // odd images with constants
  Model m = build_model(spec);
  const Index before = m.deformation.cell_count();
  // A split: the plane x = x0 severed over the lower half of y only (the body holds together).
  auto split = [&](Real x0, Real y_below) {
    std::vector<PairCut> cuts;
    for (Index a = 0; a < m.particle_count(); ++a) {
      if (!has_state(m.kind[a])) continue;
      for (Index e = m.pairs.offsets[a]; e < m.pairs.offsets[a + 1]; ++e) {
        const Vec3& xa = m.reference_position[a];
        const Vec3& xb = m.reference_position[m.pairs.neighbor[e]];
        if ((xa.x() < x0) != (xb.x() < x0) && xa.y() < y_below && xb.y() < y_below)
          cuts.push_back({e, {a}});
      }
    }
    return sever_pairs(m, cuts);
  };
  const EditResult first = split(0.6, 1.5);
  ASSERT_GT(first.pairs_severed, 0);
  EXPECT_LT(first.rows_recompiled, before);  // local: not every row
  expect_bitwise_equal(m.deformation, compile_deformation_stencil(m));
  ASSERT_GT(split(1.1, 1.0).pairs_severed, 0);
  expect_bitwise_equal(m.deformation, compile_deformation_stencil(m));
  // Convert the particles next to the first cut (a cut that removes material).
  std::vector<Index> removed;
  for (Index p : m.op.rows) {
    const Vec3& x = m.reference_position[p];
    if (std::abs(x.x() - 0.75) < 0.3 && x.y() < 1.5) removed.push_back(p);
  }
  ASSERT_FALSE(removed.empty());
  const EditResult converted = convert_to_ghosts(m, removed);
  EXPECT_GT(converted.particles_converted, 0);
  EXPECT_EQ(m.deformation.cell_count(), before - converted.particles_converted);
  expect_bitwise_equal(m.deformation, compile_deformation_stencil(m));
}

}  // namespace
}  // namespace sphcut
