// Cutting by splitting (thesis 3.3.2) on the compiled operator and in motion.
#include "sphcut/cutting/split.hpp"

#include <gtest/gtest.h>
#include <omp.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "core/operator_test_support.hpp"
#include "sphcut/core/compile.hpp"
#include "sphcut/core/diagnostics.hpp"
#include "sphcut/core/integrator.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/core/stability.hpp"
#include "sphcut/core/state.hpp"
#include "sphcut/cutting/convert.hpp"

namespace sphcut {
namespace {

using test_support::expect_equal_without_explicit_zeros;

// The thesis chapter 5 cube (scenes/thesis_prestretch.json) without gravity: 9^3
// particles at spacing 0.25, clamped x faces prescribing d(x) = 0.1 x.
ModelSpec prestretched_cube(OperatorKind op = OperatorKind::Variational, Real ratio = 0.75) {
  ModelSpec spec;
  spec.material = {0.7, 0.3, 0.2, 1.0};
  spec.body.counts = {9, 9, 9};
  spec.body.spacing = 0.25;
  spec.smoothing_ratio = ratio;
  spec.operator_kind = op;
  for (Face f : {Face::MinusX, Face::PlusX}) {
    FaceCondition& c = spec.boundaries.faces[static_cast<int>(f)];
    c.type = FaceType::Fixed;
    c.displacement.gradient = Mat3::Zero();
    c.displacement.gradient(0, 0) = 0.1;
  }
  return spec;
}

// A plane x = x0 across the whole lattice, ghosts included: edge along z, sweep along y.
CutSurface plane_x(Real x0, Real lo = -5, Real length = 20) {
  CutSurface s;
  s.origin = Vec3(x0, lo, lo);
  s.edge = Vec3::UnitZ();
  s.sweep = Vec3::UnitY();
  s.edge_length = length;
  s.sweep_length = length;
  return s;
}

// Which side of x = x0 a particle lies on, as split_along decides it (on the plane: the
// normal's side, here -x, with the lower x).
bool upper_side(const Model& m, Index p, Real x0) { return m.reference_position[p].x() > x0; }

TEST(Split, FullPlanarCutDecouplesTheCompiledOperator) {
  for (OperatorKind op : {OperatorKind::Variational, OperatorKind::Corrected}) {
    ModelSpec spec = prestretched_cube(op);
    spec.boundaries.stress_free_rule = StressFreeRule::Copy;  // strong form: thesis rule
    Model m = build_model(spec);
    const Real x0 = 1.125;  // the mid-plane, through the particles of column 4
    const SplitResult r = split_along(m, plane_x(x0), m.reference_position);
    EXPECT_GT(r.edit.pairs_severed, 0);
    EXPECT_GT(r.edit.hybrids_created, 0);
    Index coupling = 0;
    for (Index row = 0; row < m.op.row_count(); ++row)
      for (Index e = m.op.offsets[row]; e < m.op.offsets[row + 1]; ++e)
        coupling += !is_explicit_zero(entry_block(m.op, row, e)) &&
                    upper_side(m, m.op.rows[row], x0) != upper_side(m, m.op.columns[e], x0);
    EXPECT_EQ(coupling, 0) << "operator entries coupling the two halves, operator " << int(op);

    // Pushing one piece moves nothing on the other: the acceleration of the lower half
    // from a displacement of the upper half alone is exactly zero.
    std::vector<Vec3> w(m.particle_count(), Vec3::Zero()), a(m.particle_count(), Vec3::Zero());
    for (Index p : m.op.rows)
      if (upper_side(m, p, x0)) w[p] = Vec3(0.3, -0.2, 0.1) + 0.05 * m.reference_position[p];
    apply(m.op, w, a, false);
    for (Index p : m.op.rows) {
      if (!upper_side(m, p, x0)) {
        ASSERT_EQ(a[p], Vec3::Zero()) << "particle " << p;
      }
    }
  }
}

TEST(Split, ObliqueCutMeetingAClampedFaceDecouplesThroughTheFixedGhosts) {
  // The plane x + y / 2 = 0.6 cuts a corner wedge off the cube; it meets the clamped -x face
  // at y = 1.2, obliquely, so some fixed ghosts on one side have their odd images (which
  // set their value) on the other. A fixed ghost then acts as stress-free towards the
  // particles across from its image: no operator entry may couple the two pieces.
  // (No particle lies on the plane: 4 (x + y / 2) is a multiple of 1/2 plus 3/4.)
  const Vec3 normal = Vec3(1, 0.5, 0).normalized();
  auto side = [&](const Model& m, Index p) {
    return m.reference_position[p].dot(Vec3(1, 0.5, 0)) > 0.6;
  };
  for (OperatorKind op : {OperatorKind::Variational, OperatorKind::Corrected}) {
    ModelSpec spec = prestretched_cube(op);
    spec.boundaries.stress_free_rule = StressFreeRule::Copy;  // strong form: thesis rule
    Model m = build_model(spec);
    CutSurface plane;
    plane.edge = Vec3::UnitZ();
    plane.sweep = normal.cross(plane.edge).normalized();
    plane.origin = Vec3(0.6, 0, -5) - 10 * plane.sweep;
    plane.edge_length = 20;
    plane.sweep_length = 20;
    ASSERT_NEAR(plane.origin.dot(Vec3(1, 0.5, 0)), 0.6, 1e-12);
    const SplitResult r = split_along(m, plane, m.reference_position);
    EXPECT_GT(r.edit.pairs_severed, 0);
    Index coupling = 0;
    for (Index row = 0; row < m.op.row_count(); ++row)
      for (Index e = m.op.offsets[row]; e < m.op.offsets[row + 1]; ++e)
        coupling += !is_explicit_zero(entry_block(m.op, row, e)) &&
                    side(m, m.op.rows[row]) != side(m, m.op.columns[e]);
    EXPECT_EQ(coupling, 0) << "operator entries coupling the two pieces, operator " << int(op);
  }
}

TEST(Split, StrongFormWithTractionFreeGhostsIsRefused) {
  Model m = build_model(prestretched_cube(OperatorKind::Corrected));
  EXPECT_THROW(split_along(m, plane_x(1.0), m.reference_position), std::invalid_argument);
}

// A cut only removes couplings, so its splice keeps every row in its slot (compile.hpp):
// the entries do not move, the lost couplings are explicit zeros, and the operator applies
// to the bits of a fresh compile (a zero block adds +-0 to a row's sum, which changes no
// sum but an exact -0; the field below has none).
TEST(Split, ACutKeepsEveryRowInItsSlotWithExplicitZeros) {
  Model m = build_model(prestretched_cube());
  const std::vector<Index> offsets = m.op.offsets, columns = m.op.columns;
  const Index* storage = m.op.columns.data();
  const SplitResult r = split_along(m, plane_x(1.125), m.reference_position);
  ASSERT_GT(r.edit.pairs_severed, 0);
  EXPECT_EQ(m.op.offsets, offsets);
  EXPECT_EQ(m.op.columns, columns);
  EXPECT_EQ(m.op.columns.data(), storage) << "the columns were not reallocated";
  const CompiledOperator fresh = compile_operator(m);
  const BlockArray blocks = entry_blocks(m.op);
  const auto zeros = std::count_if(blocks.begin(), blocks.end(), is_explicit_zero);
  EXPECT_GT(zeros, 0);
  EXPECT_EQ(static_cast<std::size_t>(zeros), blocks.size() - fresh.columns.size());
  std::vector<Vec3> w(m.particle_count());
  for (Index p = 0; p < m.particle_count(); ++p) {
    const Vec3& x = m.reference_position[p];
    w[p] = Vec3(std::sin(0.7 * x.x() + 0.3 * x.y()), std::cos(0.5 * x.z() - 0.2 * x.x()),
                0.01 * x.squaredNorm() + 0.1);
  }
  // Both paths: the kernel's (stencil, classes, pairs) and the reference's (each row's own
  // blocks in order, the zeros included).
  std::vector<Vec3> a(m.particle_count(), Vec3::Zero()), b = a, c = a, d = a;
  apply(m.op, w, a);
  apply(fresh, w, b);
  apply_reference(m.op, w, c);
  apply_reference(fresh, w, d);
  for (Index p : m.op.rows) {
    ASSERT_EQ(a[p], b[p]) << "particle " << p;
    ASSERT_EQ(c[p], d[p]) << "particle " << p;
  }
}

TEST(Split, RecompiledRowsEqualAFullCompileToTheBit) {
  for (OperatorKind op : {OperatorKind::Variational, OperatorKind::Corrected}) {
    ModelSpec spec = prestretched_cube(op);
    spec.boundaries.stress_free_rule = StressFreeRule::Copy;
    Model m = build_model(spec);
    CutSurface diagonal;
    diagonal.origin = Vec3(0.3, -1, -1);
    diagonal.edge = Vec3::UnitZ();
    diagonal.sweep = Vec3(1, 1, 0).normalized();
    diagonal.edge_length = 2.0;  // a partial cut: ends inside the body
    diagonal.sweep_length = 5;
    split_along(m, diagonal, m.reference_position);
    split_along(m, plane_x(0.9, -5, 6.2), m.reference_position);
    // The explicit zeros the splice keeps aside (compiled_operator.hpp), the same arrays.
    expect_equal_without_explicit_zeros(m.op, compile_operator(m));
  }
}

TEST(Split, CuttingTwiceAlongTheSameSurfaceChangesNothing) {
  Model m = build_model(prestretched_cube());
  split_along(m, plane_x(1.0), m.reference_position);
  const SplitResult again = split_along(m, plane_x(1.0), m.reference_position);
  EXPECT_EQ(again.edit.pairs_severed, 0);
  EXPECT_EQ(again.edit.rows_recompiled, 0);
}

// Runs `steps` steps of the thesis's dt = 0.01 with Beeman; returns the largest energy.
Real run(const Model& m, State& s, int steps) {
  Real largest = 0;
  for (int i = 0; i < steps; ++i) {
    step(m, s, 0.01, IntegratorSettings{});
    if (i % 100 == 99) {
      if (first_non_finite(m, s)) ADD_FAILURE() << "non-finite at step " << i;
      largest = std::max(largest, kinetic_energy(m, s) + elastic_energy(m, s));
    }
  }
  return largest;
}

State prestretched_state(const Model& m) {
  State s = make_state(m);
  for (Index p : m.op.rows) s.displacement[p] = Vec3(0.1 * m.reference_position[p].x(), 0, 0);
  return s;
}

// Mean x displacement of the particles of lattice column i (x index).
Real column_displacement(const Model& m, const State& s, Index i) {
  Real sum = 0;
  int n = 0;
  for (Index p : m.op.rows)
    if (m.lattice.coord_of(p)[0] == i) {
      sum += s.displacement[p].x();
      ++n;
    }
  return sum / n;
}

// Thesis figure 5-2, analytically: a cube prestretched by d = 0.1 x between its clamped x
// faces and cut through along its mid-plane relaxes into two unstrained halves, the one
// at rest and the other moved by the full 0.1 L: the cut opens by 10 % of the length.
TEST(Split, ThesisVerticalCutOpensByTenPercentOfTheLength) {
  Model m = build_model(prestretched_cube());
  State s = prestretched_state(m);
  run(m, s, 500);  // the lateral contraction of the prestretch settles a little
  split_along(m, plane_x(1.125), m.reference_position);
  mark_topology_change(s);
  const Real largest = run(m, s, 15000);
  const Real length = m.spec.body.extent().x();
  const Real gap = column_displacement(m, s, 5) - column_displacement(m, s, 4);
  std::printf("gap %.6f (0.1 L = %.6f), lower half %.2e, upper half %.6f\n", gap, 0.1 * length,
              column_displacement(m, s, 0), column_displacement(m, s, 8));
  // Issue 3: within 5 %. The halves are exactly affine at rest (the variational operator
  // reproduces affine fields), so what remains is the decay of the slowest mode.
  EXPECT_NEAR(gap, 0.1 * length, 0.05 * 0.1 * length);
  EXPECT_LT(largest, 1.0);
}

// A cut through half the depth from the top opens and stays stable.
TEST(Split, PartialIncisionOpensAndStaysStable) {
  Model m = build_model(prestretched_cube());
  State s = prestretched_state(m);
  const Real depth = 0.5 * m.spec.body.extent().z();
  split_along(m, plane_x(1.0, m.spec.body.extent().z() - depth, 20), m.reference_position);
  mark_topology_change(s);
  const Real energy0 = elastic_energy(m, s);
  const Real largest = run(m, s, 20000);
  EXPECT_LE(largest, 1.01 * energy0) << "energy grew after the cut";
  // The top opens (columns 3 and 4 around x = 1.0 part), the bottom stays joined.
  const auto gap_at = [&](Index k) {
    Real upper = 0, lower = 0;
    int nu = 0, nl = 0;
    for (Index p : m.op.rows) {
      const Int3 c = m.lattice.coord_of(p);
      if (c[2] != k) continue;
      if (c[0] == 4) {
        upper += s.displacement[p].x();
        ++nu;
      }
      if (c[0] == 3) {
        lower += s.displacement[p].x();
        ++nl;
      }
    }
    return upper / nu - lower / nl;
  };
  std::printf("gap at top %.5f, at bottom %.5f (uncut spacing strain 0.025)\n", gap_at(8),
              gap_at(0));
  EXPECT_GT(gap_at(8), 2 * gap_at(0));
}

// A diagonal surface cut (thesis figure 5-3) through part of the body.
CutSurface diagonal_cut() {
  CutSurface d;
  d.origin = Vec3(0.2, -1, 1.0);
  d.edge = Vec3::UnitY();
  d.sweep = Vec3(1, 0, 1).normalized();
  d.edge_length = 5;
  d.sweep_length = 2.0;
  return d;
}

// Two orthogonal cuts meeting in an edge (thesis figure 3-7): a vertical one from the
// top down to mid-depth and a horizontal one at mid-depth from the side to meet it.
void orthogonal_cuts(Model& m, SplitResult& vertical, SplitResult& horizontal) {
  vertical = split_along(m, plane_x(1.0, 1.0, 6), m.reference_position);
  CutSurface h;
  h.origin = Vec3(1.0, -1, 1.0);
  h.edge = Vec3::UnitY();
  h.sweep = Vec3::UnitX();
  h.edge_length = 6;
  h.sweep_length = 3;
  horizontal = split_along(m, h, m.reference_position);
}

TEST(Split, DiagonalCutRunsTwentyThousandStepsBounded) {
  Model m = build_model(prestretched_cube());
  State s = prestretched_state(m);
  const SplitResult r = split_along(m, diagonal_cut(), m.reference_position);
  EXPECT_GT(r.edit.pairs_severed, 0);
  mark_topology_change(s);
  const Real energy0 = elastic_energy(m, s);
  // Damped and linear, a cut body can only lose energy: bounded by the start.
  EXPECT_LE(run(m, s, 20000), 1.01 * energy0);
}

TEST(Split, OrthogonalCutsFindTheEdgeAndRunTwentyThousandStepsBounded) {
  Model m = build_model(prestretched_cube());
  State s = prestretched_state(m);
  SplitResult vertical, horizontal;
  orthogonal_cuts(m, vertical, horizontal);
  EXPECT_GT(horizontal.edge_links, 0) << "the edge pass found no diagonal link";
  mark_topology_change(s);
  const Real energy0 = elastic_energy(m, s);
  EXPECT_LE(run(m, s, 20000), 1.01 * energy0);
  // The corner block above the horizontal cut and right of the vertical one is cut
  // free on two sides but still joined to the rest beyond the cuts' ends.
  EXPECT_FALSE(first_non_finite(m, s));
}

// The cut operator keeps what makes it stable: symmetric, no eigenvalue above zero.
TEST(Split, CutOperatorStaysSymmetricNegativeSemidefinite) {
  ModelSpec spec = prestretched_cube();
  spec.body.counts = {6, 6, 6};
  Model m = build_model(spec);
  split_along(m, diagonal_cut(), m.reference_position);
  SplitResult v, h;
  orthogonal_cuts(m, v, h);
  const Eigen::MatrixXd k = dense_matrix(m.op, m.particle_count());
  const Real scale = k.cwiseAbs().maxCoeff();
  EXPECT_LT((k - k.transpose()).cwiseAbs().maxCoeff(), 1e-12 * scale);  // round-off
  const Eigen::VectorXd eigenvalues =
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(0.5 * (k + k.transpose())).eigenvalues();
  EXPECT_LT(eigenvalues.maxCoeff(), 1e-10 * scale);
}

// Thesis Future Work: a cut reaching a clamped face, and a kernel of h = 1.5 dx.
TEST(Split, CutAtAClampedFaceIsStable) {
  Model m = build_model(prestretched_cube());
  State s = prestretched_state(m);
  // A horizontal cut at mid-depth from the clamped -x face a third into the body: the
  // fixed ghosts across it stop holding the material on the other side.
  CutSurface c;
  c.origin = Vec3(-1, -1, 1.125 - 0.125);
  c.edge = Vec3::UnitY();
  c.sweep = Vec3::UnitX();
  c.edge_length = 5;
  c.sweep_length = 1.75;
  const SplitResult r = split_along(m, c, m.reference_position);
  Index ghost_pairs = 0;
  for (Index a : m.op.rows)
    for (Index e = m.pairs.offsets[a]; e < m.pairs.offsets[a + 1]; ++e)
      ghost_pairs += m.pairs.severed[e] && m.kind[m.pairs.neighbor[e]] == ParticleKind::Ghost;
  EXPECT_GT(ghost_pairs, 0) << "no fixed ghost was cut off";
  EXPECT_GT(r.edit.pairs_severed, 0);
  mark_topology_change(s);
  const Real energy0 = elastic_energy(m, s);
  EXPECT_LE(run(m, s, 20000), 1.01 * energy0);
}

TEST(Split, CutWithKernelRatioOnePointFiveIsStable) {
  ModelSpec spec = prestretched_cube(OperatorKind::Variational, 1.5);
  spec.body.counts = {7, 6, 6};
  Model m = build_model(spec);
  State s = prestretched_state(m);
  const SplitResult r = split_along(m, plane_x(0.875, 0.75, 6), m.reference_position);
  EXPECT_GT(r.edit.pairs_severed, 0);
  mark_topology_change(s);
  const Real energy0 = elastic_energy(m, s);
  EXPECT_LE(run(m, s, 5000), 1.01 * energy0);
}

TEST(Split, SamePathGivesBitIdenticalResults) {
  auto simulate = [] {
    Model m = build_model(prestretched_cube());
    State s = prestretched_state(m);
    split_along(m, diagonal_cut(), m.reference_position);
    mark_topology_change(s);
    for (int i = 0; i < 200; ++i) step(m, s, 0.01, IntegratorSettings{});
    SplitResult v, h;
    orthogonal_cuts(m, v, h);
    mark_topology_change(s);
    for (int i = 0; i < 200; ++i) step(m, s, 0.01, IntegratorSettings{});
    return s;
  };
  const State a = simulate(), b = simulate();
  EXPECT_EQ(a.displacement, b.displacement);
  EXPECT_EQ(a.velocity, b.velocity);
}

// On the reference positions split_along tests only the lattice box around the surface
// (its cost follows the cut, not the body); any other array of positions, here an equal
// copy, is tested whole. Both must find the same particles and make the same model, for a
// plane, an oblique surface ending inside the body and one reaching past the ghosts.
TEST(Split, TheLatticeBoxAroundTheSurfaceFindsWhatTheWholeBodyScanFinds) {
  const CutSurface oblique = [] {
    CutSurface s;
    s.origin = Vec3(0.6, -1, -1);
    s.edge = Vec3(0, 0.28, 0.96);
    s.sweep = Vec3(1, 1, 0).normalized();
    s.edge_length = 2.3;  // ends inside the body
    s.sweep_length = 2.9;
    return s;
  }();
  for (const CutSurface& surface : {plane_x(1.0), diagonal_cut(), oblique}) {
    Model boxed = build_model(prestretched_cube());
    Model scanned = boxed;
    const std::vector<Vec3> copy = scanned.reference_position;
    const SplitResult a = split_along(boxed, surface, boxed.reference_position);
    const SplitResult b = split_along(scanned, surface, copy);
    ASSERT_GT(a.edit.pairs_severed, 0);
    EXPECT_EQ(a.near_particles, b.near_particles);
    EXPECT_EQ(a.side_a, b.side_a);
    EXPECT_EQ(a.edge_links, b.edge_links);
    EXPECT_EQ(a.edit.pairs_severed, b.edit.pairs_severed);
    EXPECT_EQ(boxed.pairs.severed, scanned.pairs.severed);
    EXPECT_EQ(boxed.pairs.rule, scanned.pairs.rule);
    expect_equal_without_explicit_zeros(boxed.op, scanned.op);
  }
}

TEST(Split, CurrentPositionsDecideTheSidesWhenAsked) {
  Model m = build_model(prestretched_cube());
  // Shift every particle by a full spacing along x: the plane x = 1.0 then separates
  // other columns than on the reference positions.
  std::vector<Vec3> current = m.reference_position;
  for (Vec3& x : current) x.x() += 0.25;
  split_along(m, plane_x(1.0), current);
  for (Index row = 0; row < m.op.row_count(); ++row)
    for (Index e = m.op.offsets[row]; e < m.op.offsets[row + 1]; ++e)
      if (!is_explicit_zero(entry_block(m.op, row, e))) {
        ASSERT_EQ(current[m.op.rows[row]].x() > 1.0, current[m.op.columns[e]].x() > 1.0);
      }
}

// The model after `edit` on 1 and on 2 threads: split_along's parallel passes (the sides,
// the nearest-particle searches) and the recompile of the touched rows in chunks must give
// the same model to the last bit, and its operator must be a full compile's.
template <class Edit>
void expect_same_model_on_one_and_two_threads(const ModelSpec& spec, Edit edit) {
  const int threads_before = omp_get_max_threads();
  std::vector<Model> models;
  for (int threads : {1, 2}) {
    omp_set_num_threads(threads);
    Model m = build_model(spec);
    edit(m);
    models.push_back(std::move(m));
  }
  omp_set_num_threads(threads_before);
  const Model &one = models[0], &two = models[1];
  EXPECT_EQ(one.kind, two.kind);
  EXPECT_EQ(one.pairs.severed, two.pairs.severed);
  EXPECT_EQ(one.pairs.rule, two.pairs.rule);
  ASSERT_EQ(one.rules.size(), two.rules.size());
  for (Index r = 0; r < one.rules.size(); ++r) {
    ASSERT_EQ(one.rules.end(r) - one.rules.begin(r), two.rules.end(r) - two.rules.begin(r));
    for (Index t = one.rules.begin(r), u = two.rules.begin(r); t < one.rules.end(r); ++t, ++u) {
      ASSERT_EQ(one.rules.term(t).particle, two.rules.term(u).particle);
      ASSERT_EQ(one.rules.term(t).coefficient, two.rules.term(u).coefficient);
    }
  }
  // The same arrays on 1 and 2 threads, explicit zeros included; without them, a fresh
  // compile's.
  EXPECT_EQ(one.op.rows, two.op.rows);
  EXPECT_EQ(one.op.offsets, two.op.offsets);
  EXPECT_EQ(one.op.columns, two.op.columns);
  EXPECT_TRUE(one.op.blocks == two.op.blocks);
  EXPECT_EQ(one.op.block_start, two.op.block_start);
  EXPECT_TRUE(one.op.constant == two.op.constant);
  EXPECT_EQ(one.op.stencil.shared, two.op.stencil.shared);
  EXPECT_EQ(one.op.stencil.class_of, two.op.stencil.class_of);
  expect_equal_without_explicit_zeros(two.op, compile_operator(two));
}

// 17^3 material (21^3 = 9261 particles with ghosts) puts every parallel loop above
// parallel_threshold, and a cut through the whole height recompiles ~1000 rows, enough
// for the recompile to run in two chunks.
ModelSpec parallel_sized_cube(OperatorKind op) {
  ModelSpec spec = prestretched_cube(op);
  spec.boundaries.stress_free_rule = StressFreeRule::Copy;
  spec.body.counts = {17, 17, 17};
  return spec;
}

TEST(Split, OneAndTwoThreadsGiveTheSameModelBitForBit) {
  for (OperatorKind op : {OperatorKind::Variational, OperatorKind::Corrected}) {
    SCOPED_TRACE(static_cast<int>(op));
    expect_same_model_on_one_and_two_threads(parallel_sized_cube(op), [](Model& m) {
      CutSurface diagonal;
      diagonal.origin = Vec3(0.6, -1, -1);
      diagonal.edge = Vec3::UnitZ();
      diagonal.sweep = Vec3(1, 1, 0).normalized();
      diagonal.edge_length = 4.0;  // ends inside the body (height 4.25)
      diagonal.sweep_length = 8;
      const SplitResult first = split_along(m, diagonal, m.reference_position);
      split_along(m, plane_x(2.0, -5, 9), m.reference_position);  // crosses the first
      EXPECT_GT(first.edit.rows_recompiled, 500);
    });
  }
}

TEST(Split, ConversionOnOneAndTwoThreadsGivesTheSameModelBitForBit) {
  for (OperatorKind op : {OperatorKind::Variational, OperatorKind::Corrected}) {
    SCOPED_TRACE(static_cast<int>(op));
    expect_same_model_on_one_and_two_threads(parallel_sized_cube(op), [](Model& m) {
      const ConvertResult r = convert_under_blade(m, BladePose{Vec3(2.1, 2.1, -1), Vec3::UnitZ()},
                                                  Blade{6.0}, m.reference_position);
      EXPECT_GT(r.converted, 10);
    });
  }
}

}  // namespace
}  // namespace sphcut
