// CuttingSession's contact test (src/cutting/cutting_session.cpp) scans the particles
// directly instead of building a BodyProximity per blade pose: its decisions and errors
// must be BodyProximity's.
#include "sphcut/cutting/cutting_session.hpp"

#include <gtest/gtest.h>
#include <omp.h>

#include <limits>
#include <random>
#include <stdexcept>
#include <string>

#include "core/operator_test_support.hpp"
#include "sphcut/core/compile.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/core/state.hpp"
#include "sphcut/cutting/blade_contact.hpp"
#include "sphcut/cutting/split.hpp"

namespace sphcut {
namespace {

// 17^3 material at spacing 1 (21^3 = 9261 particles with ghosts: above
// parallel_threshold, so the scan runs on two threads when asked), deformed: every
// particle with state displaced by up to 0.3 dx, so that the current geometry differs
// from the lattice.
struct DeformedCube {
  Model model;
  State state;
  DeformedCube()
      : model(build_model([] {
          ModelSpec spec;
          spec.body.counts = {17, 17, 17};
          return spec;
        }())),
        state(make_state(model)) {
    std::mt19937 rng(7);
    std::uniform_real_distribution<Real> jitter(-0.3, 0.3);
    for (const Index p : model.op.rows)
      state.displacement[p] = Vec3(jitter(rng), jitter(rng), jitter(rng));
  }
};

TEST(CuttingSession, ContactDecisionsAreBodyProximitysOnOneAndTwoThreads) {
  DeformedCube cube;
  const std::vector<Vec3> current = current_positions(cube.model, cube.state);
  std::vector<std::uint8_t> counted(current.size());
  for (std::size_t p = 0; p < counted.size(); ++p) counted[p] = has_state(cube.model.kind[p]);
  const Real radius = default_contact_radius(cube.model.lattice.body.spacing);
  const BodyProximity body(current, counted, radius);
  CuttingSettings settings;
  settings.blade.length = 3.0;
  // Blades around and through the body's faces (material from 0 to 17 along each axis),
  // so that both answers occur often.
  std::mt19937 rng(11);
  std::uniform_real_distribution<Real> where(-2.5, 19.5), unit(-1, 1);
  const int threads_before = omp_get_max_threads();
  int touching = 0, tested = 0;
  for (int trial = 0; trial < 300; ++trial) {
    Vec3 e(unit(rng), unit(rng), unit(rng));
    if (e.norm() < 0.1) continue;
    const BladePose pose{Vec3(where(rng), where(rng), where(rng)), e.normalized()};
    const bool expected = body.touches(pose, settings.blade);
    ++tested;
    touching += expected;
    for (int threads : {1, 2}) {
      omp_set_num_threads(threads);
      // A fresh session: the first pose inside the body is the entry, which starts the
      // cut (blade_in_body) and changes nothing yet.
      CuttingSession session(cube.model, settings);
      EXPECT_FALSE(session.move_to(cube.model, cube.state, pose));
      EXPECT_EQ(session.blade_in_body(), expected) << "trial " << trial << ", threads " << threads;
    }
  }
  omp_set_num_threads(threads_before);
  // Both answers must have been exercised for the comparison to mean anything.
  EXPECT_GT(touching, tested / 10);
  EXPECT_LT(touching, tested - tested / 10);
}

// The scan tests only the lattice box around the blade grown by the largest |d|: a particle
// carried far from its lattice place onto the blade must still be found, and a d so large
// that its square overflows (finite all the same) must not hide the others (BodyProximity
// refuses such an extent, so there the answers are stated).
TEST(CuttingSession, ContactFindsParticlesFarFromTheirLatticePlace) {
  DeformedCube cube;
  CuttingSettings settings;
  settings.blade.length = 2.0;
  const BladePose pose{Vec3(30.5, 30.5, 29.5), Vec3::UnitZ()};  // 12 dx beyond the corner
  const Vec3 on_blade(30.5, 30.5, 30.0);
  const Index carried = cube.model.op.rows[0], other = cube.model.op.rows[1];
  const auto session_decides = [&] {
    CuttingSession session(cube.model, settings);
    session.move_to(cube.model, cube.state, pose);
    return session.blade_in_body();
  };
  const auto proximity_decides = [&] {
    const std::vector<Vec3> current = current_positions(cube.model, cube.state);
    std::vector<std::uint8_t> counted(current.size());
    for (std::size_t p = 0; p < counted.size(); ++p) counted[p] = has_state(cube.model.kind[p]);
    return BodyProximity(current, counted, default_contact_radius(1.0))
        .touches(pose, settings.blade);
  };
  EXPECT_FALSE(proximity_decides());
  EXPECT_FALSE(session_decides());
  cube.state.displacement[carried] = on_blade - cube.model.reference_position[carried];
  EXPECT_TRUE(proximity_decides());
  EXPECT_TRUE(session_decides());
  cube.state.displacement[carried] = Vec3(1e200, 0, 0);
  EXPECT_FALSE(session_decides());
  cube.state.displacement[other] = on_blade - cube.model.reference_position[other];
  EXPECT_TRUE(session_decides());
}

TEST(CuttingSession, NonFiniteParticleIsReportedAsBodyProximityReportsIt) {
  DeformedCube cube;
  const Index bad_first = cube.model.op.rows[1000], bad_later = cube.model.op.rows[3000];
  cube.state.displacement[bad_later].x() = std::numeric_limits<Real>::infinity();
  cube.state.displacement[bad_first].y() = std::numeric_limits<Real>::quiet_NaN();
  const std::vector<Vec3> current = current_positions(cube.model, cube.state);
  std::vector<std::uint8_t> counted(current.size());
  for (std::size_t p = 0; p < counted.size(); ++p) counted[p] = has_state(cube.model.kind[p]);
  std::string expected;
  try {
    const BodyProximity body(current, counted, 0.5);
  } catch (const std::invalid_argument& e) {
    expected = e.what();
  }
  ASSERT_NE(expected.find(std::to_string(bad_first)), std::string::npos) << expected;
  const int threads_before = omp_get_max_threads();
  for (int threads : {1, 2}) {
    omp_set_num_threads(threads);
    CuttingSession session(cube.model, CuttingSettings{});
    try {
      session.move_to(cube.model, cube.state, BladePose{Vec3(8, 8, -5), Vec3::UnitZ()});
      ADD_FAILURE() << "no error on " << threads << " threads";
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()), expected);
    }
  }
  omp_set_num_threads(threads_before);
}

}  // namespace
}  // namespace sphcut

namespace sphcut {
namespace {

// prepare() reserves the room the first cut's rows go to (reserve_cut_room): the first cut
// surface then appends them without moving the operator's blocks, and a second prepare (or
// move_to's own) changes nothing.
TEST(CuttingSession, PrepareReservesTheFirstCutsRoomOnce) {
  ModelSpec spec;
  spec.body.counts = {13, 13, 13};
  Model model = build_model(spec);
  State state = make_state(model);
  CuttingSettings settings;
  settings.blade.length = 20;
  CuttingSession session(model, settings);
  const std::size_t stored = model.op.blocks.size();
  session.prepare(model);
  EXPECT_EQ(model.op.blocks.size(), stored) << "the room is capacity, not blocks";
  EXPECT_GE(model.op.blocks.capacity(), stored + model.op.columns.size() / kCutRoomFraction);
  const Mat3* before = model.op.blocks.data();
  session.prepare(model);
  EXPECT_EQ(model.op.blocks.data(), before);
  // Up to the first surface (about 100 rows of 115 blocks, under the room of 2197 x 115 / 8).
  bool changed = false;
  for (Real y = -1.5; y <= 8 && !changed; y += 0.5)
    changed = session.move_to(model, state, {Vec3(6.3, y, -3.0), Vec3::UnitZ()});
  ASSERT_TRUE(changed);
  EXPECT_GT(model.op.blocks.size(), stored) << "the cut rows store their own blocks";
  EXPECT_EQ(model.op.blocks.data(), before) << "and went to the reserved room";
}

using test_support::expect_same_rules;

void expect_same_operator(const CompiledOperator& a, const CompiledOperator& b) {
  EXPECT_EQ(a.rows, b.rows);
  EXPECT_EQ(a.offsets, b.offsets);
  EXPECT_EQ(a.columns, b.columns);
  EXPECT_EQ(a.block_start, b.block_start);
  EXPECT_TRUE(a.constant == b.constant);
  EXPECT_EQ(a.stencil.class_of, b.stencil.class_of);
  for (Index r = 0; r < a.row_count(); ++r)
    for (Index e = a.offsets[r]; e < a.offsets[r + 1]; ++e)
      ASSERT_EQ(entry_block(a, r, e), entry_block(b, r, e)) << "row " << r;
}

// prepare writes room and warms the recompile's scratch by compiling rows of its own: the
// model stays as it was, and a cut after it gives the operator a cut without it gives, and
// a fresh compile's (17^3: the recompile runs in two chunks on two threads).
TEST(CuttingSession, PrepareChangesNoResult) {
  for (const OperatorKind kind : {OperatorKind::Variational, OperatorKind::Corrected}) {
    SCOPED_TRACE(static_cast<int>(kind));
    const Model pristine = build_model(test_support::cuttable_cube(17, kind));
    Model prepared = pristine;
    CuttingSettings settings;
    settings.blade.length = 25;
    CuttingSession session(prepared, settings);
    session.prepare(prepared);
    expect_same_operator(prepared.op, pristine.op);
    expect_same_rules(prepared.rules, pristine.rules);
    EXPECT_GT(prepared.rules.memory_bytes(), pristine.rules.memory_bytes()) << "the room";

    State state = make_state(prepared);
    for (Real y = -1.5; y <= 19; y += 0.5)
      session.move_to(prepared, state, {Vec3(8.3, y, -3.0), Vec3::UnitZ()});
    session.finish(prepared, state);
    ASSERT_GE(session.surfaces().size(), 3u);
    Model direct = pristine;
    for (const CutSurface& s : session.surfaces())
      split_along(direct, s, direct.reference_position);
    expect_same_operator(prepared.op, direct.op);
    expect_same_rules(prepared.rules, direct.rules);
    test_support::expect_equal_without_explicit_zeros(prepared.op, compile_operator(prepared));
  }
}

}  // namespace
}  // namespace sphcut
