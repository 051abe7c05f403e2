#include "sphcut/core/deformation_gradient.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "nonlinear_test_support.hpp"
#include "sphcut/core/model.hpp"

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

}  // namespace
}  // namespace sphcut
