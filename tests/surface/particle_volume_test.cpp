// Current volume ratios of the particles: J = det F in the interior of a uniformly
// deformed body, unchanged by free faces and by cuts.
#include "sphcut/surface/particle_volume.hpp"

#include <gtest/gtest.h>

#include "sphcut/core/model.hpp"
#include "sphcut/cutting/split.hpp"

namespace sphcut {
namespace {

Model cube() {
  ModelSpec spec;
  spec.body.counts = {9, 9, 9};
  spec.body.spacing = 0.25;
  return build_model(spec);
}

State deformed(const Model& m, const Mat3& gradient) {
  State s = make_state(m);
  for (Index p : m.op.rows) s.displacement[p] = gradient * m.reference_position[p];
  return s;
}

TEST(ParticleVolume, UndeformedBodyHasRatioOneEverywhere) {
  const Model m = cube();
  std::vector<Real> j;
  current_volume_ratios(m, make_state(m), DisplayKernel(DisplayKernelKind::Cone, 0.375), j);
  for (Index p = 0; p < m.particle_count(); ++p)
    EXPECT_EQ(j[p], has_state(m.kind[p]) ? 1.0 : 0.0) << p;  // the same sums, bit for bit
}

TEST(ParticleVolume, UniformDeformationGivesDetF) {
  const Model m = cube();
  Mat3 g = Mat3::Zero();
  g(0, 0) = 0.1;    // stretch along x
  g(1, 1) = -0.05;  // some contraction along y
  g(0, 2) = 0.05;   // and shear, which leaves the volume alone
  const State s = deformed(m, g);
  std::vector<Real> j;
  current_volume_ratios(m, s, DisplayKernel(DisplayKernelKind::Cone, 0.375), j);
  const Real det = (Mat3::Identity() + g).determinant();
  for (Index p : m.op.rows) {
    // Two 19-point sums of the cone over the lattice estimate 1/det F only to first order in
    // the strain, with the lattice's anisotropy: measured up to 4.8 % off under these strains
    // of up to 10 %, at faces and in the interior alike. 6 %: the weighted field then stays
    // within 6 % of 1 inside, far above the iso-value 0.8, which is what it is for.
    EXPECT_NEAR(j[p] / det, 1.0, 0.06) << "particle " << p;
  }
}

TEST(ParticleVolume, ACutDoesNotChangeTheRatios) {
  // Cut through the mid-plane, undeformed: the particles by the cut lose the same
  // neighbours in both sums, so their ratio stays 1 (an opened cut does not inflate them).
  Model m = cube();
  CutSurface plane;
  plane.origin = Vec3(1.0, -5, -5);
  plane.edge = Vec3::UnitZ();
  plane.sweep = Vec3::UnitY();
  plane.edge_length = plane.sweep_length = 20;
  split_along(m, plane, m.reference_position);
  ASSERT_GT(m.count(ParticleKind::Hybrid), 0);
  State s = make_state(m);
  for (Index p : m.op.rows)  // the +x piece moved away rigidly by one spacing
    if (m.reference_position[p].x() > 1.0) s.displacement[p] = Vec3(0.25, 0, 0);
  std::vector<Real> j;
  current_volume_ratios(m, s, DisplayKernel(DisplayKernelKind::Cone, 0.375), j);
  for (Index p : m.op.rows) EXPECT_NEAR(j[p], 1.0, 1e-12) << "particle " << p;
}

}  // namespace
}  // namespace sphcut
